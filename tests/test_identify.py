"""``actuator-bench identify``: accuracy and interval coverage on seeded random plants, outputs, refusals, honesty.

The plants are drawn from the ranges of ``scripts/identify_study.py`` (its full study's numbers are in
docs/identification.md); the truth a test compares with is the plant's value (the reducer-side inertia: output gear
plus count*rotor_inertia*gear_ratio^2, what the data can see).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from actuator_bench.config.context import context_of
from actuator_bench.config.overrides import nominal_overrides
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.kinds.identification import experiment_plan
from actuator_bench.control.laws import tustin_friction
from actuator_bench.runs.runner import run_scenario
from actuator_bench.studies.identify import MEASURED, estimate, experiment_scenario, identify

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
from identify_excitation import OFF_NOMINAL  # noqa: E402  (the plant of docs/identification.md's excitation table)
from identify_study import TRUTH, draw  # noqa: E402

#: (base scenario, tolerance on every estimate): ideal encoders 5 %, the paper_experiment sensors 10 %
SENSORS = {"paper_simulation": 0.05, "paper_experiment": 0.10}
DRAWS = 3


@pytest.fixture(scope="module")
def random_plants() -> list[tuple[str, list[str], object, object]]:
    rng = np.random.default_rng(2024)
    plants = [draw(rng) for _ in range(DRAWS)]
    out = []
    for base in SENSORS:
        for k, ov in enumerate(plants):
            sc = load_scenario(base, [*ov, f"sim.seed={k + 7}"], kinds=("identification",))
            ident, _ = identify(sc)
            out.append((base, ov, sc, ident))
    return out


@pytest.mark.slow
def test_estimates_within_tolerance_on_random_plants(random_plants) -> None:
    for base, ov, sc, ident in random_plants:
        for name, truth in TRUTH.items():
            e = getattr(ident, name)
            v = truth(sc.plant)
            assert e.determined, (base, ov, name, e.reason)
            assert abs(e.value - v) <= SENSORS[base] * abs(v), (base, ov, name, e.value, v)


@pytest.mark.slow
def test_intervals_cover_the_truth_on_random_plants(random_plants) -> None:
    # 2 sensor sets x 3 plants x 8 parameters = 48 intervals of nominal 95 %: at most 2 may miss (the
    # study's measured coverage is in docs/identification.md), and a missed one misses by little
    covered, total = 0, 0
    for base, ov, sc, ident in random_plants:
        for name, truth in TRUTH.items():
            e = getattr(ident, name)
            v = truth(sc.plant)
            total += 1
            if e.ci95[0] <= v <= e.ci95[1]:
                covered += 1
            else:
                assert min(abs(v - e.ci95[0]), abs(v - e.ci95[1])) < e.half_width, (base, ov, name, e.ci95, v)
            assert e.ci95[0] < e.value < e.ci95[1]
    assert covered >= total - 2, (covered, total)


@pytest.mark.slow
def test_the_experiment_excites_what_each_estimate_needs(random_plants) -> None:
    for _base, _, sc, ident in random_plants:
        d = ident.diagnostics
        plan = experiment_plan(experiment_scenario(sc).controller)
        v = np.abs(d["plateaus"]["velocity"])
        # plateaus near the planned speeds, both ways (the slope of theta_r over each window; the slowest forward ones
        # run up to ~20 % below plan, the load ahead on the flank), the slowest below 1/beta
        planned = np.array([abs(plan.plateau_velocity(i)) for i in range(2 * plan.levels)])
        assert np.all(np.abs(v - planned) < 0.25 * planned) and v.min() < 1.0 / sc.plant.friction.stribeck
        assert d["contact"]["episodes"] >= 4 and d["contact"]["max_deflection"] > 10 * d["contact"]["deflection_noise"]
        assert len(d["load_inertia"]["steps"]) >= 6
        # the reducer oscillated inside the play (no contact): amplitude below the half-width
        assert 0.1 * ident.half_width.value < d["reducer_side_inertia"]["oscillation_amplitude"] < ident.half_width.value


@pytest.fixture(scope="module")
def one_run() -> tuple[object, object]:
    sc = load_scenario("paper_experiment", ["plant.friction.coulomb=6.5", "plant.friction.viscous=11",
                                            "plant.load_inertia=13"], kinds=("identification",))
    res = run_scenario(experiment_scenario(sc))
    return sc, res


def test_the_estimator_reads_no_truth_trace_and_no_plant_value(one_run) -> None:
    sc, res = one_run
    clean = json.dumps(estimate(res.traces, sc).to_json(), sort_keys=True)
    poisoned = {k: (v if k in MEASURED else np.full_like(v, np.nan)) for k, v in res.traces.items()}
    assert set(poisoned) - set(MEASURED)    # there were truth traces to poison
    p = sc.plant
    bad_plant = dataclasses.replace(
        p, load_inertia=math.nan, reducer_inertia=math.nan,
        friction=dataclasses.replace(p.friction, coulomb=math.nan, stiction=math.nan, viscous=math.nan, stribeck=math.nan),
        backlash=dataclasses.replace(p.backlash, half_width=math.nan, stiffness=math.nan))
    assert json.dumps(estimate(poisoned, dataclasses.replace(sc, plant=bad_plant)).to_json(), sort_keys=True) == clean
    # positive control: a measured channel does reach the estimates
    shifted = dict(res.traces, u_command=res.traces["u_command"] + 0.05)
    assert json.dumps(estimate(shifted, sc).to_json(), sort_keys=True) != clean


@pytest.mark.slow
def test_identified_json_and_nominal_yaml_through_the_cli(tmp_path) -> None:
    out = tmp_path / "id"
    ov = ["--set", "plant.friction.coulomb=6.5", "--set", "plant.load_inertia=13"]
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "identify", "paper_simulation", *ov, "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "identified.json").read_text())
    assert set(doc["friction"]) == {"coulomb", "stiction", "viscous", "stribeck"}
    assert set(doc["backlash"]) == {"half_width", "stiffness"}
    assert set(doc) >= {"friction", "backlash", "load_inertia", "reducer_inertia", "reducer_side_inertia"}
    for e in [*doc["friction"].values(), *doc["backlash"].values(), doc["load_inertia"], doc["reducer_inertia"],
              doc["reducer_side_inertia"]]:
        assert set(e) >= {"value", "ci95", "determined"} and len(e["ci95"]) == 2 and e["determined"] is True
        assert e["ci95"][0] <= e["value"] <= e["ci95"][1]
    assert abs(doc["friction"]["coulomb"]["value"] - 6.5) < 0.05 * 6.5
    assert (out / "experiment" / "traces.npz").is_file()
    # nominal.yaml: a nominal section; loaded, it is what the controller believes
    raw = yaml.safe_load((out / "nominal.yaml").read_text())
    assert set(raw) == {"nominal"}
    sc = load_scenario("paper_simulation", [*nominal_overrides(out / "nominal.yaml"), "controller.kind=coulomb_ff"])
    nom = context_of(sc).nominal
    default = load_scenario("paper_simulation").nominal.friction.coulomb
    assert nom.friction.coulomb == doc["friction"]["coulomb"]["value"] != default
    assert nom.load_inertia == doc["load_inertia"]["value"]
    # reducer_inertia means what plant./nominal.reducer_inertia mean, the output gear: the reducer-side inertia
    # (what the data see) minus the nominal rotors reflected; nominal.yaml carries the same number
    reflected = 6 * 1.42e-5 * 50.0 ** 2
    assert nom.reducer_inertia == doc["reducer_inertia"]["value"]
    assert math.isclose(nom.reducer_inertia, doc["reducer_side_inertia"]["value"] - reflected, rel_tol=1e-12)
    assert abs(doc["reducer_inertia"]["value"] - 0.01) < 0.05 * 0.01      # the plant's output gear
    assert abs(doc["reducer_side_inertia"]["value"] - (0.01 + reflected)) < 0.01 * (0.01 + reflected)
    # --nominal on run: the same beliefs
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "run", "paper_simulation", "--nominal",
                        str(out / "nominal.yaml"), "--set", "sim.duration=0.2", "--set", "controller.kind=coulomb_ff",
                        "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    written = load_scenario(tmp_path / "run" / "scenario.yaml")
    assert written.nominal == sc.nominal


@pytest.mark.slow
def test_what_the_data_cannot_determine_is_said_and_the_nominal_kept(tmp_path) -> None:
    # beta = 300 s/rad: the Stribeck drop is over below 0.0033 rad/s, slower than the slowest plateau (0.01);
    # K = 1.5e6 N*m/rad: the contact deflects ~3e-5 rad, below the encoders' resolution
    sc = load_scenario("paper_experiment", ["plant.friction.stribeck=300", "plant.backlash.stiffness=1.5e6"],
                       kinds=("identification",))
    ident, _ = identify(sc)
    assert not ident.stribeck.determined and "slower than 1/beta" in ident.stribeck.reason
    assert not ident.stiction.determined
    assert not ident.stiffness.determined and "stiffness" in ident.stiffness.reason
    # what the data do determine still is
    assert ident.coulomb.determined and abs(ident.coulomb.value - 8.0) < 0.1 * 8.0
    assert ident.half_width.determined and abs(ident.half_width.value - 0.01) < 0.1 * 0.01
    # the stiff contact barely deflects, but its two flanks fix j0: a narrow interval (the regression of C on d
    # made j0 the ratio K*j0/K of two undetermined numbers: +-0.0115 rad here), and K's interval, unbounded
    # above, still holds the truth
    assert ident.half_width.half_width < 0.02 * 0.01 and _inside(ident.half_width, 0.01, widen=0.0)
    assert ident.stiffness.ci95[0] <= 1.5e6 and ident.stiffness.ci95[1] == math.inf
    from actuator_bench.studies.identified import nominal_section, write_identified

    sec = nominal_section(ident, sc)
    assert sec["friction"]["stribeck"] == sc.nominal.friction.stribeck == 10.0
    assert sec["backlash"]["stiffness"] == sc.nominal.backlash.stiffness == 1.0e4
    pj, py = write_identified(ident, sc, tmp_path)
    doc = json.loads(pj.read_text())
    assert doc["friction"]["stribeck"]["determined"] is False and doc["friction"]["stribeck"]["reason"]
    assert "not determined" in py.read_text()


@pytest.mark.slow
def test_a_stiff_gear_gives_the_play_and_no_tight_wrong_stiffness() -> None:
    # K = 1e6 N*m/rad: ~5e-5 rad of deflection at 50 N*m, half a count of the bench's 16-bit load encoder. The
    # two flanks still fix j0; K must be covered or said not determined (the regression of C on d reported
    # K = 2.7e5 [2.0e5, 3.4e5] as determined, j0 1.85 % off outside its interval; docs/identification.md)
    sc = load_scenario("paper_experiment", ["plant.backlash.stiffness=1e6", "plant.backlash.half_width=0.005"],
                       kinds=("identification",))
    ident, _ = identify(sc)
    assert ident.half_width.determined and _inside(ident.half_width, 0.005, widen=0.0)
    assert abs(ident.half_width.value - 0.005) < 0.01 * 0.005
    assert ident.stiffness.ci95[0] <= 1e6 <= ident.stiffness.ci95[1]      # determined or not, never a wrong interval


@pytest.mark.parametrize("args, key", [
    (["--set", "controller.kp=3"], "controller.kp"),
    (["--set", "controller.identification.min_velocity=2"], "controller.identification.min_velocity"),
    (["--set", "controller.identification.gap_amplitude=1.5"], "controller.identification.gap_amplitude"),
    (["--set", "plant.motors.drive=voltage"], "plant.motors.drive"),
    (["--nominal", "/nonexistent/nominal.yaml"], "--nominal"),
])
def test_bad_input_is_one_line_and_exit_2(args: list[str], key: str, cli_in_process) -> None:
    r = cli_in_process("identify", "paper_simulation", *args, "--out", "/tmp/never_written_identify")
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and key in r.stderr and "Traceback" not in r.stderr
    assert not Path("/tmp/never_written_identify").exists()


@pytest.mark.slow
def test_a_load_bouncing_in_the_play_is_balanced_by_its_momentum() -> None:
    # alpha1*beta = 30 N*m*s/rad against alpha2 = 2: eq (2) falls steeply at low speed, the servo rings at each slow
    # passage and the load, frictionless, bounces from flank to flank on most plateaus: the mean command is then
    # F(v) + J_L*dv_L/window, not F(v) (without the load's momentum the estimates were off by 10-80 % with
    # intervals of +-0.1 %). Checked against eq (2) with the plant's values: the plateaus the load bounced on
    # agree with F(v) once J_L*x is taken off, and the estimates are within the sensors' 10 %.
    sc = load_scenario("paper_experiment", ["plant.friction.coulomb=5", "plant.friction.stiction=2.5",
                                            "plant.friction.viscous=2", "plant.friction.stribeck=12",
                                            "plant.load_inertia=7.5", "plant.reducer_inertia=0.02"],
                       kinds=("identification",))
    ident, _ = identify(sc)
    d = ident.diagnostics["plateaus"]
    x = np.asarray(d["load_velocity_rate"])
    assert d["load_inertia_fitted"] and np.count_nonzero(x) >= 6   # it bounced on most plateaus
    f = sc.plant.friction
    truth_f = tustin_friction(np.asarray(d["velocity"]), f.coulomb, f.stiction, f.viscous, f.stribeck)
    raw = np.abs(np.asarray(d["mean_torque"]) - truth_f)
    corrected = np.abs(np.asarray(d["mean_torque"]) - d["load_inertia"] * x - truth_f)
    bounced = x != 0
    assert np.median(raw[bounced]) > 0.2 and np.median(corrected[bounced]) < 0.1 * np.median(raw[bounced])
    assert abs(d["load_inertia"] - 7.5) < 0.15 * 7.5   # the J_L the plateaus imply is the load's
    for name, v in (("coulomb", 5.0), ("stiction", 2.5), ("viscous", 2.0), ("stribeck", 12.0)):
        e = getattr(ident, name)
        if name != "viscous" or e.determined:   # alpha2 = 2 is small beside the bounces: may be undetermined
            assert e.determined and abs(e.value - v) < 0.1 * v and e.ci95[0] <= v <= e.ci95[1], (name, e, v)


def _identify_with_oscillation(sc):
    """identify(sc), and the truth traces of its experiment's oscillation segment."""
    ident, res = identify(sc)
    a, b = experiment_plan(experiment_scenario(sc).controller).oscillation
    m = (res.traces["time"] >= a) & (res.traces["time"] < b)
    return ident, {k: res.traces[k][m] for k in ("delta_theta", "omega_reducer")}


