"""Motor drives (torque | current | voltage on MuJoCo's dcmotor), the motor probe, per-motor spread.

Every expectation is the DC motor's equations written out here (not the package's helpers):
torque = Kt*i, i = (v - Ke*gear*omega)/R at steady state (or without inductance), the current
drive's v = clip(R*I* + Ke*omega_motor, +-V), its lag L/R, and the spread factors drawn from
default_rng(seed).standard_normal((3, count)).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.errors import ScenarioError
from actuator_bench.plant.builder import build_model
from actuator_bench.plant.stepper import Plant
from actuator_bench.runs.batch import run_batch
from actuator_bench.runs.runner import run_scenario
from actuator_bench.studies.drive_probes import probe_motor

#: a second, different motor set: 24 V, Kt != Ke, 4 motors on gear 80, more inductance
OTHER = ["plant.motors.resistance=2.3", "plant.motors.torque_constant=0.045", "plant.motors.back_emf_constant=0.05",
         "plant.motors.supply_voltage=24", "plant.motors.current_limit=6", "plant.motors.inductance=1e-3",
         "plant.motors.count=4", "plant.gear_ratio=80"]


def _line(omega, V, kt, ke, R, i_lim, gear, count):
    """count*gear*Kt*(V - Ke*gear*omega)/R clipped at count*gear*Kt*I_limit (identical motors)."""
    return np.clip(count * gear * kt * (V - ke * gear * omega) / R, -count * gear * kt * i_lim, count * gear * kt * i_lim)


@pytest.mark.parametrize("drive", ["voltage", "current"])
def test_probe_motor_builtin_values_follow_the_dc_motor_line(drive):
    sc = load_scenario("paper_simulation", [f"plant.motors.drive={drive}"])
    r = probe_motor(sc, points_per_sign=5)
    # datasheet defaults: 48 V, Kt = Ke = 0.06, R = 1.1 Ohm, 10 A -> stall at the limit 6*50*0.6 = 180 N*m,
    # no-load 48/0.06/50 = 16 rad/s on the output
    assert r.stall_torque == pytest.approx(180.0, rel=1e-12)
    assert r.no_load_speed == pytest.approx(16.0, rel=1e-12)
    expected = _line(r.omega, 48.0, 0.06, 0.06, 1.1, 10.0, 50.0, 6)
    assert np.max(np.abs(r.torque_measured - expected)) <= 0.01 * 180.0
    assert np.max(np.abs(r.torque_direct - expected)) <= 1e-6 * 180.0
    assert r.warnings == 0
    # both signs, up to no-load, and the line really bends off the current limit (the test can fail)
    assert r.omega.min() < -15.9 and r.omega.max() > 15.9
    assert np.min(r.torque_measured) < 1.0 and np.max(r.torque_measured) > 179.0


def test_probe_motor_second_set_kt_differs_from_ke():
    sc = load_scenario("paper_simulation", ["plant.motors.drive=voltage"] + OTHER)
    r = probe_motor(sc, points_per_sign=6)
    expected = _line(r.omega, 24.0, 0.045, 0.05, 2.3, 6.0, 80.0, 4)
    stall = 4 * 80 * 0.045 * min(24.0 / 2.3, 6.0)
    assert r.stall_torque == pytest.approx(stall, rel=1e-12)
    assert np.max(np.abs(r.torque_measured - expected)) <= 0.01 * stall
    assert r.no_load_speed == pytest.approx(24.0 / 0.05 / 80.0, rel=1e-12)


def test_probe_motor_needs_a_dcmotor_drive():
    with pytest.raises(ScenarioError) as ei:
        probe_motor(load_scenario("paper_simulation"))
    assert ei.value.key == "plant.motors.drive"


@pytest.mark.parametrize("drive", ["voltage", "current"])
def test_probe_motor_with_a_thermal_model_measures_the_line_at_the_reference_temperature(drive):
    # a hot ambient (R(60 degC) = 1.1365 R) and a winding that heats by hundreds of K per second at stall:
    # measured as it runs, the torque would be ~12 % below the line at R; the probe holds the windings at the
    # reference temperature, so the line with plant.motors.resistance is what it must measure. Inductance on
    # (two activations per motor: the temperature one is pinned) and Kt != Ke (the equivalent circuit's thermal)
    th = "plant.motors.thermal={resistance: 3.0, capacitance: 0.5, ambient: 60.0, temperature_coefficient: 0.0039}"
    sc = load_scenario("paper_simulation", [f"plant.motors.drive={drive}", th] + OTHER)
    r = probe_motor(sc, points_per_sign=4)
    stall = 4 * 80 * 0.045 * min(24.0 / 2.3, 6.0)
    expected = _line(r.omega, 24.0, 0.045, 0.05, 2.3, 6.0, 80.0, 4)
    assert np.max(np.abs(r.torque_measured - expected)) <= 0.01 * stall
    assert r.warnings == 0


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_probe_motor_under_the_explicit_integrators(integrator):
    # their low servo gain let the motors-on and motors-off holds settle at different speeds, so the friction
    # did not cancel (60 % of stall off the line); the probe feeds the expected steady torque forward
    sc = load_scenario("paper_simulation", [f"sim.integrator={integrator}", "plant.motors.drive=voltage"] + OTHER)
    r = probe_motor(sc, points_per_sign=3)
    stall = 4 * 80 * 0.045 * min(24.0 / 2.3, 6.0)
    assert np.max(np.abs(r.torque_measured - _line(r.omega, 24.0, 0.045, 0.05, 2.3, 6.0, 80.0, 4))) <= 0.01 * stall
    assert r.omega.min() < -0.99 * 24.0 / 0.05 / 80.0 and r.warnings == 0


def test_current_drive_tracks_the_set_point_with_the_lag_L_over_R():
    # the reducer held still by the probe servo (no back-EMF): a set-point step I* gives Kt*I*(1 - exp(-t R/L))
    L, R, kt = 5e-3, 1.1, 0.06
    sc = load_scenario("paper_simulation", ["plant.motors.drive=current", f"plant.motors.inductance={L}"])
    built = build_model(sc, "motor_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    i_set = 4.0
    d.ctrl[list(built.motor_ids)] = kt * i_set
    d.ctrl[built.probe_actuator] = 0.0
    t, tq = [], []
    for k in range(40):
        mujoco.mj_step(m, d)
        t.append((k + 1) * m.opt.timestep)
        tq.append(d.actuator_force[built.motor_ids[0]])
    # MuJoCo applies the activation of the step's end (exact first-order integration): t = (k+1)*dt
    expected = kt * i_set * (1.0 - np.exp(-np.array(t) * R / L))
    assert np.max(np.abs(np.array(tq) - expected)) <= 2e-3 * kt * i_set
    assert tq[0] < 0.2 * kt * i_set          # a lag, not an ideal source


def test_voltage_drive_converts_with_the_nominal_constants_and_the_physics_adds_back_emf():
    # spread on: the controller still converts with the nominal R, Kt: V_i = R_nom*u/(gear*count*Kt_nom) for all i
    sp = {"torque_constant": 0.05, "resistance": 0.05, "seed": 7}
    sc = load_scenario("paper_simulation", ["plant.motors.drive=voltage", "plant.motors.inductance=0", "sim.duration=1.0",
                                            f"plant.motors.spread={sp}"])
    r = run_scenario(sc)
    assert r.diverged is None
    tr = r.traces
    v_cmd = 1.1 * tr["u_command"] / (50 * 6 * 0.06)
    z = np.random.default_rng(7).standard_normal((3, 6))
    kt = 0.06 * (1 + 0.05 * z[0])
    res = 1.1 * (1 + 0.05 * z[1])
    w_motor = 50 * tr["omega_reducer"]
    for i in range(6):
        v = np.clip(v_cmd, -48, 48)
        np.testing.assert_allclose(tr[f"motor_voltage_{i + 1}"], v, rtol=1e-12, atol=1e-12)
        # no inductance: the winding current is algebraic, i = (v - Ke*omega)/R (Ke = Kt), within the limit
        i_exp = np.clip((v - kt[i] * w_motor) / res[i], -10.0, 10.0)
        np.testing.assert_allclose(tr[f"motor_current_{i + 1}"], i_exp, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(tr[f"motor_torque_{i + 1}"], kt[i] * i_exp, rtol=1e-9, atol=1e-10)
    # unequal sharing is visible: the motors' currents differ by more than round-off
    cur = np.stack([tr[f"motor_current_{i + 1}"] for i in range(6)])
    assert np.max(np.ptp(cur, axis=0)) > 1e-3
    np.testing.assert_allclose(tr["motor_current"], cur.sum(axis=0), rtol=1e-12, atol=1e-12)


def test_current_drive_spread_shares_torque_by_the_drawn_kt():
    sp = {"torque_constant": 0.08, "resistance": 0.1, "rotor_inertia": 0.05, "seed": 11}
    sc = load_scenario("paper_simulation", ["plant.motors.drive=current", "sim.duration=1.0", f"plant.motors.spread={sp}"])
    r = run_scenario(sc)
    assert r.diverged is None
    tr = r.traces
    z = np.random.default_rng(11).standard_normal((3, 6))
    kt = 0.06 * (1 + 0.08 * z[0])
    # every drive gets the same set point I* = u/(gear*count*Kt_nom); motor i makes Kt_i*I* (after the lag)
    i_set = tr["u_command"] / (50 * 6 * 0.06)
    late = slice(100, None)
    for i in range(6):
        np.testing.assert_allclose(tr[f"motor_torque_{i + 1}"][late], kt[i] * i_set[late], rtol=2e-3, atol=1e-5)
    t1, t2 = tr["motor_torque_1"][late], tr["motor_torque_2"][late]
    big = np.abs(t2) > 0.05
    np.testing.assert_allclose(t1[big] / t2[big], kt[0] / kt[1], rtol=5e-3)
    # the rotor inertias are drawn too (third row)
    built = build_model(sc)
    arm = built.model.actuator_armature[list(built.motor_ids)]
    np.testing.assert_allclose(arm, 1.42e-5 * (1 + 0.05 * z[2]), rtol=1e-15)


def test_batch_runs_dcmotor_drives_bit_identically_to_run():
    sp = "plant.motors.spread={torque_constant: 0.05, resistance: 0.05, seed: 2}"
    scs = [load_scenario("paper_simulation", ["sim.duration=0.5", "plant.motors.drive=current", sp, f"controller.kp={kp}"])
           for kp in (10.0, 40.0)]
    scs += [load_scenario("paper_simulation", ["sim.duration=0.5", "plant.motors.drive=voltage", "plant.motors.cogging={}"])]
    batch = run_batch(scs, nthread=1)
    for sc, b in zip(scs, batch):
        r = run_scenario(sc)
        for c in ("error", "u", "u_command", "friction_true"):
            assert np.array_equal(r.traces[c], b.traces[c]), c
        assert b.metrics["status"] == "ok"


@pytest.mark.parametrize("override, key", [
    ("plant.motors.resistance=2", "plant.motors.resistance"),            # electrical key with the torque drive
    ("plant.motors.cogging={}", "plant.motors.cogging"),
    ("plant.motors.spread={torque_constant: 0.1}", "plant.motors.spread.torque_constant"),
    ("plant.motors.drive=servo", "plant.motors.drive"),
    ("plant.motors.spread={rotor_inertia: 0.5}", "plant.motors.spread.rotor_inertia"),
])
def test_motor_keys_are_validated(override, key):
    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", [override])
    assert ei.value.key == key
    assert "\n" not in str(ei.value)


def test_torque_limit_and_current_limit_must_agree_with_a_dcmotor_drive(tmp_path):
    sc = load_scenario("paper_simulation", ["plant.motors.drive=voltage", "plant.motors.current_limit=8"])
    assert sc.plant.motors.torque_limit == pytest.approx(0.48) and sc.plant.torque_limit_output == pytest.approx(144.0)
    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", ["plant.motors.drive=voltage", "plant.motors.current_limit=8",
                                           "plant.motors.torque_limit=0.6"])
    assert ei.value.key == "plant.motors.current_limit"
    # the resolved scenario (every default filled in) loads back to the same scenario
    sc = load_scenario("paper_simulation", ["plant.motors.drive=current", "plant.motors.cogging={}", "plant.motors.thermal={}",
                                            "plant.motors.spread={resistance: 0.02}",
                                            "plant.faults=[{time: 1, kind: short, motor: 2}, {time: 2, kind: offset, "
                                            "sensor: load, value: 0.01}]"])
    p = tmp_path / "resolved.yaml"
    p.write_text(sc.to_yaml())
    assert load_scenario(p) == sc
    assert sc.plant.motors.back_emf_constant == sc.plant.motors.torque_constant == 0.06


def test_thermal_model_heats_the_winding_and_raises_R():
    # stall at the current limit: P = I^2 R; dT/dt = P/C at first -> R grows by tc*dT, the algebraic current drops
    sc = load_scenario("paper_simulation", ["plant.motors.drive=voltage", "plant.motors.inductance=0",
                                            "plant.motors.thermal={resistance: 2.0, capacitance: 0.5}"])
    built = build_model(sc, "motor_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    ids = list(built.motor_ids)
    d.ctrl[ids] = 5.5     # 5 A through 1.1 Ohm at rest
    d.ctrl[built.probe_actuator] = 0.0
    n = 2000              # 1 s
    for _ in range(n):
        mujoco.mj_step(m, d)
    # one-node model C*dT/dt = V^2/R(T) - T/Rth, R(T) = R*(1 + tc*T) (T above ambient = reference), fine RK4
    def f(x):
        return (5.5 ** 2 / (1.1 * (1 + 0.0039 * x)) - x / 2.0) / 0.5
    x, h = 0.0, 1e-4
    for _ in range(10000):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    dT = d.act[m.actuator_actadr[ids[0]]]
    assert dT == pytest.approx(x, rel=2e-3)      # MuJoCo's step is 0.5 ms against the 1 s time constant
    assert dT > 20.0
    i_now = d.actuator_force[ids[0]] / 0.06
    # the force is computed with the temperature of its step (one step, 0.012 K, from the state read here)
    assert i_now == pytest.approx(5.5 / (1.1 * (1 + 0.0039 * dT)), rel=1e-4)
    assert i_now < 0.95 * 5.0


def test_probe_motor_cli_writes_the_csv_and_a_plot_of_the_line(tmp_path):
    from actuator_bench.cli import main
    from actuator_bench.outputs import figures as F

    assert main(["probe", "motor", "paper_simulation", "--set", "plant.motors.drive=voltage", "--out", str(tmp_path)]) == 0
    rows = np.genfromtxt(tmp_path / "motor.csv", delimiter=",", names=True)
    assert rows.dtype.names == ("omega", "torque_measured", "torque_model")
    np.testing.assert_allclose(rows["torque_model"], _line(rows["omega"], 48.0, 0.06, 0.06, 1.1, 10.0, 50.0, 6), rtol=1e-12)
    assert (tmp_path / "motor.png").is_file()
    ax = F.make_probe_figure(tmp_path / "motor.csv").axes[0]
    curve = next(ln for ln in ax.get_lines() if ln.get_gid() == "model0")
    x = np.asarray(curve.get_xdata())
    np.testing.assert_allclose(curve.get_ydata(), _line(x, 48.0, 0.06, 0.06, 1.1, 10.0, 50.0, 6), rtol=1e-12, atol=1e-9)
    assert np.any(np.isclose(x, (48.0 - 11.0) / 3.0))     # the corner where the line leaves the current limit


# ---------------------------------------------------------------- the voltage drive's current limit (issue 20)

@pytest.mark.parametrize("motor_set, V, R, L, kt, ke, i_lim", [
    (["plant.motors.inductance=2e-2"], 48.0, 1.1, 2e-2, 0.06, 0.06, 10.0),
    ([*[o for o in OTHER if "inductance" not in o], "plant.motors.inductance=4e-2"],     # Kt != Ke
     24.0, 2.3, 4e-2, 0.045, 0.05, 6.0),
])
def test_voltage_drive_limits_the_winding_current_as_the_circuit_solution(motor_set, V, R, L, kt, ke, i_lim):
    # the reducer held at omega (its velocity reset before every step, so the motor speed is held as the closed
    # form assumes): L di/dt = v - R i - Ke w_m from i = 0 at full voltage is i_inf (1 - exp(-t R/L)) until it
    # reaches the limit at t* = (L/R) ln(i_inf / (i_inf - I_lim)); a chopper then holds i = I_lim with the
    # terminal voltage lowered to R I_lim + Ke w_m
    sc = load_scenario("paper_simulation", ["plant.motors.drive=voltage", *motor_set])
    built = build_model(sc, "motor_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    ids = list(built.motor_ids)
    gear, w_out = sc.plant.gear_ratio, 0.02 * V / ke / sc.plant.gear_ratio      # 2 % of no-load speed
    w_m = gear * w_out
    i_inf = (V - ke * w_m) / R
    t_star = L / R * np.log(i_inf / (i_inf - i_lim))
    h = m.opt.timestep
    n = int(3 * t_star / h)
    current, volt = np.empty(n), np.empty(n)
    chop = built.chopper_slot
    for k in range(n):
        d.qvel[built.dof_reducer] = w_out
        d.ctrl[ids] = V
        d.ctrl[built.probe_actuator] = 0.0
        d.userdata[0] = 1.0                   # the force record: this step is "the first substep"
        mujoco.mj_step(m, d)
        current[k] = d.actuator_force[ids[0]] / kt          # MuJoCo's torque K'i' = Kt i
        volt[k] = d.userdata[chop + 3]
        assert np.all(d.ctrl[ids] == V)       # the caller's command is left in ctrl
    t = (np.arange(n) + 1) * h                # the force of a step carries the current at its end
    closed = np.minimum(i_inf * (1.0 - np.exp(-t * R / L)), i_lim)
    np.testing.assert_allclose(current, closed, rtol=1e-9, atol=1e-9 * i_lim)
    before, after = t + h <= t_star, t - h >= t_star   # whole steps before / after the limit is reached
    assert before.sum() >= 5 and after.sum() >= 5
    np.testing.assert_allclose(volt[before], V, rtol=1e-12)
    np.testing.assert_allclose(volt[after], R * i_lim + ke * w_m, rtol=1e-9)
    assert i_inf > 1.5 * i_lim                # without the limit the winding would carry 1.5x more (can fail)


def test_voltage_drive_step_keeps_the_winding_current_within_the_limit():
    # issue 20: paper_experiment, voltage drive, a 0.5 rad step. The command's own current (V_cmd - Ke w_m)/R
    # reaches several times the 10 A limit; the drive lowers the terminal voltage instead of clipping the torque
    base = ["plant.motors.drive=voltage", "reference.kind=step", "reference.amplitude=0.5", "sim.duration=1.5"]
    for extra in ([], ["plant.motors.inductance=0"]):
        sc = load_scenario("paper_experiment", base + extra)
        r = run_scenario(sc)
        assert r.diverged is None
        tr = r.traces
        w_m = 50.0 * tr["omega_reducer"]
        v_cmd = np.clip(1.1 * tr["u_command"] / (50 * 6 * 0.06), -48.0, 48.0)
        assert np.max(np.abs(v_cmd - 0.06 * w_m) / 1.1) > 3.0 * 10.0
        for i in range(1, 7):
            cur, volt = tr[f"motor_current_{i}"], tr[f"motor_voltage_{i}"]
            assert np.max(np.abs(cur)) <= 1.1 * 10.0
            assert np.max(np.abs(cur)) > 0.999 * 10.0            # it does run at the limit
            np.testing.assert_allclose(tr[f"motor_torque_{i}"], 0.06 * cur, rtol=1e-12, atol=1e-12)
            # the drive only lowers the command's magnitude, toward the back-EMF
            assert np.all(np.abs(volt) <= np.abs(v_cmd) + 1e-9)
            if extra:   # no inductance: the winding current is (v - Ke w_m)/R at the recorded substep's state
                np.testing.assert_allclose(cur, (volt - 0.06 * w_m) / 1.1, rtol=1e-9, atol=1e-9)
                free = np.abs(v_cmd - 0.06 * w_m) / 1.1 < 10.0 * (1 - 1e-9)
                np.testing.assert_allclose(volt[free], v_cmd[free], rtol=1e-12, atol=1e-12)
                assert (~free).sum() > 10


def test_an_open_motors_terminal_voltage_is_its_back_emf():
    sc = load_scenario("paper_simulation", ["sim.duration=0.5", "plant.motors.drive=voltage",
                                            "plant.motors.back_emf_constant=0.07", "reference.kind=ramp",
                                            "reference.slope=1.0", "controller.kp=2000", "controller.kd=100",
                                            "plant.faults=[{time: 0.2, kind: open, motor: 3}]"])
    r = run_scenario(sc)
    assert r.diverged is None
    tr = r.traces
    after = tr["time"] >= 0.2
    w_m = 50.0 * tr["omega_reducer"]
    np.testing.assert_allclose(tr["motor_voltage_3"][after], 0.07 * w_m[after], rtol=1e-12, atol=1e-12)
    assert np.all(tr["motor_current_3"][after] == 0.0)
    assert np.max(np.abs(w_m[after])) > 1.0
    assert not np.allclose(tr["motor_voltage_1"][after], tr["motor_voltage_3"][after])   # the others drive


def test_the_current_limit_holds_in_batches_under_every_integrator_and_with_a_hot_winding():
    base = ["plant.motors.drive=voltage", "reference.kind=step", "reference.amplitude=0.5", "sim.duration=1.5"]
    for integ in ("euler", "rk4"):
        tr = run_scenario(load_scenario("paper_experiment", base + [f"sim.integrator={integ}"])).traces
        peak = max(np.max(np.abs(tr[f"motor_current_{i}"])) for i in range(1, 7))
        assert 0.999 * 10.0 < peak <= 1.1 * 10.0, integ
    # a sweep's lanes run the same native limit: bit-identical to run
    scs = [load_scenario("paper_experiment", base + [f"controller.kp={kp}"]) for kp in (1.0, 2.0)]
    for sc, b in zip(scs, run_batch(scs, nthread=1)):
        r = run_scenario(sc)
        for c in ("u", "error", "friction_true"):
            assert np.array_equal(r.traces[c], b.traces[c]), c
    # stall at full voltage with the thermal model: the limit holds 10 A while R(T)*10 A < 48 V; once the hot
    # winding's R(T) = R (1 + tc T) needs more than the supply, the current follows 48 V / R(T) through the
    # winding's lag: per step (R, T held) i' = a i + (1 - a) 48/R(T), a = exp(-h/tau), tau = L/R (MuJoCo's cold one)
    th = "plant.motors.thermal={resistance: 2.0, capacitance: 0.05, temperature_coefficient: 0.0039}"
    sc = load_scenario("paper_simulation", ["plant.motors.drive=voltage", th])
    built = build_model(sc, "motor_probe")
    plant = Plant(built, sc)
    m, d = plant.m, plant.d
    ids = list(built.motor_ids)
    temp = int(m.actuator_actadr[ids[0]])
    a = np.exp(-m.opt.timestep * 1.1 / 3.3e-4)
    seen, i_prev = [], 0.0
    for _ in range(4000):
        d.qvel[built.dof_reducer] = 0.0
        d.ctrl[ids] = 48.0
        d.ctrl[built.probe_actuator] = 0.0
        r_hot = 1.1 * (1 + 0.0039 * d.act[temp])     # R at the temperature the step starts from
        mujoco.mj_step(m, d)
        seen.append((d.actuator_force[ids[0]] / 0.06, min(10.0, a * i_prev + (1 - a) * 48.0 / r_hot)))
        i_prev = seen[-1][0]
    i_got, i_exp = np.array(seen).T
    np.testing.assert_allclose(i_got, i_exp, rtol=1e-9, atol=1e-9)
    assert i_exp[0] == 10.0 and i_exp[-1] < 9.9        # both regimes visited
