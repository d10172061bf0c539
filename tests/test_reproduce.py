"""``actuator-bench reproduce``: the LuGre 1995 experiments through the command line.

The numbers the command writes are compared with the study's own functions called directly (the
physics is tested against independent Radau solutions in tests/test_lugre1995.py); here: the keys
issue 20 names, the same numbers, the files, bad input, a stop. In-process (``cli_in_process``) but
for one real-executable run (``slow``)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from actuator_bench.plant import native
from actuator_bench.studies import lugre1995 as L

#: the keys issue 20 names for each experiment
STICK_SLIP_KEYS = ("period_s", "spring_force_min_N", "spring_force_max_N", "peak_velocity")
CORNERS = {"10", "15", "25", "35", "40", "50", "60"}


def _files(d):
    return sorted(p.name for p in d.iterdir())


@pytest.fixture(scope="module")
def direct():
    """The study's functions called directly on the paper's parameters, once for the module's tests (with the
    plant's native callbacks installed, as the command installs them: without them the mass has no LuGre element)."""
    native.install()
    p = L.Lugre1995()
    return {"stick_slip": L.stick_slip(p).metrics, "frictional_lag": L.frictional_lag(p).metrics}


def test_reproduce_writes_the_functions_numbers_and_the_files(tmp_path, cli_in_process, direct):
    out = tmp_path / "r"
    r = cli_in_process("reproduce", "lugre1995", "--out", out, "--experiments", "stick_slip,frictional_lag",
                       "--no-convergence", "-q")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""                                   # --quiet: no progress, nothing else
    doc = json.loads((out / "lugre1995.json").read_text())
    for key in STICK_SLIP_KEYS:
        assert isinstance(doc["stick_slip"][key], float) and doc["stick_slip"][key] == direct["stick_slip"][key]
    assert [o["omega_rad_s"] for o in doc["frictional_lag"]["omegas"]] == [1.0, 10.0, 25.0]
    for o, d in zip(doc["frictional_lag"]["omegas"], direct["frictional_lag"]["omegas"]):
        assert o["friction_accelerating_N"] == d["friction_accelerating_N"]
        assert o["friction_decelerating_N"] == d["friction_decelerating_N"]
    assert "convergence" not in doc and "unfinished" not in doc
    assert {"presliding", "breakaway_vs_rate", "pid_hunting"}.isdisjoint(doc)
    assert _files(out) == sorted(L.output_names(["stick_slip", "frictional_lag"]))
    assert (out / "stick_slip.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv = np.loadtxt(out / "stick_slip.csv", delimiter=",", skiprows=1)
    assert csv[:, 4] == pytest.approx(2.0 * (csv[:, 2] - csv[:, 1]), abs=1e-8)     # spring force k (y - x)
    # stdout: the headline numbers, as the JSON has them
    assert f"period_s {doc['stick_slip']['period_s']:.6g} s" in r.stdout
    assert r.stdout.rstrip().splitlines()[-1].startswith(f"-> {out / 'lugre1995.json'}")


def test_reproduce_replaces_an_earlier_reproduction_and_leaves_other_files(tmp_path, cli_in_process):
    out = tmp_path / "r"
    out.mkdir()
    for name in ("pid_hunting.csv", "pid_hunting.png", "lugre1995.json", "mine.txt"):
        (out / name).write_text("earlier")
    r = cli_in_process("reproduce", "lugre1995", "--out", out, "--experiments", "frictional_lag", "--no-convergence", "-q")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0] == f"replacing the earlier outputs in {out}: lugre1995.json, pid_hunting.csv, pid_hunting.png"
    # an earlier experiment's files are not left beside a lugre1995.json that does not list them; a foreign file stays
    assert _files(out) == sorted(L.output_names(["frictional_lag"]) + ["mine.txt"])
    assert (out / "mine.txt").read_text() == "earlier"


@pytest.mark.slow
def test_reproduce_reports_progress_on_stderr_only(tmp_path, cli_in_process, monkeypatch):
    monkeypatch.setenv("ACTUATOR_BENCH_PROGRESS", "0.05")
    args = ["--experiments", "frictional_lag,stick_slip", "--no-convergence"]
    loud = cli_in_process("reproduce", "lugre1995", "--out", tmp_path / "loud", *args)
    quiet = cli_in_process("reproduce", "lugre1995", "--out", tmp_path / "quiet", *args, "-q")
    assert loud.returncode == quiet.returncode == 0
    lines = loud.stderr.splitlines()
    assert lines and all(ln.startswith("actuator-bench: reproduce lugre1995: ") and "% after " in ln for ln in lines)
    percents = [int(ln.split(": ")[2].split("%")[0]) for ln in lines]
    assert percents == sorted(percents) and percents[-1] < 100
    assert quiet.stderr == "" and loud.stdout.replace("loud", "quiet") == quiet.stdout


