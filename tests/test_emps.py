"""The EMPS rig on the bench: reference tables, the emps kind, the emps scenario, pulses, asymmetric friction, replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.kinds.emps import EMPS, EMPSGains
from actuator_bench.control.reference import TableReference, load_table, reference_arrays
from actuator_bench.control.sensors import Measurement
from actuator_bench.errors import ScenarioError
from actuator_bench.runs.runner import run_scenario

ROOT = Path(__file__).resolve().parents[1]
EMPS_MAT = ROOT / "data" / "emps" / "DATA_EMPS.mat"


def _write_table(path: Path, t, q, header: str = "time,position") -> Path:
    rows = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, q))
    path.write_text(f"# a reference table\n{header}\n{rows}\n")
    return path


def _table_scenario(tmp_path: Path, t, q, duration: float) -> Path:
    _write_table(tmp_path / "ref.csv", t, q)
    (tmp_path / "sc.yaml").write_text(
        "name: table_test\n"
        f"sim: {{duration: {duration}}}\n"
        "reference: {kind: table, file: ref.csv}   # relative to this file\n")
    return tmp_path / "sc.yaml"


# ---- reference.kind: table


def test_table_reference_in_run_is_numpy_interp_at_every_control_step(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    t = np.concatenate([[0.013], np.cumsum(rng.uniform(0.0007, 0.031, 40)) + 0.013])   # uneven, off the control grid
    q = np.cumsum(rng.normal(0.0, 0.02, t.size))
    sc_path = _table_scenario(tmp_path, t, q, duration=1.2)
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)        # the file is found relative to the scenario, not the working directory
    sc = load_scenario(sc_path)
    res = run_scenario(sc)
    time = res.traces["time"]
    assert time.size == 1200 and time[-1] > t[-1]     # past the last sample: held
    expected = np.interp(time, t, q)                   # the independent expectation (and it holds at both ends)
    assert np.max(np.abs(res.traces["theta_ref"] - expected)) <= 1e-9
    assert res.traces["theta_ref"][0] == q[0] and res.traces["theta_ref"][-1] == q[-1]
    # omega_ref: the segment's slope (finite difference of the table), 0 outside
    i = 500
    seg = np.searchsorted(t, time[i], side="right") - 1
    assert res.traces["omega_ref"][i] == pytest.approx((q[seg + 1] - q[seg]) / (t[seg + 1] - t[seg]), rel=1e-12)
    assert res.traces["omega_ref"][-1] == 0.0 and np.all(res.traces["alpha_ref"] == 0.0)


def test_table_reference_written_scenario_loads_again(tmp_path):
    sc = load_scenario(_table_scenario(tmp_path, [0.0, 1.0], [0.0, 0.5], 0.5))
    assert Path(sc.reference.file).is_absolute() and Path(sc.reference.file).name == "ref.csv"
    again = tmp_path / "again.yaml"
    again.write_text(sc.to_yaml())
    assert load_scenario(again).reference == sc.reference


@pytest.mark.parametrize("content, needle", [
    (None, "no such file"),
    ("time,angle\n0,0\n1,1\n", "header 'time,position'"),
    ("time,position\n0,0\n", "at least 2 rows"),
    ("time,position\n0,0\n1,nan\n", "NaN"),
    ("time,position\n0,0\n1,1\n1,2\n", "strictly increasing"),
    ("time,position\n0,0\n2,1\n1,2\n", "strictly increasing"),
    ("time,position\n0,0\n1,x\n", "two numbers"),
])
def test_table_reference_refusals_are_one_line_naming_the_key(tmp_path, content, needle):
    path = tmp_path / "bad.csv"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ScenarioError) as err:
        load_scenario("paper_simulation", ["reference.kind=table", f"reference.file={path}"])
    msg = str(err.value)
    assert "reference.file" in msg and needle in msg and "\n" not in msg


def test_table_reference_without_a_file_is_refused():
    with pytest.raises(ScenarioError, match="reference.file"):
        load_scenario("paper_simulation", ["reference.kind=table"])


def test_table_arrays_hold_outside_and_interpolate_inside(tmp_path):
    path = _write_table(tmp_path / "r.csv", [1.0, 2.0, 4.0], [1.0, 3.0, -1.0])
    th, om, al = reference_arrays(TableReference(file=str(path)), np.array([0.0, 1.0, 1.5, 3.0, 4.0, 9.0]))
    assert th.tolist() == [1.0, 1.0, 2.0, 1.0, -1.0, -1.0]
    assert om.tolist() == [0.0, 2.0, 2.0, -2.0, 0.0, 0.0]
    assert load_table(str(path))[0].flags.writeable is False


# ---- the emps kind: the README's law, one implementation


def test_emps_kind_reproduces_the_recorded_command_from_the_recorded_positions():
    """The recording's vir(k) is the law applied to qm(k), qg(k) (data/emps/README.md: within 0.0123 V)."""
    from scipy import io as sio

    d = sio.loadmat(str(EMPS_MAT))
    qm, qg, vir = (d[k].ravel() for k in ("qm", "qg", "vir"))
    law = EMPS(EMPSGains(kp=float(d["kp"][0, 0]), kv=float(d["kv"][0, 0]), drive_gain=float(d["gtau"][0, 0])), 1e-3, 1.0)
    m = Measurement()
    nu, applied = np.empty(qm.size), np.empty(qm.size)
    for k in range(qm.size):
        m.theta_motor, m.theta_ref = float(qm[k]), float(qg[k])
        u = law.update(m)
        nu[k], applied[k] = law.nu, law.applied
        assert u == law.gain * law.applied
    assert np.max(np.abs(nu[2:] - vir[2:])) <= 0.0125         # from k = 2 on, qm(k-2) is the recording's
    assert np.array_equal(applied[1:], nu[:-1]) and applied[0] == 0.0   # one-sample delay, at rest before


