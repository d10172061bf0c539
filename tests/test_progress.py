"""Progress of the long commands (actuator_bench/cli/progress.py): the ETA from the measured rate, the bar on a
terminal, the lines off it, --quiet, and the commands' stdout unchanged by any of it.

The suite runs with ACTUATOR_BENCH_PROGRESS=off (tests/conftest.py: other tests count a command's stderr
lines); the tests here set the interval themselves.
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys

import pytest

from actuator_bench.cli.progress import ENV, Progress, duration_text, eta, interval_from_env
from actuator_bench.config.scenario import load_scenario
from actuator_bench.studies.check import check_timestep


class Clock:
    """A fake monotonic clock [s], moved by hand."""

    def __init__(self, t: float = 0.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


LINE = re.compile(r"^actuator-bench: (?P<what>.+): (?P<pct>\d+)% after (?P<el>\d+) s, ETA (?P<eta>\d+ s|\?)$")


def test_the_eta_is_the_work_left_at_the_rate_measured_since_the_first_report():
    clock = Clock(100.0)
    out = io.StringIO()
    p = Progress("job", stream=out, interval=5.0, clock=clock)
    clock.t = 108.0                     # 8 s of set-up (model build) before the first report: not in the rate
    p(50, 1000)
    reports = [(113.0, 160), (120.0, 430), (131.0, 640)]
    for t, done in reports:
        clock.t = t
        p(done, 1000)
    got = [LINE.match(ln) for ln in out.getvalue().splitlines()]
    assert all(got) and len(got) == 4, out.getvalue()   # one line per report: each >= 5 s after the last
    assert got[0]["eta"] == "?" and got[0]["pct"] == "5" and got[0]["el"] == "8"   # one report: no rate yet
    for m, (t, done) in zip(got[1:], reports):
        rate = (done - 50) / (t - 108.0)              # units/s since the first report
        assert m["eta"] == f"{round((1000 - done) / rate)} s", (m.group(0), rate)
        assert m["pct"] == str(int(100 * done / 1000)) and m["el"] == str(round(t - 100.0))
    assert [m["eta"] for m in got[1:]] == ["38 s", "18 s", "14 s"]
    assert eta(640, 1000, 108.0, 50, 131.0) == pytest.approx((1000 - 640) * 23.0 / 590)


def test_no_rate_no_eta_and_no_line_before_the_interval_at_the_end_or_quietly():
    assert eta(10, 100, 1.0, 10, 5.0) is None and eta(20, 100, 1.0, 10, 1.0) is None
    clock, out = Clock(), io.StringIO()
    p = Progress("job", stream=out, interval=10.0, clock=clock)
    for t, done in [(1.0, 1), (9.9, 50), (10.0, 100)]:   # the last at 100 %: the command ends, no line
        clock.t = t
        p(done, 100)
    assert out.getvalue() == ""
    clock.t = 10.0
    p(60, 120)                                       # 10 s after the start: a line; its ETA has a rate now
    assert LINE.match(out.getvalue().strip())["eta"] != "?"
    for kw in ({"quiet": True}, {"interval": None}):
        clock, out = Clock(), io.StringIO()
        p = Progress("job", stream=out, clock=clock, **({"interval": 1.0} | kw))
        for t in range(1, 30):
            clock.t = float(t)
            p(t, 100)
        p.close()
        assert out.getvalue() == "", kw


def test_on_a_terminal_a_bar_with_elapsed_time_and_eta_redrawn_in_place(monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")             # room for the full 30-character bar
    clock, out = Clock(), Tty()
    p = Progress("run x", stream=out, interval=None, clock=clock, delay=2.0)
    clock.t = 1.0
    p(10, 100)
    assert out.getvalue() == ""                      # a short command shows no bar
    for t, done in [(3.0, 30), (3.1, 31), (4.0, 50)]:
        clock.t = t
        p(done, 100)
    draws = out.getvalue().split("\r")[1:]
    assert len(draws) == 2                           # 3.1 s: within the 0.2 s refresh, not drawn
    assert re.search(r"\[#{9} {21}\]  30\.0% 3 s, ETA 7 s", draws[0]), draws    # 20 units in 2 s, 70 left
    assert re.search(r"\[#{15} {15}\]  50\.0% 4 s, ETA 4 s", draws[-1]), draws   # 40 units in 3 s, 50 left
    assert "\n" not in out.getvalue()
    p.close()
    assert out.getvalue().endswith("\n")
    assert duration_text(59.4) == "59 s" and duration_text(7322) == "2 h 02 min"


def test_a_part_reports_into_the_whole():
    clock, out = Clock(), Tty()
    p = Progress("compare x", stream=out, interval=None, clock=clock, delay=0.0)
    part = p.part(300, 1000, scale=2.0, detail="b, 2 of 3")
    clock.t = 1.0
    part(100, 350)                                   # the part's own total is not the whole's
    last = out.getvalue().split("\r")[-1]
    assert "compare x (b, 2 of 3) [" in last and " 50.0% " in last, last   # 300 + 2*100 of 1000


def test_the_interval_comes_from_the_environment_and_a_bad_one_is_refused_in_one_line(tmp_path):
    assert interval_from_env({ENV: " 0.25 "}) == 0.25 and interval_from_env({ENV: "OFF"}) is None
    for bad in ("0", "-1", "nan", "inf", "ten"):
        with pytest.raises(ValueError, match=ENV):
            interval_from_env({ENV: bad})
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "run", "paper_simulation", "--set", "sim.duration=0.1",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, **{ENV: "ten"}))
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and ENV in lines[0] and "'ten'" in lines[0] and "Traceback" not in r.stderr
    assert not list(tmp_path.iterdir())              # refused before anything ran


def _cli(args, env_value, cwd):
    return subprocess.run([sys.executable, "-m", "actuator_bench", *args], capture_output=True, text=True,
                          timeout=600, cwd=cwd, env=dict(os.environ, **{ENV: env_value}))


@pytest.mark.slow   # the real executable, twice per case, 20 s of simulated time (reproduce's in-process test is fast)
@pytest.mark.parametrize("args, label", [
    (["compare", "paper_simulation", "--variants", "pd,paper_smooth,coulomb_ff", "--set", "sim.duration=20"],
     r"compare paper_simulation \((pd|paper_smooth|coulomb_ff), [123] of 3\)"),
    (["sweep", "paper_simulation", "--grid", "controller.kp=5,10,20,40", "--set", "sim.duration=20"],
     r"sweep paper_simulation \(4 variants\)"),
])
def test_off_a_terminal_progress_lines_go_to_stderr_and_quiet_silences_them_stdout_unchanged(tmp_path, args, label):
    loud = _cli([*args, "--out", "loud"], "0.2", tmp_path)
    quiet = _cli([*args, "--out", "quiet", "--quiet"], "0.2", tmp_path)
    assert loud.returncode == 0 == quiet.returncode, (loud.stderr, quiet.stderr)
    lines = loud.stderr.splitlines()
    assert len(lines) >= 2, loud.stderr                  # a second or more of stepping at a 0.2 s interval
    for ln in lines:                                     # nothing else on stderr, and each line is one report
        m = LINE.match(ln)
        assert m and re.fullmatch(label, m["what"]), ln
    pcts = [int(LINE.match(ln)["pct"]) for ln in lines]
    assert pcts == sorted(pcts) and pcts[-1] < 100
    assert quiet.stderr == ""
    # the results on stdout and in the files are the same with and without progress
    assert loud.stdout.replace("loud", "quiet") == quiet.stdout
    name = "compare.json" if args[0] == "compare" else "sweep.csv"
    if name == "sweep.csv":
        assert (tmp_path / "loud" / name).read_text() == (tmp_path / "quiet" / name).read_text()


def test_check_reports_the_physics_steps_of_its_runs():
    # h, h/2, h/4 cost 1 + 2 + 4 control periods' worth of steps at h per control step (the doctest's scenario
    # converges at h: three runs)
    sc = load_scenario("paper_simulation", ["sim.duration=1"])
    seen = []
    res = check_timestep(sc, progress=lambda d, t: seen.append((d, t)))
    assert len(res["steps"]) == 3
    n = sc.sim.n_control
    assert {t for _, t in seen} == {7 * n}
    done = [d for d, _ in seen]
    assert done == sorted(done) and done[-1] == 7 * n
    assert n in done and 3 * n in done                   # the ends of the runs at h and h/2
