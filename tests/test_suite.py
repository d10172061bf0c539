"""The standard task suite (``actuator-bench suite``): its tasks, the scorecard's numbers against an
independent computation from the results, the ranking rule, the self-contained report, what a stop
leaves (never ranked), and the refusals (one line, exit 2, nothing written)."""

from __future__ import annotations

import base64
import dataclasses
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from actuator_bench.config.scenario import with_kind
from actuator_bench.runs.runner import run_scenario
from actuator_bench.runs.stop import StopRequest
from actuator_bench.runs.suite import (
    CATEGORIES,
    TASKS,
    builtin_kinds,
    ranking,
    run_suite,
    score,
    select_tasks,
    suite_document,
    worst_task,
)

#: two cheap tasks of two categories (a 10 s bench sine, a 6 s bench step): every kind on ~50k control steps
CHEAP = "sine_bench,step_small_bench"


def _short(names: str, duration: float) -> tuple:
    """The named tasks with their duration cut to ``duration`` [s] (a test's reduced task set)."""
    return tuple(dataclasses.replace(t, overrides=tuple(o for o in t.overrides if not o.startswith("sim.duration="))
                                     + (f"sim.duration={duration}",)) for t in select_tasks(names))


def test_the_suite_has_at_least_12_tasks_in_6_categories_each_valid_and_none_sets_the_controller():
    assert len(TASKS) >= 12 and len(CATEGORIES) >= 6
    assert len({t.name for t in TASKS}) == len(TASKS)
    # the categories: tracking, steps, slow ramp, disturbance, kick, mismatch, LuGre, voltage drive, motors, encoders
    for c in ("tracking", "step", "stick_slip", "disturbance", "kick", "mismatch", "lugre", "voltage_drive", "motors",
              "encoders"):
        assert c in CATEGORIES, c
    for t in TASKS:
        assert t.description and not any(o.startswith("controller.") for o in t.overrides), t.name
        sc = t.load()   # every override a valid key
        for k in ("pid_ff", "dob"):
            assert with_kind(sc, k).controller.kind == k
    # the categories' plants really differ from the base where they say so
    by = {t.name: t.load() for t in TASKS}
    assert by["lugre_plant"].plant.friction.model == "lugre"
    assert by["voltage_drive"].plant.motors.drive == "voltage"
    assert by["inertia_mismatch"].plant.load_inertia != by["inertia_mismatch"].nominal.load_inertia
    assert any(f.kind == "offset" for f in by["kick_offset"].plant.faults)


@pytest.mark.slow   # three kinds on two whole tasks (16 s each); the stop test below runs the suite fast on 2 s tasks
def test_suite_pd_pid_ff_dob_writes_only_suite_json_and_a_self_contained_report(tmp_path, cli_in_process):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    out = tmp_path / "out"
    r = cli_in_process("suite", "--kinds", "pd,pid_ff,dob", "--tasks", CHEAP, "--out", out, cwd=cwd)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.rglob("*")) == ["report.html", "suite.json"]
    assert list(cwd.iterdir()) == []   # nothing outside --out
    doc = json.loads((out / "suite.json").read_text())
    names = CHEAP.split(",")
    assert doc["version"] and [t["name"] for t in doc["tasks"]] == names and doc["complete"] is False
    assert all(t["category"] in CATEGORIES and t["description"] for t in doc["tasks"])
    assert set(doc["results"]) == {"pd", "pid_ff", "dob"}
    for k, per in doc["results"].items():
        for t in names:
            c = per[t]
            for key in ("rms_error", "rms_vs_pd", "acceptable", "violations"):
                assert key in c, (k, t, key)
            assert c["acceptable"] is (not c["violations"])
            # rms_vs_pd: this cell's rms over pd's on the same task (pd's own exactly 1)
            assert c["rms_vs_pd"] == c["rms_error"] / doc["results"]["pd"][t]["rms_error"]
    assert all(doc["results"]["pd"][t]["rms_vs_pd"] == 1.0 for t in names)
    # the score, computed again from the results: the geo-mean over the acceptable tasks, the unacceptable count beside it
    for k, per in doc["results"].items():
        ok = [per[t]["rms_vs_pd"] for t in names if per[t]["acceptable"]]
        s = doc["score"][k]
        assert s["unacceptable"] == sum(1 for t in names if not per[t]["acceptable"])
        if ok:
            assert s["geo_mean_rms_vs_pd"] == pytest.approx(float(np.exp(np.mean(np.log(ok)))), rel=1e-12)
        else:
            assert s["geo_mean_rms_vs_pd"] is None
    key = {k: (doc["score"][k]["unacceptable"], doc["score"][k]["geo_mean_rms_vs_pd"] or math.inf) for k in doc["results"]}
    assert doc["ranking"] == sorted(doc["results"], key=key.__getitem__) and doc["not_ranked"] == {}
    # a cell of the suite is `run` of its task alone, bit for bit (batched there, alone here)
    task = select_tasks("step_small_bench")[0]
    alone = run_scenario(with_kind(task.load(), "dob")).metrics
    assert alone["rms_error"] == doc["results"]["dob"]["step_small_bench"]["rms_error"]
    assert alone["acceptable"] == doc["results"]["dob"]["step_small_bench"]["acceptable"]
    # the page: self-contained (no URL, no script, no stylesheet link), at least 3 embedded PNG figures
    page = (out / "report.html").read_text()
    text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", page)   # the page without its embedded images
    assert not re.search(r"(?:https?:|src=['\"]?|href=['\"]?)//?[A-Za-z0-9]", text) and "<script" not in text
    assert "<link" not in text and "url(" not in text
    imgs = re.findall(r"<img [^>]*src='data:image/png;base64,([A-Za-z0-9+/=]+)'", page)
    assert len(imgs) >= 3
    assert all(base64.b64decode(b)[:8] == b"\x89PNG\r\n\x1a\n" for b in imgs)
    assert "id=ranking" in page and "fig-heatmap" in page and all(f"fig-worst_{k}" in page for k in ("pd", "pid_ff", "dob"))
    # the scorecard on stdout: one row per kind, the unacceptable count beside the geo-mean
    for k in doc["ranking"]:
        assert re.search(rf"\b{k}\s+{doc['score'][k]['unacceptable']} of 2\b", r.stdout), r.stdout


