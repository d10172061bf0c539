"""Never lose work: interrupts with real signals, output directories checked first, atomic files,
directory reuse, scenario names that cannot escape, flat memory for long runs, exact live chunks.

The interrupts and the refusals that must return before a long simulation run the real executable
(``cli``, ``start``: a timeout bounds them); directory reuse and scenario names call the command line
in-process (``cli_in_process``)."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.outputs.files import atomic_path, open_traces, write_npz, write_run
from actuator_bench.runs.runner import run_scenario
from actuator_bench.runs.stop import StopRequest

CMD = [sys.executable, "-m", "actuator_bench"]


def cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*CMD, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)


def start(*args: str, cwd: Path | None = None) -> subprocess.Popen:
    return subprocess.Popen([*CMD, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd)


def wait_for(cond, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    """Poll until ``cond()`` (the command has started stepping); fail if the process ended first."""
    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "the command never started stepping"
        time.sleep(0.05)


def stepping(run_dir: Path, rows: int = 3000):
    """True once the run streaming into ``run_dir`` has written ``rows`` samples of its time trace."""
    f = run_dir / ".traces.partial" / "traces" / "time.npy"
    return lambda: f.is_file() and f.stat().st_size >= 128 + 8 * rows


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, lines
    assert "Traceback" not in text
    return lines[0]


# ------------------------------------------------------------------------------------------ interrupts

@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130),
                                         pytest.param(signal.SIGTERM, 143, marks=pytest.mark.slow)])   # the executable
def test_run_stops_at_the_next_step_and_writes_what_it_has(tmp_path, sig, status):
    out = tmp_path / "run"
    p = start("run", "paper_simulation", "--set", "sim.duration=500", "--out", str(out))
    wait_for(stepping(out), p)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == status
    assert signal.Signals(sig).name in one_line(err)
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "interrupted" and m["interrupted_by"] == signal.Signals(sig).name
    assert 0 < m["control_steps"] < 500_000 and m["sim_time_s"] == pytest.approx(m["control_steps"] * 1e-3)
    assert m["interrupted_at_time"] == m["sim_time_s"]
    with np.load(out / "traces.npz") as z:
        assert {z[c].shape for c in z.files} == {(m["control_steps"],)}   # every trace cut to the same length
        assert np.array_equal(z["time"], np.arange(m["control_steps"]) * 1e-3)
    assert "duration: 500.0" in (out / "scenario.yaml").read_text()
    assert not (out / ".traces.partial").exists() and not list(out.glob(".*.tmp-*"))


@pytest.mark.slow
def test_a_second_sigint_never_crashes_the_run(tmp_path):
    out = tmp_path / "run"
    p = start("run", "paper_simulation", "--set", "sim.duration=500", "--out", str(out))
    wait_for(stepping(out), p)
    p.send_signal(signal.SIGINT)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130
    one_line(err)
    assert json.loads((out / "metrics.json").read_text())["status"] == "interrupted"


@pytest.mark.slow
def test_compare_keeps_the_finished_variants_and_the_partial_one(tmp_path):
    out = tmp_path / "cmp"
    p = start("compare", "paper_simulation", "--variants", "pd,paper_smooth,coulomb_ff", "--set", "sim.duration=300",
              "--out", str(out))
    wait_for(stepping(out / "paper_smooth"), p, timeout=300)
    p.send_signal(signal.SIGINT)
    table, err = p.communicate(timeout=120)
    assert p.returncode == 130
    assert "1 of 3 variants finished" in one_line(err)
    doc = json.loads((out / "compare.json").read_text())
    assert doc["status"] == "interrupted" and sorted(doc["variants"]) == ["paper_smooth", "pd"]
    assert doc["variants"]["pd"]["status"] == "ok" and doc["variants"]["pd"]["control_steps"] == 300_000
    cut = doc["variants"]["paper_smooth"]
    assert cut["status"] == "interrupted" and 0 < cut["control_steps"] < 300_000
    # the variant cut short is listed with its partial metrics, never ranked nor given a rank number
    assert math.isfinite(cut["rms_error"]) and cut["interrupted_at_time"] == cut["sim_time_s"]
    assert doc["ranking"] == (["pd"] if doc["variants"]["pd"]["acceptable"] else [])
    row = next(line for line in table.splitlines() if " paper_smooth " in line)
    assert row.split()[0] == "-" and "not ranked" in row and "UNACCEPTABLE" not in row, row
    assert f"interrupted at t={cut['sim_time_s']:.6g} s of 300 s" in row, row
    for v in ("pd", "paper_smooth"):
        m = json.loads((out / v / "metrics.json").read_text())
        assert m["control_steps"] == doc["variants"][v]["control_steps"]
        with np.load(out / v / "traces.npz") as z:
            assert {z[c].shape for c in z.files} == {(m["control_steps"],)}
    assert not (out / "coulomb_ff").exists()


def _sweep_rows(path: Path) -> list[dict[str, str]]:
    import csv

    with path.open() as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_sweep_marks_what_did_not_finish_interrupted(tmp_path):
    out = tmp_path / "sw"
    out.mkdir()
    (out / "sweep.csv").write_text("an earlier sweep's\n")   # so that the sweep says when it starts (stdout)
    p = start("sweep", "paper_simulation", "--grid", "controller.kp=5,10,20,40", "--set", "sim.duration=600",
              "--out", str(out))
    assert "replacing the earlier outputs" in p.stdout.readline()   # every check passed: it builds and runs now
    time.sleep(3.0)          # the four models are built and the lanes step (a sweep streams nothing)
    assert p.poll() is None
    p.send_signal(signal.SIGINT)
    p.send_signal(signal.SIGINT)     # a second one changes nothing
    out_text, err = p.communicate(timeout=120)
    assert p.returncode == 130
    assert "marked interrupted" in one_line(err)
    rows = _sweep_rows(out / "sweep.csv")
    assert len(rows) == 4 and {r["status"] for r in rows} == {"interrupted"}
    assert all(int(r["control_steps"]) < 600_000 for r in rows)
    assert (out / "sweep.png").is_file() and (out / "summary.json").is_file()
    # each row keeps the metrics of what it simulated: those of the same variant run for as many steps
    ran = [r for r in rows if int(r["control_steps"]) > 0]
    assert ran and all(np.isfinite(float(r["rms_error"])) for r in ran), rows
    r = min(ran, key=lambda r: int(r["control_steps"]))
    k = int(r["control_steps"])
    ref = run_scenario(load_scenario("paper_simulation", [f"controller.kp={r['controller.kp']}",
                                                          f"sim.duration={k * 1e-3!r}"])).metrics
    assert ref["control_steps"] == k
    for c in ("rms_error", "max_error", "u_rms", "u_total_variation", "peak_transmitted_torque", "chatter_torque_rms"):
        assert float(r[c]) == ref[c], c          # bit-identical: a batch row is the run of that variant
    # summary.json counts them apart and judges nothing it did not finish; no line calls them unacceptable
    s = json.loads((out / "summary.json").read_text())
    assert s["pd"]["count"] == 4 and s["pd"]["interrupted"] == 4
    assert s["pd"]["acceptable_fraction"] is None and s["pd"]["worst"] is None and s["pd"]["rms_error"]["p50"] is None
    assert "4 interrupted, not judged; of the 0 finished: 0 not ok, 0 physically unacceptable" in out_text, out_text


def _stop_after(steps: int, stop: StopRequest):
    """A progress callback that asks for a stop once ``steps`` control steps are reported done (as a
    signal handler would): the loop then ends after the first step of its next block."""
    def progress(done: int, total: int) -> None:
        if done >= steps:
            stop.request()
    return progress


STOP_AT = 1024      # a whole number of the single run's (1024) and the batch's (512) blocks: both stop at 1025 steps


def test_a_compare_cut_short_lists_the_partial_variant_but_ranks_only_the_finished(tmp_path):
    from actuator_bench.runs.compare import compare, compare_document, format_table, ranking

    stop = StopRequest()
    sc = load_scenario("paper_simulation", ["sim.duration=3"])

    def run(scv, label):   # the second variant is stopped at 1025 of its 3000 steps
        return run_scenario(scv, progress=_stop_after(STOP_AT, stop) if label == "paper_smooth" else None, stop=stop)

    res = compare(sc, ["pd", "paper_smooth", "coulomb_ff"], run, stop=stop)
    assert list(res) == ["pd", "paper_smooth"]          # no variant starts after the stop
    cut = res["paper_smooth"].metrics
    assert cut["status"] == "interrupted" and cut["control_steps"] == STOP_AT + 1
    # its partial metrics are those of the same scenario run for 1025 steps; acceptable so far, with an rms
    # error below pd's (0.16 rad on 1.025 s against 1.27 rad on 3 s): ranked first were it ranked at all
    short = run_scenario(load_scenario("paper_simulation", ["controller.kind=paper_smooth", "sim.duration=1.025"])).metrics
    assert short["control_steps"] == STOP_AT + 1 and short["status"] == "ok"
    for c in ("rms_error", "max_error", "u_rms", "u_total_variation", "acceptable", "peak_transmitted_torque"):
        assert cut[c] == short[c], c
    assert cut["acceptable"] and cut["rms_error"] < res["pd"].metrics["rms_error"]
    assert ranking(res) == ["pd"] and res["pd"].metrics["acceptable"]
    doc = compare_document(res, sc.name, "interrupted")
    assert doc["ranking"] == ["pd"] and doc["variants"]["paper_smooth"]["status"] == "interrupted"
    assert doc["variants"]["paper_smooth"]["rms_error"] == cut["rms_error"]
    lines = format_table(res).splitlines()
    # the verdict's name says what it is; 3 s is shorter than the sine's period, so growth is not judged
    assert lines[2].split()[:2] == ["1", "pd"] and lines[2].endswith("physically acceptable (error growth not judged)")
    assert lines[3].split()[:2] == ["-", "paper_smooth"]
    assert lines[3].endswith("interrupted at t=1.025 s of 3 s, not ranked"), lines[3]


def test_an_interrupted_sweep_keeps_the_partial_metrics_and_counts_them_apart():
    from actuator_bench.judge.metrics import DETERMINISTIC_METRICS
    from actuator_bench.runs.sweep import parse_sweep, run_sweep, summarize

    # two model groups run one after the other: the 0.5 s one finishes (500 steps), the 3 s one is
    # stopped at STOP_AT steps into it (one Batch, nthread=1, so every row stops at the same step)
    spec = parse_sweep(["controller.kind=pd,pid", "sim.duration=0.5,3"], [], 0, 0)
    stop = StopRequest()
    rows = run_sweep("paper_simulation", [], spec, nthread=1, progress=_stop_after(500 + STOP_AT, stop), stop=stop)
    by = {tuple(ov): r for ov, r in zip(spec.variants, rows)}
    for kind in ("pd", "pid"):
        done, cut = by[(f"controller.kind={kind}", "sim.duration=0.5")], by[(f"controller.kind={kind}", "sim.duration=3")]
        assert done["status"] == "ok" and done["control_steps"] == 500
        assert cut["status"] == "interrupted" and cut["control_steps"] == STOP_AT + 1
        assert cut["interrupted_at_step"] == STOP_AT + 1 and cut["interrupted_at_time"] == pytest.approx(1.025)
        # the same metrics as `run` of that variant stopped at the same step, and as the run cut to 1.025 s
        sc = load_scenario("paper_simulation", [f"controller.kind={kind}", "sim.duration=3"])
        one_stop = StopRequest()
        one = run_scenario(sc, progress=_stop_after(STOP_AT, one_stop), stop=one_stop).metrics
        short = run_scenario(load_scenario("paper_simulation", [f"controller.kind={kind}", "sim.duration=1.025"])).metrics
        assert one["status"] == "interrupted" and one["interrupted_at_step"] == cut["interrupted_at_step"]
        for c in DETERMINISTIC_METRICS:
            for ref in (one, short):
                assert cut[c] == ref[c] or (math.isnan(cut[c]) and math.isnan(ref[c])), (kind, c, cut[c], ref[c])
        assert cut["violations"] == one["violations"]
    s = summarize(spec, rows)
    for kind in ("pd", "pid"):
        done = by[(f"controller.kind={kind}", "sim.duration=0.5")]
        assert s[kind]["count"] == 2 and s[kind]["interrupted"] == 1
        assert s[kind]["acceptable_fraction"] == (1.0 if done["acceptable"] else 0.0)       # the finished row only
        assert s[kind]["rms_error"]["max"] == done["rms_error"]
        assert s[kind]["worst"]["overrides"] == [f"controller.kind={kind}", "sim.duration=0.5"]


@pytest.mark.slow
def test_sweep_on_dask_stops_and_marks_the_chunks_not_finished(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "sw"
    out.mkdir()
    (out / "sweep.csv").write_text("an earlier sweep's\n")   # so that the sweep says when it starts (stdout)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", processes=True,
                                  dashboard_address=None) as cluster:
        p = start("sweep", "paper_simulation", "--grid", "controller.kp=5,10", "--set", "sim.duration=600",
                  "--executor", "dask", "--scheduler", cluster.scheduler_address, "--chunk", "1", "--out", str(out))
        # every check passed and the sweep submits now (a fixed sleep from the start failed on a loaded machine)
        assert "replacing the earlier outputs" in p.stdout.readline()
        time.sleep(1.0)
        assert p.poll() is None
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    assert p.returncode == 130
    one_line(err)
    rows = _sweep_rows(out / "sweep.csv")
    assert len(rows) == 2 and {r["status"] for r in rows} == {"interrupted"}


@pytest.mark.slow
def test_a_signal_while_the_command_starts_stops_it_before_anything_runs_or_is_removed(tmp_path):
    # a plug-in whose import takes a while: the signal arrives while `run` builds its controller
    (tmp_path / "slow_ctrl.py").write_text(textwrap.dedent("""
        import pathlib, time
        pathlib.Path("importing").write_text("")
        time.sleep(3.0)

        class Ctrl:
            def __init__(self, ctx):
                pass

            def update(self, m):
                return 0.0
    """))
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text("{}")      # an earlier run's: kept, nothing was simulated
    p = start("run", "paper_simulation", "--set", "controller.kind=slow_ctrl.py:Ctrl", "--set", "sim.duration=50",
              "--out", str(out), cwd=tmp_path)
    wait_for(lambda: (tmp_path / "importing").exists(), p)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143
    assert "before the run started" in one_line(err)
    assert sorted(x.name for x in out.iterdir()) == ["metrics.json"] and (out / "metrics.json").read_text() == "{}"


@pytest.mark.slow
def test_a_signal_after_the_stop_line_never_changes_the_exit_status(tmp_path):
    # the second Ctrl-C of an impatient user arrives while the process exits: still 130, one line
    out = tmp_path / "run"
    p = start("run", "paper_simulation", "--set", "sim.duration=500", "--out", str(out))
    wait_for(stepping(out), p)
    p.send_signal(signal.SIGINT)
    assert p.stderr is not None
    line = p.stderr.readline()           # the command wrote its outputs and is now exiting
    try:
        p.send_signal(signal.SIGINT)
    except ProcessLookupError:   # pragma: no cover - already gone
        pass
    rest = p.communicate(timeout=60)[1]
    assert p.returncode == 130, (line, rest)
    assert "stopped by SIGINT" in one_line(line + rest)


@pytest.mark.slow
def test_a_command_that_stops_at_once_says_so_in_one_line_on_sigterm():
    p = start("check", "paper_simulation", "--set", "sim.duration=300")
    time.sleep(2.0)              # 7 runs of 300 s: seconds each
    assert p.poll() is None
    p.send_signal(signal.SIGTERM)
    p.send_signal(signal.SIGTERM)        # the second is ignored: no traceback
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143
    assert one_line(err) == "actuator-bench: stopped by SIGTERM"


def test_stop_requests_before_the_handlers_and_while_raising():
    import os

    from actuator_bench.runs import stop as st

    prev = {s: signal.getsignal(s) for s in st.SIGNALS}
    try:
        early = st.catch_early()
        os.kill(os.getpid(), signal.SIGTERM)          # while "importing": only recorded
        with st.stop_on_signals() as stop:
            assert stop is early and stop.requested and stop.exit_status == 143
            with pytest.raises(st.Interrupted) as exc:   # a command that stops at once: at entry
                with st.raise_on_signals(stop):
                    pass
            assert exc.value.signum == signal.SIGTERM
            os.kill(os.getpid(), signal.SIGINT)          # ignored from then on
        with st.stop_on_signals() as fresh:              # the early request was adopted once
            assert not fresh.requested
            with pytest.raises(st.Interrupted):
                with st.raise_on_signals(fresh):
                    os.kill(os.getpid(), signal.SIGINT)
                    time.sleep(1.0)                      # pragma: no cover - interrupted at once
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        for s, h in prev.items():
            signal.signal(s, h)


def test_the_distribution_plot_of_a_sweep_with_no_finished_draw_warns_nothing(tmp_path):
    import warnings

    from actuator_bench.runs.sweep import parse_sweep, write_plot

    spec = parse_sweep([], ["controller.kp=uniform(5,20)"], 3, 0)
    rows = [{"status": "interrupted", "kind": "pd", "control_steps": 10} for _ in range(3)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")     # a matplotlib warning would be a second line on stderr
        write_plot(tmp_path / "sweep.png", spec, rows)
    assert (tmp_path / "sweep.png").stat().st_size > 0


@pytest.mark.slow
def test_a_sweep_stops_while_it_connects_to_a_dask_scheduler(tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "sw"
    out.mkdir()
    (out / "sweep.csv").write_text("an earlier sweep's\n")   # so that the sweep says when it starts (stdout)
    # nothing listens on port 1: the client retries until its 10 s timeout (then exit 2)
    p = start("sweep", "paper_simulation", "--grid", "controller.kp=5,10", "--executor", "dask",
              "--scheduler", "tcp://127.0.0.1:1", "--out", str(out))
    assert "replacing the earlier outputs" in p.stdout.readline()   # checks passed: it connects now
    time.sleep(1.0)
    assert p.poll() is None
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "0 of 2 variants finished" in one_line(err)
    assert {r["status"] for r in _sweep_rows(out / "sweep.csv")} == {"interrupted"}


@pytest.mark.slow
def test_a_server_that_is_not_a_dask_scheduler_is_one_line(tmp_path):
    pytest.importorskip("distributed")
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)

    def garbage() -> None:   # answers every connection with bytes that are not Dask's protocol
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            conn.sendall(b"SSH-2.0-OpenSSH_9.6\r\n" + b"\xff" * 64)
            conn.close()

    threading.Thread(target=garbage, daemon=True).start()
    try:
        r = cli("sweep", "paper_simulation", "--grid", "controller.kp=5,10", "--executor", "dask", "--scheduler",
                f"tcp://127.0.0.1:{srv.getsockname()[1]}", "--out", str(tmp_path / "sw"), timeout=120)
    finally:
        srv.close()
    assert r.returncode == 2, r.stderr
    assert "--scheduler" in one_line(r.stderr) and "reachable Dask scheduler" in r.stderr


# ------------------------------------------------------------------------------------------ --out

@pytest.mark.slow
@pytest.mark.parametrize("cmd", [["run", "paper_simulation"], ["compare", "paper_simulation", "--variants", "pd"],
                                 ["sweep", "paper_simulation", "--grid", "controller.kp=5,10"]])
def test_a_bad_out_is_refused_before_anything_is_simulated(tmp_path, cmd):
    a_file = tmp_path / "f.txt"
    a_file.write_text("mine\n")
    for bad in (str(a_file), str(a_file / "sub"), "", "/proc/actuator-bench-test"):
        t0 = time.monotonic()
        # 1e4 simulated seconds would take minutes: returning in seconds means nothing was simulated
        r = cli(*cmd, "--set", "sim.duration=1e4", "--out", bad, timeout=60)
        assert time.monotonic() - t0 < 30
        assert r.returncode == 2, (bad, r.stderr)
        assert "--out" in one_line(r.stderr)
    assert a_file.read_text() == "mine\n"


@pytest.mark.slow
def test_a_duration_whose_record_cannot_fit_is_refused_with_its_size(tmp_path):
    r = cli("run", "paper_simulation", "--set", "sim.duration=1e6", "--out", str(tmp_path / "r"), timeout=60)
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert "sim.duration" in line and "free" in line and "GB" in line
    r = cli("run", "paper_simulation", "--set", "sim.duration=1e9", "--out", str(tmp_path / "r"), timeout=60)
    assert r.returncode == 2 and "control steps" in one_line(r.stderr)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("name", ["../escaped", "a/b", "/tmp/abs-escape", ".hidden"])
def test_a_scenario_name_never_names_a_directory_outside_the_output_root(tmp_path, name, cli_in_process):
    work = tmp_path / "work"
    work.mkdir()
    sc = work / "s.yaml"
    sc.write_text(f"name: {json.dumps(name)}\nsim: {{duration: 0.01}}\n")
    before = set(tmp_path.rglob("*"))
    r = cli_in_process("run", str(sc), cwd=work)
    assert r.returncode == 2 and "name" in one_line(r.stderr)
    assert set(tmp_path.rglob("*")) == before
    assert not Path("/tmp/abs-escape").exists()


# ------------------------------------------------------------------------------------------ files

def test_atomic_path_leaves_no_truncated_file(tmp_path):
    target = tmp_path / "traces.npz"
    write_npz(target, {"u": np.arange(5.0)})
    before = target.read_bytes()
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"PK\x03\x04 half a zip")
        raise RuntimeError("crash while writing")
    assert target.read_bytes() == before            # the earlier complete file, untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traces.npz"]


def test_traces_npz_is_plain_numpy_and_memory_maps(tmp_path):
    res = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.3"]))
    write_run(res, tmp_path)
    maps = open_traces(tmp_path / "traces.npz")
    with np.load(tmp_path / "traces.npz") as z:
        assert set(z.files) == set(res.traces) == set(maps)
        for c in z.files:
            assert isinstance(maps[c], np.memmap)
            assert np.array_equal(z[c], res.traces[c]) and np.array_equal(maps[c], res.traces[c])


def test_a_reused_directory_keeps_foreign_files_and_replaces_ours(tmp_path, cli_in_process):
    out = tmp_path / "run"
    (out / "figures").mkdir(parents=True)
    for f in ("recording.rrd", "traces.npz", "metrics.json", "figures/fig07_tracking.png", ".traces.npz.tmp-abc.npz"):
        (out / f).write_text("old")
    (out / "notes.txt").write_text("foreign")
    r = cli_in_process("run", "paper_simulation", "--set", "sim.duration=0.2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    said = [x for x in r.stdout.splitlines() if x.startswith("replacing")]
    assert len(said) == 1 and all(n in said[0] for n in ("recording.rrd", "figures/", "traces.npz", "metrics.json"))
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "notes.txt", "scenario.yaml", "traces.npz"]
    assert (out / "notes.txt").read_text() == "foreign"
    with np.load(out / "traces.npz") as z:
        assert z["time"].size == 200


@pytest.mark.slow
def test_a_reused_compare_directory_drops_the_variants_of_the_earlier_compare(tmp_path):
    out = tmp_path / "cmp"
    assert cli("compare", "paper_simulation", "--variants", "pd,coulomb_ff", "--set", "sim.duration=0.2",
               "--out", str(out)).returncode == 0
    (out / "pd" / "mine.txt").write_text("foreign")
    r = cli("compare", "paper_simulation", "--variants", "pd", "--set", "sim.duration=0.2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert not (out / "coulomb_ff").exists() and (out / "pd" / "mine.txt").read_text() == "foreign"
    assert list(json.loads((out / "compare.json").read_text())["variants"]) == ["pd"]


# ------------------------------------------------------------------------------------------ long runs

_PEAK = textwrap.dedent("""
    import resource, sys
    from actuator_bench.cli import main
    status = main(sys.argv[1:])
    print("PEAK_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    sys.exit(status)
""")


def _peak_kb(tmp_path: Path, duration: float) -> int:
    r = subprocess.run([sys.executable, "-c", _PEAK, "run", "paper_simulation", "--set", f"sim.duration={duration}",
                        "--out", str(tmp_path / f"d{duration:g}")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return int(r.stdout.split("PEAK_KB")[1].split()[0])


@pytest.mark.slow
def test_peak_memory_does_not_grow_with_the_duration(tmp_path):
    # 100x the duration (300 000 control steps, 60 MB of traces): peak RSS within 1.25x the short run's
    short, long = _peak_kb(tmp_path, 3.0), _peak_kb(tmp_path, 300.0)
    assert long < 1.25 * short, (short, long)
    with np.load(tmp_path / "d300" / "traces.npz") as z:
        assert z["time"].size == 300_000


def test_live_chunks_honour_chunk_steps_exactly_and_record_every_keeps_metrics_at_every_step():
    class Chunks:
        def __init__(self):
            self.sizes, self.firsts, self.blocks = [], [], []

        def start(self, scenario, built, columns, n_samples):
            self.columns = columns

        def chunk(self, rows, first_row):
            self.sizes.append(rows.shape[0])
            self.firsts.append(first_row)
            self.blocks.append(rows.copy())

        def finish(self, traces, metrics):
            self.traces = traces

    sc = load_scenario("paper_simulation", ["sim.duration=2.35", "controller.kind=paper_smooth"])
    obs = Chunks()
    full = run_scenario(sc, observers=[obs], chunk_steps=100)
    assert obs.sizes == [100] * 23 + [50] and obs.firsts == list(range(0, 2350, 100))
    got = np.concatenate(obs.blocks)
    for i, c in enumerate(obs.columns):
        assert np.array_equal(got[:, i], full.traces[c]), c
    sc3 = load_scenario("paper_simulation", ["sim.duration=2.35", "controller.kind=paper_smooth", "record.every=3"])
    obs3 = Chunks()
    dec = run_scenario(sc3, observers=[obs3], chunk_steps=100)
    assert obs3.sizes == [100] * 7 + [84]       # ceil(2350 / 3) = 784 stored rows
    for c, v in full.traces.items():
        assert np.array_equal(dec.traces[c], v[::3]), c
    for k, v in full.metrics.items():           # metrics still on every control step: the same bits
        if k not in ("wall_time_s", "realtime_factor"):
            assert dec.metrics[k] == v or (v != v and dec.metrics[k] != dec.metrics[k]), k
    assert dec.metrics["record_every"] == 3
    r = subprocess.run([*CMD, "sweep", "paper_simulation", "--grid", "record.every=1,2"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "record.every" in one_line(r.stderr)