def test_emps_kind_saturates_at_its_limit_and_reads_the_motor_encoder_over_the_gear():
    law = EMPS(EMPSGains(kp=100.0, kv=10.0, drive_gain=2.0, limit=3.0, delay=0), 1e-3, 4.0)
    m = Measurement()
    m.theta_motor, m.theta_ref = 4.0, 2.0      # qm = 4/4 = 1 m: error 1 m, kv*kp*1 = 1000 V -> 3 V
    assert law.update(m) == 2.0 * 3.0 and law.nu == 3.0
    m.theta_motor = 4.0 * 2.0 - 4.0 * 1e-4      # 1e-4 short of the reference, moved 1 m in one period
    expected = 10.0 * (100.0 * 1e-4 - (2.0 - 1e-4 - 1.0) / 2e-3)
    assert law.update(m) == pytest.approx(2.0 * max(-3.0, expected))


def test_synthetic_simulator_uses_the_kind():
    """studies/synthetic.py has no law of its own: its command is the kind's (one implementation)."""
    import inspect

    from actuator_bench.studies import synthetic

    src = inspect.getsource(synthetic)
    assert "EMPS(" in src and "kv * (kp *" not in src
    assert synthetic.emps_command is __import__("actuator_bench.control.kinds.emps", fromlist=["x"]).emps_command


def test_emps_kind_is_not_in_compare_by_default():
    from actuator_bench.control import registry

    assert "emps" in registry.REGISTRY and "emps" not in registry.compared_kinds()


# ---- the emps scenario: one rigid axis


def test_emps_scenario_is_one_rigid_axis_of_the_identified_mass():
    import mujoco

    from actuator_bench.plant.builder import build_model

    sc = load_scenario("emps")
    built = build_model(sc)
    m = built.model
    assert m.nv == 1 and built.dof_slack == -1 and m.njnt == 1       # the slack joint is absent, not locked
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.M[0] == pytest.approx(95.1089, rel=1e-12)                # M of the published IDIM-LS
    f = sc.plant.friction
    assert (f.coulomb, f.viscous, sc.plant.offset) == (20.3935, 203.5034, -3.1648)
    assert sc.plant.torque_limit_output == pytest.approx(10.0 * 35.15065188)


@pytest.mark.parametrize("key", ["plant.backlash.half_width=0.02", "plant.backlash.wear_rate=1e-6",
                                 "plant.backlash.stiffness=2e4"])