def test_the_ranking_puts_fewer_unacceptable_tasks_first_and_never_ranks_a_kind_with_a_task_cut_short():
    names = ["a", "b", "c"]

    def cell(r, ok, status="ok"):
        return {"rms_vs_pd": r, "acceptable": ok if status == "ok" else None, "status": status}

    results = {
        "pd": {t: cell(1.0, True) for t in names},
        "precise": {"a": cell(0.01, True), "b": cell(0.02, False), "c": cell(0.04, True)},
        "safe": {"a": cell(0.5, True), "b": cell(0.2, True), "c": cell(0.4, True)},
        "cut": {"a": cell(0.001, True), "b": cell(0.001, True), "c": cell(None, None, "interrupted")},
    }
    s = score(results, names)
    assert s["precise"]["geo_mean_rms_vs_pd"] == pytest.approx(0.02, rel=1e-12)   # sqrt(0.01 * 0.04)
    assert s["precise"]["unacceptable"] == 1 and s["precise"]["unacceptable_tasks"] == ["b"]
    assert s["safe"]["geo_mean_rms_vs_pd"] == pytest.approx((0.5 * 0.2 * 0.4) ** (1 / 3), rel=1e-12)
    assert s["cut"]["interrupted"] == 1 and s["cut"]["unacceptable"] == 0
    order, why = ranking(s)
    assert order == ["safe", "pd", "precise"] and list(why) == ["cut"] and "interrupted" in why["cut"]
    # the worst task: a physically unacceptable one first, a cut one never
    assert worst_task(results["precise"], names) == "b"
    assert worst_task(results["safe"], names) == "a"
    assert worst_task(results["cut"], names) in ("a", "b")


def test_a_stop_during_one_kind_leaves_it_unranked_and_keeps_what_finished(tmp_path):
    # a plug-in runs alone after the batched kinds: a stop while it runs its second task cuts only that one
    (tmp_path / "zero_ctl.py").write_text("class Zero:\n    def __init__(self, ctx): pass\n"
                                          "    def update(self, m): return 0.0\n")
    plugin = f"{tmp_path / 'zero_ctl.py'}:Zero"
    tasks = _short(CHEAP, 2.0)
    steps = [t.load().sim.n_control for t in tasks]
    batched = 2 * sum(steps)            # pd and pid_ff on both tasks
    stop = StopRequest()

    def progress(done, total):
        if done > batched + steps[0] + 200:
            stop.request()

    run = run_suite(["pd", "pid_ff", plugin], tasks, progress=progress, stop=stop)
    doc = suite_document(run)
    assert doc["status"] == "interrupted"
    label = next(k for k in doc["results"] if k not in ("pd", "pid_ff"))
    cut = doc["results"][label]["step_small_bench"]
    assert cut["status"] == "interrupted" and cut["acceptable"] is None and cut["rms_vs_pd"] is None
    assert 200 < cut["control_steps"] < steps[1]
    assert doc["results"][label]["sine_bench"]["status"] == "ok"   # what finished is kept
    assert label not in doc["ranking"] and label in doc["not_ranked"] and set(doc["ranking"]) == {"pd", "pid_ff"}
    assert doc["score"][label]["interrupted"] == 1 and doc["score"][label]["worst_task"] == "sine_bench"
    from actuator_bench.outputs.report import report_html

    page = report_html(doc, {k: {t: c.trace for t, c in per.items()} for k, per in run.cells.items()})
    assert "Not ranked" in page and "cut" in page


