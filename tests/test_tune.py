"""``actuator-bench tune`` and :mod:`actuator_bench.studies.tune`: Optuna TPE on a kind's declared keys.

The facts checked against an independent expectation: trial 0 is a plain run of the scenario's own values;
a robust trial's value is the max (or numpy's 90th percentile) of separate runs of its draws; ``--on
nominal`` never simulates the plant's truth (a plant that differs from the nominal gives the same trials as
one equal to it, while ``--on plant`` sees the difference); an unacceptable trial never wins; the same seed
gives the same trials; ``run tuned.yaml`` gives the tuned rms error to the bit.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("optuna")

from actuator_bench.config.scenario import load_scenario, scenario_from_dict  # noqa: E402
from actuator_bench.config.yamlio import parse_yaml  # noqa: E402
from actuator_bench.control.registry import REGISTRY  # noqa: E402
from actuator_bench.runs.runner import run_scenario  # noqa: E402
from actuator_bench.runs.stop import StopRequest  # noqa: E402
from actuator_bench.studies.tune import Trial, nominal_plant, plan_tune, rank_key, run_tune, write_tune  # noqa: E402

SHORT = ["sim.duration=2.0"]


def _tuned(plan, **kw):
    return run_tune(plan, nthread=1, **kw)


def test_rank_key_puts_every_acceptable_trial_before_any_unacceptable_one():
    a = Trial(3, {}, 0.5, True, "ok", [])
    b = Trial(1, {}, 1e-6, False, "unacceptable", ["limit cycle"])
    c = Trial(2, {}, math.inf, False, "diverged", ["diverged"])
    d = Trial(0, {}, 0.5, True, "ok", [])
    assert sorted([a, b, c, d], key=rank_key) == [d, a, b, c]


def test_the_keys_and_ranges_are_the_kinds_declared_tunables():
    for name, kind in REGISTRY.items():
        if kind.experiment or not kind.tunable:
            continue
        plan = plan_tune("paper_simulation", SHORT, name, trials=1)
        assert plan.keys == kind.tunable, name
        sub = plan_tune("paper_simulation", SHORT, name, keys=[f"controller.{kind.tunable[-1].key}"], trials=1)
        assert sub.keys == (kind.tunable[-1],)


def test_trial_zero_is_a_plain_run_of_the_scenarios_own_values():
    pd = "pd"
    plan = plan_tune("paper_simulation", [*SHORT, "controller.kp=12.0"], pd, trials=2, seed=3, on="plant")
    res = _tuned(plan)
    t0 = res.trials[0]
    assert t0.params == {"kp": 12.0, "kd": 5.0}
    ref = run_scenario(load_scenario("paper_simulation", [*SHORT, "controller.kp=12.0"])).metrics
    assert t0.rms_error == ref["rms_error"] and t0.acceptable is ref["acceptable"]
    # the sampled trial lies in the declared ranges, on the declared (log) scale's bounds
    for t in REGISTRY[pd].tunable:
        assert t.low <= res.trials[1].params[t.key] <= t.high


def test_on_nominal_never_simulates_the_plants_truth(tmp_path):
    """A plant heavier than the nominal (the truth poisoned): --on nominal gives bit-identical trials to a plant
    equal to the nominal; --on plant does not."""
    base = parse_yaml(load_scenario("paper_simulation", SHORT).to_yaml())
    truth = dict(base, plant=dict(base["plant"], load_inertia=25.0,
                                  backlash=dict(base["plant"]["backlash"], damping=40.0)))
    truth["nominal"] = base["nominal"]                     # the designer believes 10.77 kg*m^2, no damping
    import yaml

    heavy = tmp_path / "heavy.yaml"
    heavy.write_text(yaml.safe_dump(truth))
    kind = "pid_ff"
    runs = {}
    for label, src, on in (("heavy_nominal", heavy, "nominal"), ("plain_nominal", "paper_simulation", "nominal"),
                           ("heavy_plant", heavy, "plant")):
        plan = plan_tune(src, SHORT if src == "paper_simulation" else [], kind, trials=3, seed=5, on=on)
        runs[label] = _tuned(plan)
    key = [(t.params, t.rms_error, t.acceptable) for t in runs["heavy_nominal"].trials]
    assert key == [(t.params, t.rms_error, t.acceptable) for t in runs["plain_nominal"].trials]
    assert runs["heavy_plant"].trials[0].rms_error != runs["heavy_nominal"].trials[0].rms_error
    # the final run of tuned.yaml is on the scenario as given: the heavy plant
    tuned = runs["heavy_nominal"].tuned
    assert tuned is not None and tuned["defaults"]["rms_error"] == runs["heavy_plant"].trials[0].rms_error


def test_nominal_plant_takes_the_nominal_and_the_nameplate_only():
    raw = parse_yaml(load_scenario("paper_simulation", [
        "plant.load_inertia=30.0", "plant.backlash.damping=5.0", "plant.backlash.wear_rate=1e-6",
        "plant.friction.coulomb=20.0", "plant.motors.torque_limit=0.5", "nominal.friction.viscous=12.0"]).to_yaml())
    p = nominal_plant(raw)
    sc = scenario_from_dict(dict(raw, plant=p))
    n = sc.nominal
    assert sc.plant.load_inertia == n.load_inertia == 10.77
    assert (sc.plant.friction.coulomb, sc.plant.friction.viscous) == (8.0, 12.0)
    assert sc.plant.backlash.damping == 0.0 and sc.plant.backlash.wear_rate == 0.0
    assert sc.plant.motors.torque_limit == 0.5          # the nameplate the controller is told
    assert sc.plant.torque_limit_output == 6 * 0.5 * 50
    # a voltage drive: the drive conversion's constants and the peak torque Kt*current_limit are the nominal's
    raw = parse_yaml(load_scenario("paper_simulation", ["plant.motors.drive=voltage", "plant.motors.torque_constant=0.07",
                                                        "nominal.motors.torque_constant=0.05"]).to_yaml())
    sc = scenario_from_dict(dict(raw, plant=nominal_plant(raw)))
    assert sc.plant.motors.torque_constant == 0.05 and sc.plant.motors.back_emf_constant == 0.05
    assert sc.plant.motors.peak_torque == pytest.approx(0.05 * sc.plant.motors.current_limit, rel=1e-15)


@pytest.mark.slow
def test_an_unacceptable_trial_never_wins():
    # on 4 s, seed 1: a bandwidth near 2.8 Hz hunts (drive-train limit cycle) with a smaller rms than the defaults
    plan = plan_tune("paper_simulation", ["sim.duration=4.0"], "pid_ff", trials=4, seed=1)
    res = _tuned(plan)
    bad = [t for t in res.trials if not t.acceptable]
    assert res.best is not None and res.best.acceptable
    assert any(t.rms_error < res.best.rms_error for t in bad), "precondition: an unacceptable trial with a smaller rms"
    assert res.best.rms_error == min(t.rms_error for t in res.trials if t.acceptable)


@pytest.mark.slow
def test_same_seed_same_trials_other_seed_other_trials():
    def trials(seed):
        plan = plan_tune("paper_simulation", SHORT, "dob", trials=3, seed=seed)
        return [t.doc() for t in _tuned(plan).trials]

    a, b, c = trials(7), trials(7), trials(8)
    assert a == b
    assert a[0] == c[0] and a[1]["params"] != c[1]["params"]


@pytest.mark.slow
def test_robust_value_is_the_worst_or_q90_of_separate_runs_of_the_draws():
    rnd = ["plant.load_inertia=uniform(8, 14)"]
    for objective in ("worst", "q90"):
        plan = plan_tune("paper_simulation", SHORT, "pd", trials=2, seed=2, random=rnd, n=3, objective=objective)
        res = _tuned(plan)
        assert len(plan.draws) == 3
        for t in res.trials:
            sep = [run_scenario(scenario_from_dict(plan.tuning, [f"controller.{k}={v!r}" for k, v in t.params.items()]
                                                   + d)).metrics for d in plan.draws]
            rms = [m["rms_error"] for m in sep]
            assert t.draws_rms == rms
            expect = max(rms) if objective == "worst" else float(np.percentile(rms, 90))
            assert t.rms_error == expect
            assert t.acceptable is all(m["acceptable"] for m in sep)
    # the draws never reach the nominal model
    assert {scenario_from_dict(plan.tuning, d).nominal.load_inertia for d in plan.draws} == {10.77}


def test_a_stop_keeps_the_finished_trials_and_ranks_only_them(tmp_path):
    plan = plan_tune("paper_simulation", SHORT, "pd", trials=5, seed=0)
    stop = StopRequest()
    per = plan.steps_per_trial

    def progress(done, total):
        if done >= 1.5 * per:   # in the middle of trial 1
            stop.request(2)

    res = _tuned(plan, progress=progress, stop=stop)
    assert [t.status for t in res.trials][1:] == ["interrupted"]
    assert res.best is res.trials[0] and res.stopped == "SIGINT" and res.tuned is None
    write_tune(tmp_path, res)
    doc = json.loads((tmp_path / "tune.json").read_text())
    assert doc["finished_trials"] == 1 and doc["trials"][1]["status"] == "interrupted"
    assert "stopped by SIGINT after 1 finished trials" in doc["stopped_means"]


def test_cli_tune_writes_its_files_and_tuned_yaml_reruns_to_the_bit(cli_in_process, tmp_path):
    out = tmp_path / "t"
    r = cli_in_process("tune", "paper_simulation", "--kind", "pd", "--trials", "3", "--seed", "4", "--on", "plant",
                       "--set", "sim.duration=2.0", "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert sorted(p.name for p in out.iterdir()) == ["history.png", "trials.csv", "tune.json", "tuned.yaml"]
    doc = json.loads((out / "tune.json").read_text())
    assert doc["on"] == "plant" and doc["sampler"].startswith("optuna.samplers.TPESampler(seed=4)")
    assert len(doc["trials"]) == 3 and doc["best"]["acceptable"] is True
    assert doc["tuned_yaml"]["tuned"]["rms_error"] == doc["best"]["rms_error"]   # tuned on the scenario as given
    rr = cli_in_process("run", out / "tuned.yaml", "--out", tmp_path / "r", "--quiet")
    assert rr.returncode == 0, rr.stderr
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert m["rms_error"] == doc["best"]["rms_error"]
    rows = (out / "trials.csv").read_text().splitlines()
    assert rows[0] == "number,controller.kp,controller.kd,rms_error,acceptable,status,violations" and len(rows) == 4
    # the suite reads this output as it is (suite --tuned DIR): the best values, what they were tuned on
    from actuator_bench.runs.suite import read_tune

    assert doc["overrides"] == ["sim.duration=2.0"] and doc["scenario"] == "paper_simulation"
    kind, tune = read_tune(str(out))
    assert kind == "pd" and tune.on == "plant" and tune.scenario == "paper_simulation"
    assert dict(tune.params) == doc["best"]["params"] and tune.doc["tune_overrides"] == ["sim.duration=2.0"]


# ---------------------------------------------------------------------------------------------- multi-task mode

@pytest.mark.slow
def test_multi_task_value_is_the_geo_mean_of_separate_runs_of_the_tasks():
    """On the plant, each task's simulation is the suite's task as `run` runs it (bit-identical), the value the
    geo-mean of their rms errors, and a trial acceptable only when every task is."""
    from actuator_bench.runs.suite import TASKS

    plan = plan_tune("paper_simulation", [], "pd", trials=2, seed=3, on="plant", tasks="sine,step")
    assert [t["name"] for t in plan.tasks] == ["sine", "step"] and plan.objective == "geomean"
    res = _tuned(plan)
    by_name = {t.name: t for t in TASKS}
    for t in res.trials:
        extra = [f"controller.{k}={v!r}" for k, v in t.params.items() if v is not None]
        sep = [run_scenario(by_name[n].scenario_for("pd", extra)).metrics for n in ("sine", "step")]
        rms = [m["rms_error"] for m in sep]
        assert t.draws_rms == rms                                       # the suite's cells, to the bit
        assert t.rms_error == pytest.approx(math.sqrt(rms[0] * rms[1]), rel=1e-12)
        assert t.acceptable is all(m["acceptable"] for m in sep)
        assert t.draws_unacceptable == [i for i, m in enumerate(sep) if not m["acceptable"]]
    assert res.trials[1].params != res.trials[0].params              # TPE's values were run


def test_multi_task_on_nominal_keeps_the_references_and_the_nameplate_and_drops_the_unknown_plant():
    plan = plan_tune("paper_simulation", [], "pid_ff", tasks="all")
    rec = {t["name"]: t for t in plan.tasks}
    assert len(rec) == 12 and len(plan.draws) == len(plan.draw_bases) == 8
    # what the nominal model cannot describe is dropped, and the tasks that then coincide run once
    assert rec["friction_mismatch"]["same_as"] == rec["inertia_mismatch"]["same_as"] == "sine"
    assert rec["kick_offset"]["same_as"] == "step" and rec["lugre_plant"]["same_as"] == "slow_sine"
    assert rec["motor_short"]["dropped"] == ["plant.faults=[{time: 10, kind: short, motor: 2}]"]
    assert rec["voltage_drive"]["dropped"] == [] and "plant.motors.drive=voltage" in rec["voltage_drive"]["overrides"]
    nominal = load_scenario("paper_simulation").nominal
    for raw in plan.draw_bases:
        sc = scenario_from_dict(raw)
        assert not sc.plant.faults
        assert sc.plant.friction.model == "tustin" and sc.plant.friction.coulomb == nominal.friction.coulomb
        assert sc.plant.load_inertia == nominal.load_inertia and sc.plant.motors.spread is None
    volt = scenario_from_dict(plan.draw_bases[rec["voltage_drive"]["draw"]])
    assert volt.plant.motors.drive == "voltage" and volt.plant.motors.resistance == nominal.motors.resistance
    # each draw's own duration and reference; the scenario's --set applies after the task's
    step = scenario_from_dict(plan.draw_bases[rec["step"]["draw"]])
    assert step.reference.kind == "step" and step.sim.duration == 10.0
    assert plan.steps_per_trial == sum(scenario_from_dict(r).sim.n_control for r in plan.draw_bases)
    short = plan_tune("paper_simulation", ["sim.duration=3"], "pid_ff", tasks="step,sine")
    assert [scenario_from_dict(r).sim.duration for r in short.draw_bases] == [3.0, 3.0]
    bench = plan_tune("paper_experiment", [], "pid_ff", tasks="all")
    assert [t["name"] for t in bench.tasks] == ["sine_bench", "chirp", "step_small_bench", "ramp_slow_bench",
                                                 "motor_spread"]
    assert bench.tasks[-1]["dropped"] == ["plant.motors.spread={torque_constant: 0.1, resistance: 0.1, seed: 3}"]


def test_cli_multi_task_tune_is_read_by_the_suite(cli_in_process, tmp_path):
    out = tmp_path / "t"
    r = cli_in_process("tune", "paper_simulation", "--kind", "pd", "--trials", "2", "--tasks", "sine,slow_sine",
                       "--set", "sim.duration=2", "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "tune.json").read_text())
    assert doc["objective"] == "geomean" and [t["name"] for t in doc["tasks"]] == ["sine", "slow_sine"]
    assert len(doc["draws"]) == 2 and all(len(t["draws_rms_error"]) == 2 for t in doc["trials"])
    for t in doc["trials"]:     # the value is the geo-mean of the tasks' (separate runs: the slow test above)
        assert t["rms_error"] == pytest.approx(math.sqrt(t["draws_rms_error"][0] * t["draws_rms_error"][1]), rel=1e-12)
        assert t["acceptable"] is (t["draws_unacceptable"] == [])
    from actuator_bench.runs.suite import read_tune

    kind, tune = read_tune(str(out))
    assert kind == "pd" and tune.doc["tune_tasks"] == ["sine", "slow_sine"] and tune.doc["objective"] == "geomean"


def test_cli_multi_task_refuses_a_scenario_that_is_no_tasks_base(cli_in_process, tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text(load_scenario("paper_simulation").to_yaml())
    r = cli_in_process("tune", f, "--kind", "pd", "--tasks", "all", "--out", tmp_path / "never")
    assert r.returncode == 2 and "is no task's base" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("args, needle", [
    (["--kind", "pd", "--tasks", "sine", "--random", "plant.load_inertia=uniform(8,12)", "--n", "2"],
     "either --tasks (the suite's tasks) or --random"),
    (["--kind", "pd", "--tasks", "sinee"], "did you mean sine?"),
    (["--kind", "pd", "--tasks", "sine_bench"], "task sine_bench is built on paper_experiment"),
    (["--kind", "pd", "--tasks", "motor_short", "--on", "plant"], "tasks without plant.faults to tune --on plant"),
    (["--kind", "pd", "--tasks", ""], "all, or comma-separated task names"),
    (["--kind", "pid_f"], "did you mean pid_ff?"),
    (["--kind", "identification"], "an experiment tracks no reference"),
    (["--kind", "pd", "--keys", "kpp"], "did you mean kp?"),
    (["--kind", "pd", "--n", "3"], "--n: expected --random"),
    (["--kind", "pd", "--objective", "worst"], "--objective"),
    (["--kind", "pd", "--random", "nominal.load_inertia=uniform(8,12)", "--n", "2"], "a plant.* key"),
    (["--kind", "pd", "--random", "plant.load_inertia=uniform(8,12)", "--n", "2", "--objective", "wrst"],
     "did you mean worst?"),
    (["--kind", "pd", "--on", "nominl"], "did you mean nominal?"),
    (["--kind", "pd", "--trials", "0"], "--trials: expected an integer >= 1, got 0"),
    (["--kind", "pd", "--set", "controller.kind=dob"], "--kind KIND names the kind tuned"),
    (["--kind", "pd", "--set", "plant.load_inertia=12"], "with --on nominal, a nominal.* key"),
    (["--kind", "pd", "--random", "plant.load_inertia=uniform(-3,-1)", "--n", "4"],
     "(draw 0 of --random, on the plant built from the nominal model)"),
])
def test_cli_refusals_are_one_line_exit_2_and_write_nothing(cli_in_process, tmp_path, args, needle):
    out = tmp_path / "never"
    r = cli_in_process("tune", "paper_simulation", *args, "--out", out)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


@pytest.mark.slow
def test_acceptance_pid_ff_24_trials_seed_1(tmp_path):
    """The issue's acceptance: best acceptable, no worse than the defaults (trial 0), tuned.yaml re-runs to the
    same rms error exactly (the real executable)."""
    exe = [sys.executable, "-m", "actuator_bench"]
    out = tmp_path / "tune"
    r = subprocess.run([*exe, "tune", "paper_simulation", "--kind", "pid_ff", "--trials", "24", "--seed", "1",
                        "--out", str(out), "--quiet"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "tune.json").read_text())
    best, d = doc["best"], doc["trials"][0]
    assert best["acceptable"] is True and len(doc["trials"]) == 24
    assert d["params"] == {"pid.bandwidth_hz": None} and best["rms_error"] <= d["rms_error"]
    run = subprocess.run([*exe, "run", str(out / "tuned.yaml"), "--out", str(tmp_path / "r"), "--quiet"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    # paper_simulation's plant is its nominal model: the plant built from it is the same plant
    assert m["rms_error"] == best["rms_error"] == doc["tuned_yaml"]["tuned"]["rms_error"]


def test_docs_tune_md_lists_the_registrys_tunable_keys():
    from pathlib import Path

    from actuator_bench.studies.tune import tunables_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "tune.md").read_text(encoding="utf-8")
    assert tunables_table() in text, "docs/tune.md: regenerate the table with studies.tune.tunables_table()"


@pytest.mark.slow
def test_sigint_keeps_the_finished_trials_and_says_so(tmp_path):
    import os
    import signal
    import time

    out = tmp_path / "t"
    env = dict(os.environ, ACTUATOR_BENCH_PROGRESS="0.2")
    p = subprocess.Popen([sys.executable, "-m", "actuator_bench", "tune", "paper_simulation", "--kind", "pd",
                          "--trials", "40", "--set", "sim.duration=1.0", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    assert p.stderr is not None
    t0 = time.monotonic()
    for line in p.stderr:   # progress lines: the study is under way
        if "%" in line and int(line.rsplit(": ", 1)[1].split("%")[0]) >= 10:
            break
        assert time.monotonic() - t0 < 300
    p.send_signal(signal.SIGINT)
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 130, (stdout, err)
    assert "actuator-bench: stopped by SIGINT: " in err and " of 40 trials finished (the best chosen among them)" in err
    doc = json.loads((out / "tune.json").read_text())
    n_done = doc["finished_trials"]
    assert doc["stopped"] == "SIGINT" and 1 <= n_done < 40
    assert [t["status"] for t in doc["trials"]][n_done:] in ([], ["interrupted"])
    assert doc["best"]["number"] < n_done and doc["tuned_yaml"] is None
    assert (out / "tuned.yaml").exists()