def test_without_play_the_backlash_keys_are_refused(key):
    with pytest.raises(ScenarioError) as err:
        load_scenario("emps", [key])
    assert key.split("=")[0] in str(err.value) and "enabled" in str(err.value)


def _plant(overrides):
    from actuator_bench.plant.builder import build_model
    from actuator_bench.plant.stepper import Plant

    sc = load_scenario("emps", overrides)
    return Plant(build_model(sc), sc), sc


def _hold(plant, force, steps):
    out = None
    for _ in range(steps):
        out = plant.step(force)
    return out, plant.read()


def test_offset_force_and_friction_at_steady_velocity():
    """tau = M*q'' + Fv*q' + Fc*sign(q') + offset: at constant velocity v = (f - offset - Fc)/Fv, and
    friction_true is Fc + Fv*v (the offset is not friction)."""
    plant, sc = _plant([])
    f = 60.0
    (u, fr, _), (q, v, dq, dv) = _hold(plant, f, 20000)     # 20 s = 43 time constants M/Fv
    v_ss = (f - (-3.1648) - 20.3935) / 203.5034
    assert u == f and (dq, dv) == (0.0, 0.0)
    assert v == pytest.approx(v_ss, rel=1e-6)
    assert fr == pytest.approx(20.3935 + 203.5034 * v_ss, rel=1e-6)


ASYM = ["plant.offset=0.0", "plant.friction.coulomb=20.5", "plant.friction.coulomb_negative=20.0",
        "plant.friction.viscous=166.7", "plant.friction.viscous_negative=240.4"]


@pytest.mark.parametrize("f", [60.0, -60.0])
def test_asymmetric_friction_steady_velocity_in_each_direction(f):
    plant, _ = _plant(ASYM)
    (_, fr, _), (_, v, _, _) = _hold(plant, f, 20000)
    expected = (f - 20.5) / 166.7 if f > 0 else (f + 20.0) / 240.4     # F = Fc+ + Fv+*v, or -Fc- + Fv-*v
    assert v == pytest.approx(expected, rel=1e-6)
    assert fr == pytest.approx(20.5 + 166.7 * v if f > 0 else -20.0 + 240.4 * v, rel=1e-6)


@pytest.mark.parametrize("f, moves", [(20.3, False), (20.7, True), (-19.8, False), (-20.2, True)])
def test_asymmetric_breakaway_is_fc_plus_forward_and_fc_minus_backward(f, moves):
    plant, _ = _plant(ASYM)
    _, (q, v, _, _) = _hold(plant, f, 500)
    assert (abs(q) > 1e-6) is moves
    if moves:
        assert np.sign(q) == np.sign(f)


def test_symmetric_friction_has_no_bias_term():
    """The default (no *_negative key): the native bias numeric is off (dof -1), the means are the values."""
    from actuator_bench.plant import native
    from actuator_bench.plant.builder import build_model

    for name in ("paper_simulation", "emps"):
        sc = load_scenario(name, ["plant.offset=0.0"] if name == "emps" else [])
        m = build_model(sc).model
        assert list(m.numeric(native.NUMERIC_BIAS).data) == [-1.0, 0.0, 0.0]
        assert m.dof_frictionloss[0] == sc.plant.friction.breakaway and m.dof_damping[0] == sc.plant.friction.viscous


# ---- pulses: volts after the saturation


def test_pulses_act_after_the_drive_saturation_as_volts_times_the_gain():
    from actuator_bench.plant.builder import build_model
    from actuator_bench.studies.replay import PulsedPlant

    sc = load_scenario("emps", ["plant.offset=0.0", "plant.friction.coulomb=0.0"])
    g = 35.15065188
    plant = PulsedPlant(build_model(sc), sc, np.full(20000, 5.0 * g))    # 5 V pulses
    (u, _, _), (_, v, _, _) = _hold(plant, 1.0e4, 20000)                 # a command far beyond the drive's limit
    assert u == pytest.approx(10.0 * g, rel=1e-12)                       # the drive saturates at 10 V x g_tau
    assert v == pytest.approx((10.0 * g + 5.0 * g) / 203.5034, rel=1e-6)  # the pulse adds on top of it