@pytest.mark.parametrize("args, key, hint", [
    (["lugre199"], "invalid choice: 'lugre199'", "did you mean lugre1995?"),
    (["lugre1995", "--experiments", "stick_slip,frictoin_lag"], "--experiments", "did you mean frictional_lag?"),
    (["lugre1995", "--experiments", "stick_slip,stick_slip"], "--experiments", "each at most once"),
    (["lugre1995", "--experiments", "stick_slip,"], "--experiments", "no empty names"),
    (["lugre1995", "--out", ""], "--out", "not empty"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, cli_in_process, args, key, hint):
    args = [a.replace("OUT", str(tmp_path)) for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "r")]
    r = cli_in_process("reproduce", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and hint in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "r").exists()


def test_a_file_as_out_is_refused(tmp_path, cli_in_process):
    f = tmp_path / "file"
    f.write_text("x")
    r = cli_in_process("reproduce", "lugre1995", "--out", f)
    assert r.returncode == 2 and "--out" in r.stderr and "existing file" in r.stderr and f.read_text() == "x"


def test_ctrl_c_keeps_the_finished_experiments_and_says_so(tmp_path, cli_in_process, direct):
    out = tmp_path / "r"

    def interrupt_once_stick_slip_is_written() -> None:
        t0 = time.monotonic()
        while not (out / "stick_slip.png").exists() and time.monotonic() - t0 < 120:
            time.sleep(0.01)
        time.sleep(0.2)                        # into pid_hunting
        os.kill(os.getpid(), signal.SIGINT)    # the main thread's handler (the command's) sets the stop flag

    t = threading.Thread(target=interrupt_once_stick_slip_is_written, daemon=True)
    t.start()
    r = cli_in_process("reproduce", "lugre1995", "--out", out, "--experiments", "stick_slip,pid_hunting", "-q")
    t.join(timeout=5)
    assert r.returncode == 130
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert lines[0].startswith("actuator-bench: stopped by SIGINT: in pid_hunting; 1 of 2 experiments finished; "
                               "kept stick_slip (CSV, PNG)")
    doc = json.loads((out / "lugre1995.json").read_text())
    assert doc["unfinished"] == {"stopped_in": "pid_hunting", "reason": "Interrupted: SIGINT", "finished": ["stick_slip"]}
    assert doc["stick_slip"]["period_s"] == direct["stick_slip"]["period_s"]
    assert _files(out) == sorted(L.output_names(["stick_slip"]))         # nothing of pid_hunting


@pytest.mark.slow
def test_the_executable_reproduces_all_five_with_every_key_issue_20_names(tmp_path):
    out = tmp_path / "r"
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "reproduce", "lugre1995", "--out", str(out)],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "lugre1995.json").read_text())
    p = L.Lugre1995()
    direct = {name: fn(p).metrics for name, fn in L.EXPERIMENTS.items()}
    for key in STICK_SLIP_KEYS:
        assert doc["stick_slip"][key] == direct["stick_slip"][key]
    assert set(doc["presliding"]["displacement_um"]) == CORNERS
    assert doc["presliding"]["displacement_um"] == direct["presliding"]["displacement_um"]
    for o, d in zip(doc["frictional_lag"]["omegas"], direct["frictional_lag"]["omegas"], strict=True):
        assert (o["omega_rad_s"], o["friction_accelerating_N"], o["friction_decelerating_N"]) == \
            (d["omega_rad_s"], d["friction_accelerating_N"], d["friction_decelerating_N"])
    assert doc["breakaway_vs_rate"]["rate_N_per_s"] == list(L.BREAKAWAY_RATES)
    assert doc["breakaway_vs_rate"]["breakaway_force_N"] == direct["breakaway_vs_rate"]["breakaway_force_N"]
    assert isinstance(doc["breakaway_vs_rate"]["detector"], str)
    assert doc["pid_hunting"]["slip_interval_s"] == direct["pid_hunting"]["slip_interval_s"]
    assert doc["pid_hunting"]["rest_offset"] == direct["pid_hunting"]["rest_offset"]
    conv = doc["convergence"]
    assert conv["half_timestep_s"] == p.timestep / 2 and set(L.EXPERIMENTS) <= set(conv)
    assert _files(out) == sorted(L.output_names())
    assert len(r.stdout.strip().splitlines()) == 1 + 5 + 1 + 1      # title, an experiment each, convergence, files