@pytest.mark.parametrize("args, key, hint", [
    (["--kinds", "pd,pid_f"], "--kinds", "pid_ff"),
    (["--kinds", "pd,my.mod:Ctl"], "--kinds", "--controller"),
    (["--controller", "pid_ff"], "--controller", "--kinds"),
    (["--tasks", "sine,chrip"], "--tasks", "chirp"),
    (["--executor", "dask"], "--scheduler", "Dask"),
    (["--chunk", "4"], "--chunk", "--executor dask"),
    (["--threads", "0"], "--threads", ">= 1"),
])
def test_bad_input_is_refused_in_one_line_and_nothing_is_written(tmp_path, cli_in_process, args, key, hint):
    out = tmp_path / "out"
    r = cli_in_process("suite", *args, "--out", out)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and hint in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


def test_the_default_kinds_are_the_built_in_non_experiment_kinds_with_pd_first():
    from actuator_bench.control.registry import EXPERIMENT_KINDS
    from actuator_bench.runs.suite import parse_kinds

    kinds = parse_kinds(None)
    assert kinds[0] == "pd" and set(kinds) == set(builtin_kinds()) and not set(kinds) & set(EXPERIMENT_KINDS)
    assert parse_kinds("dob,pid_ff") == ["pd", "dob", "pid_ff"]


@pytest.mark.slow
def test_ctrl_c_keeps_what_finished_says_when_and_ranks_no_cut_kind(tmp_path):
    out = tmp_path / "out"
    env = dict(os.environ, ACTUATOR_BENCH_PROGRESS="0.2")
    p = subprocess.Popen([sys.executable, "-m", "actuator_bench", "suite", "--kinds", "pd,pid_ff", "--tasks",
                          "sine,slow_sine", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)
    assert p.stderr is not None
    line = p.stderr.readline()   # the first progress line: the batch is running
    assert "suite" in line, line
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=300)
    assert p.returncode == 130, stderr
    assert re.search(r"stopped by SIGINT: after [0-9.]+ s, \d+ of 4 \(kind, task\) runs finished", stderr), stderr
    doc = json.loads((out / "suite.json").read_text())
    assert doc["status"] == "interrupted"
    for k, per in doc["results"].items():
        if any(c["status"] == "interrupted" for c in per.values()):
            assert k not in doc["ranking"] and k in doc["not_ranked"]
    assert (out / "report.html").read_text().count("data:image/png;base64,") >= 2


