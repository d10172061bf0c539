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