@pytest.mark.slow
def test_an_oscillation_that_hits_the_flanks_leaves_the_reducer_inertia_undetermined() -> None:
    # j0 = 3 mrad: the oscillation inside the play (half the measured half-width, centred on a tracker of the
    # coasting load) reaches the flank, so u = J_r*theta_r'' + F(w_r) does not hold there (J_r was 5 % off with
    # an interval of +-0.1 %); the truth trace says whether the flank was reached, the estimator must agree
    sc = load_scenario("paper_simulation", ["plant.friction.coulomb=3", "plant.friction.stiction=0.5",
                                            "plant.friction.viscous=5", "plant.friction.stribeck=25",
                                            "plant.backlash.half_width=0.003", "plant.backlash.stiffness=2e4",
                                            "plant.load_inertia=5", "plant.reducer_inertia=0.008"],
                       kinds=("identification",))
    ident, osc = _identify_with_oscillation(sc)
    assert np.max(np.abs(osc["delta_theta"])) >= 0.003       # it did reach a flank (truth)
    assert not ident.reducer_side_inertia.determined and "oscillation reached" in ident.reducer_side_inertia.reason
    assert not ident.reducer_inertia.determined
    # what the oscillation does not feed stays determined and accurate (ideal encoders: 5 %)
    for name, v in (("coulomb", 3.0), ("viscous", 5.0), ("half_width", 0.003), ("load_inertia", 5.0)):
        e = getattr(ident, name)
        assert e.determined and abs(e.value - v) < 0.05 * v, (name, e, v)