def _synthetic_recording(path: Path, pulses: np.ndarray | None, n: int = 6000) -> dict[str, np.ndarray]:
    """A recording of the emps scenario's truth in the EMPS loop, simulated exactly (studies.synthetic)."""
    from scipy import io as sio

    from actuator_bench.studies.synthetic import simulate_axis

    qg = sio.loadmat(str(EMPS_MAT))["qg"].ravel()[:n]
    sim = simulate_axis(qg, 1e-3, inertia=95.1089, viscous=203.5034, coulomb=20.3935, offset=-3.1648, kp=160.18,
                        kv=243.45, gain=35.15065188, delay=1, quantum=5e-8, pulses=pulses)
    arrays = dict(time=sim["time"], position=sim["position"], command=sim["command"], reference=qg,
                  command_gain=35.15065188, kp=160.18, kv=243.45, units="m")
    if pulses is not None:
        arrays["pulses"] = pulses
    np.savez(path, **arrays)
    return sim


@pytest.mark.slow
def test_replay_applies_a_recordings_pulses_in_volts(tmp_path):
    from actuator_bench.studies.replay import replay

    n = 6000
    pulses = np.zeros(n)
    for start in range(500, n, 1500):        # square pulses of 5 V, 0.2 s long (the validation set's kind)
        pulses[start:start + 200] = 5.0
    _synthetic_recording(tmp_path / "pulsed.npz", pulses, n)
    doc = replay("emps", tmp_path / "pulsed.npz", tmp_path / "with")
    e = doc["relative_error_percent"]
    assert doc["pulses"]["samples_nonzero"] == int(np.count_nonzero(pulses)) and doc["status"] == "ok"
    # the bench (MuJoCo, 0.5 ms steps) against the exact simulation of the same loop and pulses
    assert e["position"] < 0.005 and e["force"] < 3.0
    # the same recording without its pulses: the 176 N pushes are missing from the replay
    rec = dict(np.load(tmp_path / "pulsed.npz"))
    del rec["pulses"]
    np.savez(tmp_path / "stripped.npz", **rec)
    e0 = replay("emps", tmp_path / "stripped.npz", tmp_path / "without")["relative_error_percent"]
    assert e0["position"] > 10 * e["position"] and e0["force"] > 3 * e["force"]
    # read as newtons (volts / g_tau) they would be 35 times too weak: nearly as wrong as none
    rec["pulses"] = pulses / 35.15065188
    np.savez(tmp_path / "newtons.npz", **rec)
    e1 = replay("emps", tmp_path / "newtons.npz", tmp_path / "newtons")["relative_error_percent"]
    assert e1["position"] > 5 * e["position"]


# ---- replay


