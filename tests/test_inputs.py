"""Input hardening through the command line: every bad input is one line on stderr and exit 2.

Most cases call ``cli.main`` in-process (capsys); a few run the real executable.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from actuator_bench import cli
from actuator_bench.config.scenario import load_scenario
from actuator_bench.config.sections import SimConfig
from actuator_bench.plant.builder import _INTEGRATORS
from actuator_bench.runs.runner import run_scenario
from actuator_bench.studies.check import rest_velocity
from actuator_bench.studies.probes import probe_backlash, probe_friction

SHORT = ["--set", "sim.duration=0.01"]


def refused(capsys, argv, *words):
    """Run the CLI in-process; assert exit 2 with one line on stderr containing ``words``."""
    status = cli.main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert status == 2, (status, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def write(tmp_path, name, data):
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return str(p)


# ----------------------------------------------------------------------------------------------- files

def test_traces_npz_passed_as_scenario(tmp_path, capsys):
    path = tmp_path / "traces.npz"
    np.savez(path, time=np.arange(3.0))
    refused(capsys, ["run", str(path), "--out", str(tmp_path / "o")], "zip archive", "traces.npz")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("data", [b"\xff\xfe\x00\x01binary", "name: caf\xe9\n".encode("latin-1"), bytes(range(256))])
def test_binary_and_non_utf8_scenarios(tmp_path, capsys, data):
    refused(capsys, ["run", write(tmp_path, "s.yaml", data), *SHORT, "--out", str(tmp_path / "o")], "UTF-8")


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n   # and another\n", "---\n", "~\n"])
def test_an_empty_scenario_is_refused(tmp_path, capsys, text):
    refused(capsys, ["run", write(tmp_path, "s.yaml", text), "--out", str(tmp_path / "o")], "empty scenario")


@pytest.mark.parametrize("text, kind", [("- 1\n- 2\n", "list"), ("just text\n", "str"), ("3.5\n", "float")])
def test_a_top_level_that_is_not_a_mapping(tmp_path, capsys, text, kind):
    refused(capsys, ["run", write(tmp_path, "s.yaml", text)], "mapping", kind)


@pytest.mark.parametrize("text, path, lines", [
    ("name: a\nname: b\n", "name", "line 2 repeats the key of line 1"),
    ("sim:\n  duration: 1\n  seed: 2\n  duration: 3\n", "sim.duration", "line 4 repeats the key of line 2"),
    ("plant:\n  friction:\n    coulomb: 1\n    coulomb: 1\n", "plant.friction.coulomb", "line 4 repeats the key of line 3"),
    ("sim: {seed: 1, seed: 1}\n", "sim.seed", "line 1"),
])
def test_duplicate_keys_at_any_depth_name_the_path_and_lines(tmp_path, capsys, text, path, lines):
    line = refused(capsys, ["run", write(tmp_path, "s.yaml", text)], "each key once", lines)
    assert line.startswith(f"actuator-bench: error: {path}: ")


def test_python_tags_are_refused_by_the_safe_loader(tmp_path, capsys):
    text = "name: !!python/object/apply:os.system ['echo pwned > pwned.txt']\n"
    refused(capsys, ["run", write(tmp_path, "s.yaml", text)], "without tags", "!!python/object/apply:os.system")
    assert not (tmp_path / "pwned.txt").exists() and not os.path.exists("pwned.txt")


def test_aliases_are_copies_and_an_alias_bomb_is_refused(tmp_path, capsys):
    text = ("name: aliased\nsensors:\n  load_encoder: &enc {counts_per_rev: 1000, noise_std: 0.0}\n"
            "  motor_encoder: *enc\n")
    p = write(tmp_path, "s.yaml", text)
    sc = load_scenario(p, ["sensors.motor_encoder.counts_per_rev=2000"])
    assert sc.sensors.load_encoder.counts_per_rev == 1000 and sc.sensors.motor_encoder.counts_per_rev == 2000
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8))
    refused(capsys, ["run", write(tmp_path, "bomb.yaml", bomb)], "aliases are expanded")
    refused(capsys, ["run", write(tmp_path, "rec.yaml", "a: &a [*a]\n")], "recursive alias")


@pytest.mark.parametrize("text, words", [
    ("sim: {duration: 0.1}\n   plant: 3\n", ("valid YAML", "line 2")),          # wrong indentation
    ("sim:\n  duration: 0.1\n timestep: 1\n", ("valid YAML",)),
    ("sim: {duration: [0.1\n", ("valid YAML",)),                                 # truncated
    ("x: " + "[" * 3000 + "]" * 3000 + "\n", ("nested less deeply",)),
    ("sim: {seed: " + "7" * 5000 + "}\n", ("4300 digits",)),
    ("sim: {duration: 1}\n---\nsim: {}\n", ("another document",)),
    ('name: "a\\x00b"\n', ("name", "NUL")),
    ('name: "\\ud800"\n', ("surrogate",)),
    ("plant: [1, 2]\n", ("plant: expected a mapping",)),
    ("sim: {dur\u00e9e: 1}\n", ("sim.dur\u00e9e", "known key")),
    ("sim: {sim.duration: 1}\n", ("sim.sim.duration", "known key")),
    ('"a\\nb": 1\n', ("a\\nb", "known key")),
    ("sim: {seed: 1.5}\n", ("sim.seed", "an integer")),
    ("sim: {seed: '3'}\n", ("sim.seed", "an integer")),
    ("plant: {motors: {count: 2.0}}\n", ("plant.motors.count", "an integer")),
    ("sim: {seed: 18446744073709551616}\n", ("sim.seed", "2**63")),
    ("plant: {load_inertia: 1" + "0" * 400 + "}\n", ("plant.load_inertia", "finite")),
    ("sim: {timestep: 1e999}\n", ("sim.timestep", "finite")),
    ("controller: {observer: {b: {c: {d: {e: 1}}}}}\n", ("controller.observer.b",)),
    ("reference: [sine]\n", ("reference", "mapping")),
])
def test_malformed_scenarios_give_one_line(tmp_path, capsys, text, words):
    refused(capsys, ["run", write(tmp_path, "s.yaml", text), *SHORT, "--out", str(tmp_path / "o")], *words)
    assert not (tmp_path / "o").exists()


def test_directories_devices_and_missing_files(tmp_path, capsys):
    refused(capsys, ["run", str(tmp_path)], "existing YAML file")
    refused(capsys, ["run", "/dev/zero"], "existing YAML file")
    refused(capsys, ["run", str(tmp_path / "missing.yaml")], "existing YAML file")
    big = tmp_path / "big.yaml"
    big.write_text("name: x\n" + "#" * (2 << 20) + "\n")
    refused(capsys, ["run", str(big)], "at most")


# ----------------------------------------------------------------------------------------------- --set

def test_set_does_not_depend_on_the_order(capsys):
    a = refused(capsys, ["run", "paper_simulation", "--set", "reference.frequency=1", "--set", "reference.kind=step"],
                "reference.frequency")
    b = refused(capsys, ["run", "paper_simulation", "--set", "reference.kind=step", "--set", "reference.frequency=1"],
                "reference.frequency")
    assert a == b
    for order in ((0, 1), (1, 0)):
        sets = ["reference.kind=step", "reference.amplitude=2.5"]
        sc = load_scenario("paper_simulation", [sets[i] for i in order])
        assert sc.reference.kind == "step" and sc.reference.amplitude == 2.5


@pytest.mark.parametrize("sets, key", [
    (["sim.duration=1", "sim.duration=2"], "sim.duration"),
    (["sim={duration: 1}", "sim.duration=2"], "sim.duration"),
    (["reference={kind: step}", "reference.kind=ramp"], "reference.kind"),
])
def test_a_key_set_twice_or_with_its_section_is_refused(capsys, sets, key):
    for order in (sets, sets[::-1]):
        refused(capsys, ["run", "paper_simulation", *[x for s in order for x in ("--set", s)]], key)


@pytest.mark.parametrize("assignment, words", [
    ("sim.duration", ("KEY=VALUE",)), ("=1", ("dotted key",)), ("sim..duration=1", ("dotted key",)),
    ("controller.kp=[1", ("controller.kp", "valid YAML")), ("sim={seed: 1, seed: 2}", ("sim.seed", "each key once")),
    ("name=!!python/name:os.system", ("without tags",)), ("sim.duration.x=1", ("sim.duration", "sub-key")),
    ("controller.kp=" + "9" * 5000, ("4300 digits",)), ("sim.seed=-1", ("sim.seed",)),
    # a step count that overflows (inf control steps): refused by the validation, no OverflowError
    ("sim.duration=1e308", ("sim.duration", "at most 1e+07 s", "1e+10 control steps")),
    ("sim={timestep: 5.0e-324, control_period: 5.0e-324}", ("sim.duration", "control steps")),
    # above the Nyquist frequency of the control period no chatter can be measured: never judged
    ("metrics.chatter_cutoff_hz=500", ("metrics.chatter_cutoff_hz", "Nyquist", "500 Hz")),
])
def test_bad_set_values(capsys, assignment, words):
    refused(capsys, ["run", "paper_simulation", "--set", assignment], *words)


# ----------------------------------------------------------------------------------------------- flags

@pytest.mark.parametrize("extra, words", [
    (["--random", "sim.seed=uniform(0,10)", "--n", "3"], ("sim.seed", "float-valued", "int")),
    (["--random", "controller.kind=uniform(0,1)", "--n", "3"], ("controller.kind", "float-valued", "str")),
    (["--random", "controller.use_w_hat=uniform(0,1)", "--n", "3"], ("controller.use_w_hat", "bool")),
    (["--random", "sim.nope=uniform(0,1)", "--n", "3"], ("sim.nope", "no such key")),
    (["--random", "plant=uniform(0,1)", "--n", "3"], ("plant", "section")),
    (["--random", "plant.load_inertia=uniform(-3,-1)", "--n", "3"], ("plant.load_inertia", "every one of the 3")),
    (["--grid", "controller.kp=5,10", "--n", "3"], ("--n", "--random")),
    (["--grid", "controller.kp=5,10", "--seed", "3"], ("--seed", "--random")),
    (["--grid", "controller.kp=5,10", "--scheduler", "tcp://127.0.0.1:1"], ("--scheduler", "--executor dask")),
    (["--grid", "controller.kp=5,10", "--chunk", "8"], ("--chunk", "--executor dask")),
    (["--grid", "controller.kp=5,10", "--executor", "dask"], ("--scheduler",)),
    (["--grid", "controller.kp=5,10", "--executor", "dask", "--scheduler", "tcp://x:1", "--threads", "2"], ("--threads",)),
    (["--grid", "controller.kp=5,10", "--set", "controller.kp=3"], ("controller.kp", "--set")),
    (["--grid", "controller.kp=5,[1"], ("controller.kp", "valid YAML")),
    # refused before anything is drawn (10^10 draws would not finish)
    (["--random", "controller.kp=uniform(5,20)", "--n", "10000000000"], ("--n", "at most 1000000 variants")),
    (["--grid", "controller.kp=" + ",".join(map(str, range(1, 1001))), "--grid",
      "controller.kd=" + ",".join(map(str, range(1, 1002)))], ("--grid", "1001000 variants")),
])
def test_sweep_flags_without_effect_and_bad_random_keys(tmp_path, capsys, extra, words):
    out = tmp_path / "sw"
    refused(capsys, ["sweep", "paper_simulation", "--set", "sim.duration=0.05", "--out", str(out), *extra], *words)
    assert not out.exists()


def test_sweep_applies_a_swept_kind_before_the_base_set():
    # --set reference.amplitude applies to each swept kind (it is not dropped by the kind's reset)
    from actuator_bench.runs.sweep import build_variants, parse_sweep

    spec = parse_sweep(["reference.kind=sine,step"], [], 0, 0)
    scs, status = build_variants("paper_simulation", ["reference.amplitude=0.7"], spec)
    assert [s.reference.kind for s in scs] == ["sine", "step"] and all(s.reference.amplitude == 0.7 for s in scs)


def test_other_commands_refuse_sets_and_flags_that_do_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)   # the commands' default output directories are under the cwd
    refused(capsys, ["compare", "paper_simulation", "--set", "controller.kind=paper"], "controller.kind", "--variants")
    refused(capsys, ["probe", "friction", "paper_simulation", "--set", "controller.kp=20"], "controller.kp", "probes read")
    refused(capsys, ["probe", "backlash", "paper_simulation", "--set", "sim.duration=2"], "sim.duration")
    refused(capsys, ["run", "paper_simulation", "--rerun-url", "rerun+http://127.0.0.1:9/proxy"], "--rerun-url", "connect")
    refused(capsys, ["run", "paper_simulation", "--rerun", "save", "rerun+http://127.0.0.1:9/proxy"], "unrecognized")
    refused(capsys, ["run", "paper_simulation", "--rerun", "bogus"], "--rerun")
    refused(capsys, ["bench", "--repeat", "0"], "--repeat")
    refused(capsys, ["bench", "--bogus"], "unrecognized")
    refused(capsys, ["bench", "--kind", "nope", "--repeat", "1", "--sweep-n", "0"], "controller.kind")
    assert list(tmp_path.iterdir()) == []   # refused before anything was written


@pytest.mark.slow
def test_rerun_mode_before_the_scenario_keeps_the_scenario(tmp_path):
    pytest.importorskip("rerun")
    p = subprocess.run([sys.executable, "-m", "actuator_bench", "run", "--rerun", "save", "paper_simulation",
                        "--set", "sim.duration=0.2", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "recording.rrd").is_file() and (tmp_path / "traces.npz").is_file()


# ----------------------------------------------------------------------------------------------- integrators

@pytest.mark.slow
def test_every_offered_integrator_runs_without_warnings_and_sticks():
    offered = SimConfig.__dataclass_fields__["integrator"].metadata["choices"]
    assert set(offered) == set(_INTEGRATORS)
    for name in offered:
        sc = load_scenario("paper_simulation", [f"sim.integrator={name}", "sim.duration=2"])
        res = run_scenario(sc)
        assert res.diverged is None, (name, res.diverged)   # the runner stops at any MuJoCo warning
        w = np.abs(res.traces["omega_reducer"])
        assert (w < rest_velocity(sc)).mean() > 0.2, name   # the reducer sticks at the start (below breakaway)
        fr = probe_friction(sc, points_per_decade=1, ramp_time=5.0)
        assert abs(fr.creep_displacement_90) <= 2e-5, name        # 90 % of breakaway held 2 s: does not move
        assert fr.slide_displacement_110 > 0.05, name              # 110 %: slides
        assert fr.worst_error_rel <= 0.01, (name, fr.worst_error_rel)
        assert abs(fr.breakaway_measured - 9.5) <= 0.01, name
        bl = probe_backlash(sc, points=25)
        assert bl.worst_error_rel <= 0.02 and bl.worst_inside_rel <= 0.01, (name, bl.worst_error_rel)


@pytest.mark.slow
def test_discrete_integrator_through_the_cli(tmp_path):
    p = subprocess.run([sys.executable, "-m", "actuator_bench", "run", "paper_simulation", "--set", "sim.integrator=discrete",
                        "--set", "sim.duration=0.2", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and p.stderr == "", p.stderr


def test_a_name_too_long_for_a_directory_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, "s.yaml", "name: " + "a" * 300 + "\nsim: {duration: 0.01}\n")
    refused(capsys, ["run", path], "name", "at most 255 characters", "or give --out")
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_figures_refuses_a_time_trace_that_is_not_increasing(tmp_path, capsys):
    run = tmp_path / "run"
    assert cli.main(["run", "paper_simulation", "--set", "sim.duration=0.05", "--out", str(run)]) == 0
    with np.load(run / "traces.npz") as z:
        traces = {k: z[k] for k in z.files}
    capsys.readouterr()
    for bad in (np.full_like(traces["time"], np.nan), traces["time"][::-1].copy()):
        np.savez(run / "traces.npz", **{**traces, "time": bad})
        refused(capsys, ["figures", str(run)], "traces.npz", "time is not finite and increasing")
    assert not (run / "figures").exists()