@pytest.mark.slow
def test_an_oscillation_in_which_the_reducer_stops_leaves_the_reducer_inertia_undetermined() -> None:
    # the servo overshoots the planned amplitude (capped at 0.7*max_velocity) through the 50 Hz velocity filter:
    # on this plant the reducer comes to rest at each crest, where friction is the unknown holding torque and
    # stick-slip breaks the time symmetry the projection rests on (J_r was 0.6 % off with a +-0.2 % interval,
    # the output gear 11 %). The truth trace says the reducer stopped; the estimator must say it cannot tell.
    sc = load_scenario("paper_experiment", ["plant.friction.coulomb=7", "plant.friction.stiction=1.2",
                                            "plant.friction.viscous=10", "plant.friction.stribeck=6",
                                            "plant.backlash.half_width=0.015", "plant.backlash.stiffness=3e3",
                                            "plant.load_inertia=14", "plant.reducer_inertia=0.012"],
                       kinds=("identification",))
    ident, osc = _identify_with_oscillation(sc)
    assert np.min(np.abs(osc["omega_reducer"])) < 0.01          # it did stop (truth)
    assert not ident.reducer_side_inertia.determined and "of rest" in ident.reducer_side_inertia.reason
    assert not ident.reducer_inertia.determined
    for name, v in (("coulomb", 7.0), ("viscous", 10.0), ("half_width", 0.015), ("stiffness", 3e3),
                    ("load_inertia", 14.0)):
        e = getattr(ident, name)
        assert e.determined and abs(e.value - v) < 0.1 * v and e.ci95[0] <= v <= e.ci95[1], (name, e, v)