def test_replay_of_emps_meets_the_acceptance(tmp_path, cli_in_process):
    """Issue 19: replay emps --data DATA_EMPS.mat: position error <= 0.02 %, force error <= 7.5 %."""
    import json

    r = cli_in_process("replay", "emps", "--data", EMPS_MAT, "--out", tmp_path / "r", "-q")
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "r" / "replay.json").read_text())
    e = doc["relative_error_percent"]
    assert set(e) == {"position", "velocity", "acceleration", "force"}
    assert e["position"] <= 0.02 and e["force"] <= 7.5
    assert doc["samples_compared"] == 24841 and doc["gains"]["kp"] == {"value": 160.18, "from": "recording"}
    # the errors recomputed from the written traces, by the benchmark's definition
    t = np.loadtxt(tmp_path / "r" / "traces.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "r" / "traces.csv").read_text().splitlines()[0].split(",")
    col = {h: t[:, i] for i, h in enumerate(header)}
    for k in e:
        m, s = col[f"{k}_measured"], col[f"{k}_simulated"]
        assert 100 * np.linalg.norm(m - s) / np.linalg.norm(m) == pytest.approx(e[k], rel=1e-6)
    from scipy import io as sio

    d = sio.loadmat(str(EMPS_MAT))
    assert np.max(np.abs(col["position_measured"] - d["qm"].ravel())) < 1e-12
    assert np.max(np.abs(col["force_measured"] - d["gtau"][0, 0] * d["vir"].ravel())) < 1e-7
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == sorted(
        ["replay.json", "traces.csv", "reference.csv", "scenario.yaml", "replay.png"])


@pytest.mark.parametrize("change, needle", [
    (lambda d: d.pop("reference"), "no reference"),
    (lambda d: d.pop("command"), "command"),
    (lambda d: d.update(position=d["position"][:-5]), "1995 samples"),
    (lambda d: d["position"].__setitem__(100, np.nan), "NaN"),
    (lambda d: d["time"].__setitem__(100, d["time"][98]), "increasing"),
])
def test_replay_refuses_a_bad_recording_in_one_line_writing_nothing(tmp_path, cli_in_process, change, needle):
    t = np.arange(2000) * 1e-3
    d = dict(time=t, position=1e-3 * np.sin(t), command=np.sin(t), reference=1e-3 * np.sin(t), command_gain=35.0,
             units="m")
    change(d)
    np.savez(tmp_path / "bad.npz", **d)
    r = cli_in_process("replay", "emps", "--data", tmp_path / "bad.npz", "--out", tmp_path / "out", "-q")
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle.lower() in lines[0].lower(), r.stderr
    assert not (tmp_path / "out").exists()


def test_replay_refuses_another_controller_and_another_period(tmp_path, cli_in_process):
    r = cli_in_process("replay", "paper_simulation", "--data", EMPS_MAT, "--out", tmp_path / "o", "-q")
    assert r.returncode == 2 and "controller.kind" in r.stderr and "emps" in r.stderr
    r = cli_in_process("replay", "emps", "--set", "sim.control_period=0.002", "--set", "sim.timestep=0.001",
                       "--data", EMPS_MAT, "--out", tmp_path / "o", "-q")
    assert r.returncode == 2 and "sim.control_period" in r.stderr
    assert not (tmp_path / "o").exists()


# ---- the loop closed: identify --data on the emps scenario's own recording


def test_identify_data_on_the_emps_scenarios_simulated_recording_recovers_its_parameters(tmp_path, cli_in_process):
    """The bench's emps axis (MuJoCo, true sticking, delay 1) recorded as the rig is, then identified: idim_lag
    (the estimator for a delayed drive) recovers M, Fv, Fc within 0.5 % and the offset within 1 % of the
    scenario's plant; Fv and the offset lie inside their ci95. (M and Fc do not: on a noise-free recording their
    intervals are +-0.02 % and +-0.2 %, narrower than the method's own bias there, +0.19 % and +0.23 %: docs/emps.md.)"""
    import json

    from actuator_bench.studies.replay import write_recording

    res = run_scenario(load_scenario("emps"))
    write_recording(res, tmp_path / "sim.npz")
    r = cli_in_process("identify", "--data", tmp_path / "sim.npz", "--out", tmp_path / "id", "--estimator", "idim_lag",
                       "-q")
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "id" / "identified.json").read_text())
    truth = {"inertia": 95.1089, "viscous": 203.5034, "coulomb": 20.3935, "offset": -3.1648}
    for k, v in truth.items():
        assert doc[k]["value"] == pytest.approx(v, rel=0.01 if k == "offset" else 0.005), k
    for k in ("viscous", "offset"):
        lo, hi = doc[k]["ci95"]
        assert lo <= truth[k] <= hi, k
    # the benchmark's IDIM-LS on the same recording: the one-sample delay biases Fv low and Fc high
    ls = doc["estimators"]["idim_ls"]["symmetric"]["parameters"]
    assert ls["viscous"]["value"] < 0.97 * truth["viscous"] and ls["coulomb"]["value"] > 1.02 * truth["coulomb"]


# ---- the other commands on a plant without play


def test_friction_probe_measures_the_asymmetric_law_through_the_physics():
    """A second method: the probe's velocity servo at constant velocities, both signs, against
    F = Fc+ + Fv+*w (w > 0), -Fc- + Fv-*w (w < 0) written out here."""
    from actuator_bench.studies.probes import probe_friction

    sc = load_scenario("emps", ASYM)
    pr = probe_friction(sc, points_per_decade=1, settle_time=0.5)
    w = pr.omega
    expected = np.where(w > 0, 20.5 + 166.7 * w, -20.0 + 240.4 * w)
    assert np.any(w > 0) and np.any(w < 0)
    assert np.max(np.abs(pr.torque_measured - expected)) < 1e-6 * 20.5


