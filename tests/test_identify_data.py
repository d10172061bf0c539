"""``actuator-bench identify --data FILE --out DIR``: identification from a recording through the command line.

The acceptance of issue 19 item 1 on the EMPS recording against the benchmark's published IDIM-LS (the
real executable, marked slow); the two modes' refusals, every class of bad recording and the output
directory's reuse in-process (``cli_in_process``), each checked to write nothing outside ``--out`` and,
when refused, to leave ``--out`` as it was."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import io as sio

from actuator_bench.cli import identify as cli_identify
from actuator_bench.config.scenario import load_scenario
from actuator_bench.studies import idim
from actuator_bench.studies.recording import load_recording

ROOT = Path(__file__).resolve().parents[1]
EMPS = ROOT / "data" / "emps" / "DATA_EMPS.mat"
#: the EMPS report's IDIM-LS (data/emps/README.md): M [kg], Fv [N*s/m], Fc [N], offset [N]
PUBLISHED = {"inertia": 95.1089, "viscous": 203.5034, "coulomb": 20.3935, "offset": -3.1648}
#: the README's asymmetric model
PUBLISHED_ASYMMETRIC = {"inertia": 95.15, "viscous_positive": 166.7, "coulomb_positive": 20.14,
                        "viscous_negative": 240.4, "coulomb_negative": 20.63}
#: a progress line off a terminal (cli/progress.py)
LINE = re.compile(r"^actuator-bench: (?P<what>.+): (?P<pct>\d+)% after (?P<el>\d+) s, ETA (?P<eta>\d+ s|\?)$")


@pytest.fixture(scope="module")
def emps_raw() -> dict[str, np.ndarray]:
    return {k: v for k, v in sio.loadmat(str(EMPS)).items() if not k.startswith("__")}


def _csv(path: Path, columns: dict[str, np.ndarray], meta: dict[str, str]) -> Path:
    lines = [f"# {k}: {v}" for k, v in meta.items()] + [",".join(columns)]
    lines += [",".join(repr(float(x)) for x in row) for row in np.column_stack(list(columns.values()))]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def half_csv(tmp_path_factory, emps_raw) -> Path:
    """The first half of the EMPS recording (both directions of motion) as a recording CSV."""
    n = 12400
    cols = {"time": emps_raw["t"].ravel()[:n], "position": emps_raw["qm"].ravel()[:n],
            "command": emps_raw["vir"].ravel()[:n], "reference": emps_raw["qg"].ravel()[:n]}
    meta = {"units": "m", "command_gain": repr(float(emps_raw["gtau"].item())), "kp": repr(float(emps_raw["kp"].item())),
            "kv": repr(float(emps_raw["kv"].item()))}
    return _csv(tmp_path_factory.mktemp("rec") / "half.csv", cols, meta)


def _listing(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` with its bytes (None for a directory)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


def _earlier_outputs(out: Path) -> None:
    """What an earlier identify wrote into ``out`` (its experiment's run too), and a file of the user's."""
    (out / "experiment").mkdir(parents=True)
    (out / "experiment" / "metrics.json").write_text("{}\n")
    (out / "identified.json").write_text('{"earlier": true}\n')
    (out / "nominal.yaml").write_text("nominal: {}\n")
    (out / "notes.txt").write_text("mine\n")


def _one_line(r: subprocess.CompletedProcess, *fragments: str) -> str:
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and r.stderr.endswith("\n"), r.stderr
    assert "Traceback" not in r.stderr and r.stdout == "", (r.stdout, r.stderr)
    for f in fragments:
        assert f in r.stderr, (f, r.stderr)
    return r.stderr


# ---------------------------------------------------------------------------------------------------
# the two modes


def test_the_parsers_choices_are_the_estimators_and_friction_models_of_idim():
    assert cli_identify.FRICTION_CHOICES == idim.FRICTION_MODELS
    assert cli_identify.ESTIMATOR_CHOICES == idim.ESTIMATORS


@pytest.mark.parametrize("args, fragments", [
    (["paper_simulation", "--data", "x.mat", "--out", "o"], ["SCENARIO ('paper_simulation') and --data ('x.mat')",
                                                            "mutually exclusive"]),
    (["--out", "o"], ["give exactly one of SCENARIO", "--data FILE"]),
    ([], ["give exactly one of SCENARIO", "--data FILE"]),
    (["--data", "x.mat"], ["--out DIR is required with --data"]),
    (["--data", "", "--out", "o"], ["--data: expected the path of a recording file, got ''"]),
    (["--data", "x.mat", "--out", "o", "--set", "plant.load_inertia=2"], ["--set applies to SCENARIO"]),
    # refused before the file is read: the --nominal file does not exist, the line is about the mode
    (["--data", "x.mat", "--out", "o", "--nominal", "nowhere.yaml"], ["--nominal applies to SCENARIO"]),
    (["paper_simulation", "--out", "o", "--friction", "asymmetric"], ["--friction applies to --data FILE"]),
    (["paper_simulation", "--out", "o", "--estimator", "idim_lag"], ["--estimator applies to --data FILE"]),
    (["--data", "x.mat", "--out", "o", "--friction", "both"], ["argument --friction: invalid choice: 'both'"]),
    (["--data", "x.mat", "--out", "o", "--estimator", "idim_lga"], ["invalid choice: 'idim_lga'",
                                                                    "did you mean idim_lag?"]),
])
def test_both_modes_neither_or_an_option_of_the_other_mode_is_one_line_exit_2(args, fragments, cli_in_process,
                                                                               tmp_path):
    _earlier_outputs(tmp_path / "o")
    before = _listing(tmp_path)
    r = cli_in_process("identify", *args, cwd=tmp_path)
    _one_line(r, "actuator-bench identify: error: ", *fragments)
    assert _listing(tmp_path) == before


# ---------------------------------------------------------------------------------------------------
# bad recordings: one line naming the file and what is wrong, exit 2, --out untouched, nothing elsewhere


def _bad_recordings(d: Path, raw: dict[str, np.ndarray]) -> dict[str, tuple[Path, str]]:
    def mat(name: str, **changes: np.ndarray | None) -> Path:
        m = {k: v for k, v in {**raw, **changes}.items() if v is not None}
        sio.savemat(str(d / name), m)
        return d / name

    qm_nan = raw["qm"].copy()
    qm_nan[1000, 0] = np.nan
    t_back = raw["t"].copy()
    t_back[500, 0] = t_back[498, 0]
    small = {"time": np.arange(600) * 1e-3, "position": np.sin(np.arange(600) * 1e-2), "command": np.ones(600)}
    (d / "text.mat").write_text("t,qm\n0,0\n")
    (d / "x.txt").write_text("time,position,command\n")
    return {
        "missing variable": (mat("no_vir.mat", vir=None), "has no variable vir"),
        "wrong length": (mat("short_qm.mat", qm=raw["qm"][:-7]), "position has 24834 samples, time has 24841"),
        "NaN": (mat("nan.mat", qm=qm_nan), "position is not finite at sample 1000 (value nan"),
        "non-monotonic time": (mat("back.mat", t=t_back), "time is not strictly increasing at sample 500"),
        "unknown units": (_csv(d / "mm.csv", small, {"units": "mm", "command_gain": "35"}),
                          "units is 'mm': unknown (allowed: m, rad)"),
        "wrong file type (suffix)": (d / "x.txt", "has the suffix '.txt'"),
        "wrong file type (content)": (d / "text.mat", "is not a MATLAB v5 .mat file"),
        "not there": (d / "absent" / "DATA_EMPS.mat", "does not exist"),
        "not there, no suffix": (d / "absent_file", "does not exist"),
    }


CLASSES = ["missing variable", "wrong length", "NaN", "non-monotonic time", "unknown units",
           "wrong file type (suffix)", "wrong file type (content)", "not there", "not there, no suffix"]


@pytest.mark.parametrize("case", CLASSES)
def test_each_class_of_bad_recording_is_one_line_exit_2_and_nothing_is_written(case, cli_in_process, tmp_path,
                                                                               emps_raw):
    recs = tmp_path / "recs"
    recs.mkdir()
    path, fragment = _bad_recordings(recs, emps_raw)[case]
    work = tmp_path / "work"
    _earlier_outputs(work / "out")
    before, recs_before = _listing(work), _listing(recs)
    r = cli_in_process("identify", "--data", path, "--out", work / "out", cwd=work)
    _one_line(r, "actuator-bench: error: ", f"{path}: ", fragment)
    assert _listing(work) == before          # --out as it was (the earlier outputs kept), nothing beside it
    assert _listing(recs) == recs_before
    # a fresh --out is not even created
    r = cli_in_process("identify", "--data", path, "--out", work / "fresh", cwd=work)
    assert r.returncode == 2 and not (work / "fresh").exists()


def test_a_recording_the_model_cannot_be_fitted_to_is_one_line_exit_2(cli_in_process, tmp_path, emps_raw):
    cases = {"one_way.mat": ({**emps_raw, **{k: emps_raw[k][:2000] for k in ("t", "qm", "qg", "vir")}},
                             "moves one way only"),
             "no_force.mat": ({**emps_raw, "vir": 0 * emps_raw["vir"]}, "has a force (command_gain*command) of zero"),
             "overflow.mat": ({**emps_raw, "vir": 1e300 * emps_raw["vir"]}, "not finite in double precision")}
    for name, (m, fragment) in cases.items():
        sio.savemat(str(tmp_path / name), m)
        r = cli_in_process("identify", "--data", tmp_path / name, "--out", tmp_path / "out", cwd=tmp_path)
        _one_line(r, str(tmp_path / name), fragment)   # numpy's warnings silenced: one line
        assert not (tmp_path / "out").exists()


def test_an_out_that_is_a_file_is_refused_before_the_recording_is_read(cli_in_process, tmp_path):
    (tmp_path / "f").write_text("x")
    r = cli_in_process("identify", "--data", tmp_path / "absent.mat", "--out", tmp_path / "f")
    _one_line(r, "--out: expected a directory (this is an existing file)")


# ---------------------------------------------------------------------------------------------------
# a recording identified: the files, the summary, the reuse of --out, the progress


def test_a_csv_recording_writes_the_two_files_and_the_summary(cli_in_process, tmp_path, half_csv):
    work = tmp_path / "work"
    work.mkdir()
    r = cli_in_process("identify", "--data", half_csv, "--out", "out", "--quiet", cwd=work)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert sorted(_listing(work)) == ["out", "out/identified.json", "out/nominal.yaml"]   # no temporary file left
    doc = json.loads((work / "out" / "identified.json").read_text())
    # the top-level answer is the benchmark's IDIM-LS fit of the lower layer on the same samples
    fit = idim.identify(load_recording(half_csv), "symmetric", "idim_ls")
    assert doc["answer"]["estimator"] == "idim_ls" and doc["friction"] == "symmetric"
    for name in ("inertia", "viscous", "coulomb", "offset"):
        assert doc[name]["value"] == pytest.approx(fit.value(name), rel=1e-12)
        assert doc[name]["ci95"] == pytest.approx(list(fit.ci95(name)), rel=1e-12)
    # the summary: the recording, the estimator, each parameter with its interval, what is not determined, the fit
    lines = r.stdout.splitlines()
    assert lines[0].startswith("half.csv: 12400 samples every 1 ms") and "prismatic" in lines[0]
    assert lines[1].startswith("idim_ls, symmetric friction: tau = M*q'' + Fv*q' + Fc*sign(q') + offset")
    for name, unit in (("inertia", "kg"), ("viscous", "N*s/m"), ("coulomb", "N"), ("offset", "N")):
        row = next(ln for ln in lines if ln.split()[0] == name)
        lo, hi = doc[name]["ci95"]
        assert re.fullmatch(rf"{name}\s+{doc[name]['value']:.7g}\s+{re.escape(unit)}\s+95% \[{lo:.6g}, {hi:.6g}\]", row), row
    assert "not determined (identified.json says why): play, stiffness, load_inertia, stiction" in lines
    fit_line = next(ln for ln in lines if ln.startswith("fit: "))
    assert f"condition number {fit.condition_number:.4g}" in fit_line
    assert f"relative force error {fit.relative_error_percent:.3g} %" in fit_line and "held out" in fit_line
    assert lines[-1] == "-> out/identified.json, out/nominal.yaml"


def test_the_estimator_and_friction_options_select_the_answer(cli_in_process, tmp_path, half_csv):
    r = cli_in_process("identify", "--data", half_csv, "--out", tmp_path / "lag", "--estimator", "idim_lag",
                       "--friction", "asymmetric", "-q")
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "lag" / "identified.json").read_text())
    assert doc["answer"]["estimator"] == "idim_lag" and doc["friction"] == "asymmetric"
    lag = doc["estimators"]["idim_lag"]
    for name in ("inertia", "viscous_positive", "coulomb_positive", "viscous_negative", "coulomb_negative"):
        assert doc[name]["value"] == lag["asymmetric"]["parameters"][name]["value"], name
    for name in ("viscous", "coulomb", "offset"):   # the symmetric model's, of the same estimator
        assert doc[name]["value"] == lag["symmetric"]["parameters"][name]["value"], name
    assert doc["inertia"]["value"] != lag["symmetric"]["parameters"]["inertia"]["value"]
    assert f"alignment {lag['asymmetric']['lag_samples']:.3g} samples" in r.stdout
    assert "(asymmetric model)" in r.stdout and "(symmetric model)" in r.stdout


def test_a_reused_out_replaces_an_earlier_identify_and_keeps_other_files(cli_in_process, tmp_path, half_csv):
    out = tmp_path / "out"
    _earlier_outputs(out)
    r = cli_in_process("identify", "--data", half_csv, "--out", out, "-q")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0] == (f"replacing the earlier outputs in {out}: experiment/, identified.json, "
                                        "nominal.yaml")
    assert sorted(p.name for p in out.iterdir()) == ["identified.json", "nominal.yaml", "notes.txt"]
    assert (out / "notes.txt").read_text() == "mine\n"
    assert "earlier" not in json.loads((out / "identified.json").read_text())


def test_progress_goes_through_the_reporter_on_stderr_and_stdout_is_the_same_quiet(cli_in_process, tmp_path,
                                                                                   half_csv, monkeypatch):
    monkeypatch.setenv("ACTUATOR_BENCH_PROGRESS", "0.02")
    loud = cli_in_process("identify", "--data", half_csv, "--out", tmp_path / "a")
    quiet = cli_in_process("identify", "--data", half_csv, "--out", tmp_path / "a", "-q")
    assert loud.returncode == 0 == quiet.returncode
    lines = loud.stderr.splitlines()
    assert lines, "no progress line in a run of half a second or more at a 0.02 s interval"
    pcts = []
    for ln in lines:
        m = LINE.match(ln)
        assert m and m["what"] == "identify half.csv", ln
        pcts.append(int(m["pct"]))
    assert pcts == sorted(pcts) and pcts[-1] < 100
    assert quiet.stderr == ""
    # the second run replaced the first's files: its first line says so, the rest is the same
    assert quiet.stdout.splitlines()[1:] == loud.stdout.splitlines()


@pytest.mark.slow
def test_the_progress_of_an_identification_ends_at_its_total():
    # asymmetric friction: both models, both estimators, the held-out fits (the first 8 s move both ways in each half)
    seen: list[tuple[float, float]] = []
    idim.identification_document(load_recording(EMPS).window(0, 8000), "asymmetric",
                                 progress=lambda d, t: seen.append((d, t)))
    done = [d for d, _ in seen]
    total = seen[-1][1]
    assert len({t for _, t in seen}) == 1 and done == sorted(done) and done[-1] == total
    assert len(seen) > 100   # a report per design built, not one at the end
    # the planned total is the work counted: the last report before the closing one is the total
    assert done[-2] == pytest.approx(total, rel=1e-9)


# ---------------------------------------------------------------------------------------------------
# the acceptance of issue 19 item 1, through the real executable


@pytest.mark.slow
def test_identify_data_on_emps_meets_the_acceptance_and_its_nominal_loads(tmp_path, cli_in_process):
    env = dict(os.environ, ACTUATOR_BENCH_PROGRESS="off")
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "identify", "--data", str(EMPS), "--out", "sym"],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert sorted(_listing(tmp_path)) == ["sym", "sym/identified.json", "sym/nominal.yaml"]
    doc = json.loads((tmp_path / "sym" / "identified.json").read_text())
    # M, Fv, Fc within 1 %, offset within 5 % of the published IDIM-LS, each inside its ci95
    for name, tol in (("inertia", 0.01), ("viscous", 0.01), ("coulomb", 0.01), ("offset", 0.05)):
        e, published = doc[name], PUBLISHED[name]
        assert abs(e["value"] - published) <= tol * abs(published), name
        assert e["ci95"][0] <= published <= e["ci95"][1], name
        # the summary prints the value and the interval
        assert re.search(rf"^{name}\s+{e['value']:.7g} ", r.stdout, re.M), name
    assert "idim_ls, symmetric friction" in r.stdout and "condition number 25.99" in r.stdout
    assert "relative force error 4.08 %" in r.stdout

    # --friction asymmetric: within 2 % of the README's asymmetric values
    r = cli_in_process("identify", "--data", EMPS, "--out", tmp_path / "asym", "--friction", "asymmetric", "-q")
    assert r.returncode == 0, r.stderr
    asym = json.loads((tmp_path / "asym" / "identified.json").read_text())
    for name, value in PUBLISHED_ASYMMETRIC.items():
        assert abs(asym[name]["value"] - value) <= 0.02 * abs(value), name
        assert asym[name]["friction"] == "asymmetric"

    # nominal.yaml loads with --nominal: a run's written scenario holds the identified values as its nominal
    # (paper_simulation only as a loader here: a prismatic axis's nominal fits a unit-radius or slide-joint scenario)
    r = cli_in_process("run", "paper_simulation", "--nominal", tmp_path / "sym" / "nominal.yaml",
                       "--set", "sim.duration=0.05", "--out", tmp_path / "run", "-q")
    assert r.returncode == 0, r.stderr
    nominal = load_scenario(tmp_path / "run" / "scenario.yaml").nominal
    assert nominal.load_inertia == doc["inertia"]["value"]
    assert nominal.friction.coulomb == doc["coulomb"]["value"]
    assert nominal.friction.viscous == doc["viscous"]["value"]