def _inside(e, truth: float, widen: float = 0.5) -> bool:
    """The truth inside the estimate's 95 % interval, widened by ``widen`` of its half-width (the intervals'
    coverage is ~95 %, docs/identification.md: a 1.5x interval is a bar a correct estimator meets)."""
    lo, hi = e.ci95
    pad = widen * 0.5 * (hi - lo)
    return lo - pad <= truth <= hi + pad


@pytest.mark.parametrize("factor", [1.7, pytest.param(3.0, marks=pytest.mark.slow)])
def test_a_play_wider_than_the_nominal_is_identified_by_the_first_experiment(factor: float) -> None:
    j0 = 0.01 * factor
    sc = load_scenario("paper_experiment", [*OFF_NOMINAL, f"plant.backlash.half_width={j0}"], kinds=("identification",))
    assert sc.nominal.backlash.half_width == 0.01
    ident, _ = identify(sc)
    assert ident.half_width.determined and ident.stiffness.determined, (ident.half_width.reason, ident.stiffness.reason)
    assert _inside(ident.half_width, j0) and _inside(ident.stiffness, 7500.0)
    # the experiment as given saw both flanks: no second one (the default case's numbers are unchanged)
    ex = ident.diagnostics["excitation"]["experiments"]
    assert len(ex) == 1 and ex[0]["both_flanks_seen"] and ex[0]["growth"] == 1.0