def test_probes_refuse_an_offset_and_a_plant_without_play_in_one_line():
    from actuator_bench.studies.probes import probe_backlash, probe_friction

    with pytest.raises(ScenarioError, match="plant.offset"):
        probe_friction(load_scenario("emps"))
    with pytest.raises(ScenarioError, match="plant.backlash.enabled"):
        probe_backlash(load_scenario("emps"))


def test_analyze_of_a_plant_without_play_is_the_rigid_loop():
    from actuator_bench.judge.analysis import mechanics, two_mass_of

    sc = load_scenario("emps")
    m = two_mass_of(sc)
    assert m.rigid
    for mode in ("contact", "free"):
        ss = mechanics(m, mode)
        assert ss.nstates == 2 and np.allclose(ss.A, [[0.0, 1.0], [0.0, -203.5034 / 95.1089]])
    assert not two_mass_of(load_scenario("paper_simulation")).rigid


@pytest.mark.slow
def test_replay_nominal_sets_the_plant_from_an_identified_model(tmp_path):
    """--nominal identified.json: the replayed plant is the file's model (mass over the scenario's reducer-side
    inertia, the asymmetric friction and no offset); --nominal nominal.yaml: M, Fc, Fv, the scenario's offset."""
    import json

    from actuator_bench.studies.replay import replay

    _synthetic_recording(tmp_path / "r.npz", None, 3000)
    v = lambda x: {"value": x, "ci95": [x, x]}   # noqa: E731
    doc = {"friction": "asymmetric", "inertia": v(96.0), "viscous": v(200.0), "coulomb": v(20.0), "offset": v(-3.0),
           "viscous_positive": v(170.0), "viscous_negative": v(240.0), "coulomb_positive": v(20.2),
           "coulomb_negative": v(20.6)}
    (tmp_path / "identified.json").write_text(json.dumps(doc))
    out = replay("emps", tmp_path / "r.npz", tmp_path / "a", nominal=str(tmp_path / "identified.json"))
    p = out["plant"]
    assert p["mass"] == pytest.approx(96.0, rel=1e-12) and p["offset"] == 0.0
    assert (p["coulomb"], p["coulomb_negative"], p["viscous"], p["viscous_negative"]) == (20.2, 20.6, 170.0, 240.0)
    again = load_scenario(tmp_path / "a" / "scenario.yaml")        # the scenario as replayed, loadable
    assert again.plant.friction.coulomb_negative == 20.6
    assert again.reference.file == str((tmp_path / "a" / "reference.csv").resolve())
    (tmp_path / "nominal.yaml").write_text("nominal:\n  load_inertia: 94.0\n  friction: {coulomb: 19.0, viscous: 210.0}\n")
    out = replay("emps", tmp_path / "r.npz", tmp_path / "b", nominal=str(tmp_path / "nominal.yaml"))
    p = out["plant"]
    assert p["mass"] == pytest.approx(94.0, rel=1e-12) and (p["coulomb"], p["viscous"], p["offset"]) == (19.0, 210.0, -3.1648)
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ScenarioError, match="identified.json"):
        replay("emps", tmp_path / "r.npz", tmp_path / "c", nominal=str(tmp_path / "bad.json"))
    assert not (tmp_path / "c").exists()


def test_an_offset_that_would_blow_up_the_physics_is_refused_in_one_line():
    """|offset|/I past 1e-3 x mjMAXVAL (1e7 rad/s^2) is refused; the inertia is the reducer side with play, the whole
    axis without."""
    with pytest.raises(ScenarioError, match="plant.offset"):
        load_scenario("paper_simulation", ["plant.offset=2.3e6"])          # 0.223 kg*m^2: bound 2.23e6 N*m
    load_scenario("paper_simulation", ["plant.offset=2.2e6"])
    load_scenario("emps", ["plant.offset=9.0e8"])                          # 95.1 kg: bound 9.5e8 N