@pytest.mark.slow
def test_dask_executor_gives_the_same_results_as_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    args = ["suite", "--kinds", "pd,dob", "--tasks", "step_small_bench,kick_offset", "-q"]
    r = subprocess.run([sys.executable, "-m", "actuator_bench", *args, "--out", str(tmp_path / "local")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
                                  dashboard_address=None) as cluster:
        r = subprocess.run([sys.executable, "-m", "actuator_bench", *args, "--executor", "dask", "--scheduler",
                            cluster.scheduler_address, "--chunk", "1", "--out", str(tmp_path / "dask")],
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
    a, b = (json.loads((tmp_path / d / "suite.json").read_text()) for d in ("local", "dask"))
    assert a["results"] == b["results"] and a["score"] == b["score"] and a["ranking"] == b["ranking"]
    assert b["timing"]["executor"] == "dask"


# ------------------------------------------------------------------------------------------- tuned kinds


def _tune_json(path, kind: str, scenario: str, params: dict, **extra) -> str:
    """A tune.json as `actuator-bench tune` writes it (the fields the suite reads), in its own directory."""
    path.mkdir(parents=True, exist_ok=True)
    doc = {"scenario": scenario, "overrides": [], "kind": kind, "on": "nominal", "seed": 0, "objective": "rms",
           "random": [], "best": {"number": 3, "params": params, "rms_error": 0.001, "acceptable": True},
           "trials": [{}] * 4, "stopped": None, "finished_trials": 4}
    doc.update(extra)
    (path / "tune.json").write_text(json.dumps(doc))
    return str(path)


def test_a_tuned_kind_runs_its_tunes_values_on_each_base_and_each_cell_is_run_with_them(tmp_path):
    """``--tuned``: the values of a tune on paper_experiment go to the tasks built on it (the two CHEAP tasks,
    cut to 2 s); each KIND@tuned cell is, bit for bit, ``run`` of the task with ``controller.*`` set to those
    values (the command suite.json records), and differs from the kind at its defaults (the values were applied)."""
    from actuator_bench.config.scenario import load_scenario
    from actuator_bench.runs.suite import read_tuned

    bw = 2.5   # [Hz]: pid_ff's rule gives 1.21 Hz on this plant
    tune = _tune_json(tmp_path / "t_exp", "pid_ff", "paper_experiment", {"pid.bandwidth_hz": bw})
    tasks = _short(CHEAP, 2.0)
    doc = suite_document(run_suite(["pd", "pid_ff"], tasks, tuned=read_tuned([tune], tasks)))
    assert set(doc["results"]) == {"pd", "pid_ff", "pid_ff@tuned"} and doc["kinds"]["pid_ff@tuned"] == "pid_ff"
    t = doc["tuned"]["pid_ff@tuned"]
    assert t["kind"] == "pid_ff" and t["tunes"][0]["params"] == {"pid.bandwidth_hz": bw} and t["tunes"][0]["on"] == "nominal"
    for task in tasks:
        alone = run_scenario(load_scenario(task.scenario, [*task.overrides, "controller.kind=pid_ff",
                                                           f"controller.pid.bandwidth_hz={bw}"])).metrics
        cell = doc["results"]["pid_ff@tuned"][task.name]
        assert alone["rms_error"] == cell["rms_error"] and alone["acceptable"] == cell["acceptable"], task.name
        assert cell["rms_error"] != doc["results"]["pid_ff"][task.name]["rms_error"], task.name
        assert t["commands"][task.name].endswith(f"--set controller.kind=pid_ff --set controller.pid.bandwidth_hz={bw!r}")
        assert cell["rms_vs_pd"] == cell["rms_error"] / doc["results"]["pd"][task.name]["rms_error"]
    assert "pid_ff@tuned" in doc["ranking"]


@pytest.mark.slow
def test_suite_tuned_on_the_command_line_writes_the_tuned_kind_and_says_what_it_was_tuned_on(tmp_path, cli_in_process):
    """The command: the tuned kind in suite.json and the report, the scorecard's line naming the values and
    that they were tuned on the nominal model; its cells equal to the kind run with the values on the whole tasks."""
    tune = _tune_json(tmp_path / "t_exp", "pid_ff", "paper_experiment", {"pid.bandwidth_hz": 2.5})
    out = tmp_path / "out"
    r = cli_in_process("suite", "--kinds", "pd,dob", "--tasks", CHEAP, "--tuned", tune, "--out", out)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "suite.json").read_text())
    assert set(doc["results"]) == {"pd", "dob", "pid_ff@tuned"} and doc["complete"] is False
    assert re.search(r"pid_ff@tuned: on the tasks of paper_experiment, tuned on the nominal model \(pid.bandwidth_hz=2.5;",
                     r.stdout), r.stdout
    assert "fig-worst_pid_ff@tuned" in (out / "report.html").read_text()
    from actuator_bench.config.scenario import load_scenario

    task = select_tasks("step_small_bench")[0]
    alone = run_scenario(load_scenario(task.scenario, [*task.overrides, "controller.kind=pid_ff",
                                                       "controller.pid.bandwidth_hz=2.5"])).metrics
    assert alone["rms_error"] == doc["results"]["pid_ff@tuned"]["step_small_bench"]["rms_error"]


@pytest.mark.parametrize("make, tasks, hint", [
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_simulation", {"pid.bandwidth_hz": 2.0})], "sine,sine_bench",
     "a tune of pid_ff on paper_experiment too"),
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_experiment", {"pid.bandwidth_hz": 2.0}),
                _tune_json(p / "b", "pid_ff", "paper_experiment", {"pid.bandwidth_hz": 3.0})], CHEAP,
     "one tune of pid_ff per base"),
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_simulation", {"pid.bandwidth_hz": 2.0})], CHEAP,
     "a tune on a base scenario of the tasks"),
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_experiment", {"pid.bandwidth_hz": 2.0}, stopped="SIGINT")], CHEAP,
     "a finished tune"),
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_experiment", {}, best=None)], CHEAP, "a tune with a best trial"),
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_experiment", {"kp": 100.0})], CHEAP, "a tunable key of pid_ff"),
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_experiment", {"pid.bandwidth_hz": -1.0})], CHEAP, "pid.bandwidth_hz"),
    (lambda p: [_tune_json(p / "a", "pid_ff", "paper_experiment", {"pid.bandwidth_hz": 2.0}, on="truth")], CHEAP,
     "nominal or plant"),
    (lambda p: [str(p / "missing")], CHEAP, "a directory written by actuator-bench tune"),
])
def test_a_bad_tuned_entry_is_refused_in_one_line_and_nothing_is_written(tmp_path, cli_in_process, make, tasks, hint):
    args = [a for path in make(tmp_path) for a in ("--tuned", path)]
    out = tmp_path / "out"
    r = cli_in_process("suite", "--kinds", "pd", "--tasks", tasks, *args, "--out", out)
    assert r.returncode == 2, r.stdout
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--tuned" in lines[0] and hint in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()