@pytest.mark.slow
def test_a_play_too_wide_for_the_experiment_grows_the_excitation() -> None:
    """A 0.4 rad play (40x the nominal): over the velocity changes of the experiment as given a coasting load
    does not cross it both ways; the experiment runs again with max_velocity and ramp_time doubled."""
    sc = load_scenario("paper_experiment", [*OFF_NOMINAL, "plant.backlash.half_width=0.4"], kinds=("identification",))
    ident, res = identify(sc)
    ex = ident.diagnostics["excitation"]["experiments"]
    assert [e["both_flanks_seen"] for e in ex] == [False, True]
    assert ex[1]["max_velocity"] == pytest.approx(2.0 * ex[0]["max_velocity"])
    assert ex[1]["ramp_time"] == pytest.approx(2.0 * ex[0]["ramp_time"])
    assert ident.half_width.determined and _inside(ident.half_width, 0.4)
    assert ident.stiffness.determined and _inside(ident.stiffness, 7500.0)
    # the run returned is the grown experiment's
    assert float(res.traces["time"][-1]) == pytest.approx(ex[1]["duration"], abs=2e-3)


def test_a_play_beyond_the_bound_is_not_determined_and_says_why() -> None:
    """With motors of half the torque (0.3 N*m) the experiment would plan more than 0.8x the drive's limit at twice
    its excitation: it cannot grow, and a 1 rad play (the key's bound) is reported not determined, naming the bound."""
    from actuator_bench.studies.identify import excitation_growths, experiment_scenario

    sc = load_scenario("paper_experiment", [*OFF_NOMINAL, "plant.backlash.half_width=1.0",
                                            "plant.motors.torque_limit=0.3"], kinds=("identification",))
    growths, bound = excitation_growths(experiment_scenario(sc))
    assert growths == [1.0] and "drive's" in bound
    ident, _ = identify(sc)
    for e in (ident.half_width, ident.stiffness):
        assert not e.determined
        assert "not seen on both flanks" in e.reason and "the excitation could not grow" in e.reason
        assert "the bound: a planned peak torque" in e.reason
    # what the data do determine still is
    assert ident.coulomb.determined and abs(ident.coulomb.value - 10.4) < 0.02 * 10.4
