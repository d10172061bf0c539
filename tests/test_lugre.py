"""LuGre friction (plant.friction.model: lugre): the native callbacks against the equations, the
bristle update against the exact solution, convergence with the timestep against scipy's solve_ivp,
probe friction against the steady state, probe presliding against the closed forms and the ODE, and
the evidence for not using MuJoCo's dcmotor ``lugre`` attribute.

The reference model is written here from Canudas de Wit, Olsson, Astrom, Lischinsky (1995):
dz/dt = w - sigma0 |w| z / g(w), g(w) = a0 + a1 exp(-(w/ws)^2), F = sigma0 z + sigma1 dz/dt + a2 w,
on the reducer inertia J = reducer_inertia + count * rotor_inertia * gear_ratio^2 (the load rides
inside the play).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import warnings

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from actuator_bench.config.scenario import load_scenario
from actuator_bench.control import laws
from actuator_bench.errors import ScenarioError
from actuator_bench.plant.builder import build_model
from actuator_bench.plant.stepper import Plant
from actuator_bench.runs.runner import run_scenario
from actuator_bench.studies.probes import (
    PRESLIDING_FIT,
    lugre_ramp_breakaway,
    presliding_torque,
    probe_friction,
    probe_presliding,
)

EPS = np.finfo(float).eps
LUGRE = ["plant.friction.model=lugre"]
#: a second, different LuGre set: heavier Coulomb and stiction, 3x softer bristles, lower damping,
#: Stribeck velocity 0.04 rad/s; softer, wider play and a lighter load, as tests/conftest.ALT_PLANT
ALT_LUGRE = LUGRE + [
    "plant.friction.coulomb=14.0", "plant.friction.stiction=4.0", "plant.friction.viscous=6.0",
    "plant.friction.bristle_stiffness=3.0e4", "plant.friction.bristle_damping=150.0",
    "plant.friction.stribeck_velocity=0.04", "plant.backlash.half_width=0.025", "plant.backlash.stiffness=3.0e3",
    "plant.load_inertia=4.0",
]


@pytest.fixture(scope="module", params=["builtin", "alt"])
def lugre_sc(request):
    return load_scenario("paper_simulation", ALT_LUGRE if request.param == "alt" else LUGRE)


# ------------------------------------------------------------------ the reference model, independently


def _params(sc):
    f, p = sc.plant.friction, sc.plant
    J = p.reducer_inertia + p.motors.count * p.motors.rotor_inertia * p.gear_ratio ** 2
    return f.coulomb, f.stiction, f.viscous, f.bristle_stiffness, f.bristle_damping, f.stribeck_velocity, J


def _lugre_ode(sc, torque):
    """rhs and Jacobian of (x, w, z) for an applied output torque(t) [N*m]."""
    a0, a1, a2, s0, s1, ws, J = _params(sc)

    def parts(w, z):
        e = np.exp(-(w / ws) ** 2)
        g = a0 + a1 * e
        dg = -2.0 * a1 * e * w / ws ** 2
        zd = w - s0 * abs(w) * z / g
        dzd_dz = -s0 * abs(w) / g
        dzd_dw = 1.0 - s0 * z * (np.sign(w) * g - abs(w) * dg) / g ** 2
        return zd, dzd_dz, dzd_dw

    def rhs(t, y):
        _, w, z = y
        zd, _, _ = parts(w, z)
        return [w, (torque(t) - (s0 * z + s1 * zd + a2 * w)) / J, zd]

    def jac(t, y):
        _, w, z = y
        _, dz, dw = parts(w, z)
        return [[0.0, 1.0, 0.0],
                [0.0, -(s1 * dw + a2) / J, -(s0 + s1 * dz) / J],
                [0.0, dw, dz]]

    return rhs, jac


def _solve(sc, torque, t_end, breaks=()):
    rhs, jac = _lugre_ode(sc, torque)
    edges = [0.0, *breaks, t_end]
    y0, sols = [0.0, 0.0, 0.0], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for lo, hi in zip(edges[:-1], edges[1:]):   # the torque's kinks are interval ends
            s = solve_ivp(rhs, (lo, hi), y0, method="Radau", jac=jac, rtol=1e-10, atol=1e-14, dense_output=True,
                          max_step=2e-3)
            assert s.success, s.message
            sols.append((lo, hi, s.sol))
            y0 = s.y[:, -1]

    def at(t):
        t = np.asarray(t)
        out = np.empty((3, t.size))
        for lo, hi, sol in sols:
            sel = (t >= lo) & (t <= hi)
            out[:, sel] = sol(t[sel])
        return out

    return at


# ------------------------------------------------------------------ the native callbacks are the laws


def test_native_bristle_force_and_update_are_the_laws(lugre_sc):
    from actuator_bench.plant import native

    native.install()   # the callbacks this test steps (a Plant installs them; run alone, nothing else has)
    built = build_model(lugre_sc)
    m, f = built.model, lugre_sc.plant.friction
    d = mujoco.MjData(m)
    ir, adr, dt = built.dof_reducer, m.actuator_actadr[built.lugre_actuator], m.opt.timestep
    args = (f.coulomb, f.stiction, f.stribeck_velocity, f.bristle_stiffness)
    zmax = f.breakaway / f.bristle_stiffness
    for w in (-3.0, -0.2, -f.stribeck_velocity, -1e-3, -1e-9, 0.0, 1e-9, 1e-4, 0.05, 0.3, 1.0, 7.5):
        for z in (-zmax, -0.3 * zmax, 0.0, 0.6 * zmax, zmax):
            mujoco.mj_resetData(m, d)
            d.qvel[ir] = w
            d.act[adr] = z
            mujoco.mj_forward(m, d)
            want = -laws.lugre_bristle_force(z, w, *args, f.bristle_damping)
            got = float(d.qfrc_passive[ir] - d.qfrc_damper[ir])
            # numpy's exp vs libm's: one ulp of g, then the sums
            assert abs(got - want) <= 8 * EPS * (f.bristle_stiffness * zmax + f.bristle_damping * (abs(w) + 2 * abs(w))) + 1e-300
            z_next = laws.lugre_observer_step(z, w, 0.0, dt, 0.0, *args)[0]   # the exact step, k = 0
            mujoco.mj_step(m, d)
            # MuJoCo's Euler update z + dt*act_dot of the callback's rate is the exact step to rounding
            assert abs(float(d.act[adr]) - z_next) <= 8 * EPS * zmax, (w, z)
            # the exact step of the ODE with w held, written out here: z_ss + (z - z_ss) e^(-r dt)
            g = f.coulomb + f.stiction * np.exp(-(w / f.stribeck_velocity) ** 2)
            r = f.bristle_stiffness * abs(w) / g
            z_ss = np.sign(w) * g / f.bristle_stiffness
            assert abs(z_next - (z_ss + (z - z_ss) * np.exp(-r * dt))) <= 8 * EPS * zmax
    # the state actuator applies no force: the motors' record is untouched
    assert d.actuator_force[built.lugre_actuator] == 0.0


class _WatchZ(Plant):
    """The run's plant, also keeping the largest |z| and sigma0*|w|*dt/g(0) seen after each period."""

    def __init__(self, built, sc):
        super().__init__(built, sc)
        self.adr = built.model.actuator_actadr[built.lugre_actuator]
        self.zmax = self.rdt = 0.0

    def advance(self) -> None:
        super().advance()
        f = self.built.model.opt.timestep
        self.zmax = max(self.zmax, abs(float(self.d.act[self.adr])))
        self.rdt = max(self.rdt, self._s0 * abs(float(self.d.qvel[self.ir])) * f / self._fs)


def test_the_bristle_never_leaves_its_envelope_in_a_closed_loop_run(lugre_sc):
    # the exact update is a convex combination of z and g/sigma0*sign(w): |z| <= g(0)/sigma0 always,
    # also while sliding at r*dt >> 2 where explicit Euler of dz/dt would diverge
    sc = load_scenario("paper_simulation", (ALT_LUGRE if lugre_sc.plant.friction.coulomb == 14.0 else LUGRE)
                       + ["sim.duration=4", "controller.kind=paper_smooth"])
    f = sc.plant.friction
    _WatchZ._s0, _WatchZ._fs = f.bristle_stiffness, f.breakaway
    held: list[_WatchZ] = []
    res = run_scenario(sc, plant_factory=lambda b, s: held.append(_WatchZ(b, s)) or held[-1])
    plant = held[0]
    assert res.diverged is None and plant.warnings() == 0
    assert plant.zmax <= f.breakaway / f.bristle_stiffness * (1 + 1e-12)
    if f.bristle_stiffness == 1e5:   # the built-in bristles: it did slide where explicit Euler of dz/dt diverges
        assert plant.rdt > 2.0


def test_recorded_friction_is_the_lugre_friction_of_the_state_at_tk():
    sc = load_scenario("paper_simulation", LUGRE)
    built = build_model(sc)
    plant = Plant(built, sc)
    f = sc.plant.friction
    adr = built.model.actuator_actadr[built.lugre_actuator]
    for k in range(2000):
        z, w = float(plant.d.act[adr]), float(plant.d.qvel[plant.ir])
        plant.set_command(25.0 * np.sin(2 * np.pi * 1.0 * k * 1e-3))
        plant.advance()
        want = laws.lugre_friction(z, w, f.coulomb, f.stiction, f.viscous, f.stribeck_velocity,
                                   f.bristle_stiffness, f.bristle_damping)
        assert abs(plant.friction_true - want) <= 1e-12 * max(1.0, abs(want)) + 16 * EPS * 1e3, k
    assert plant.warnings() == 0


def test_closed_loop_friction_is_the_steady_state_while_sliding_steadily():
    sc = load_scenario("paper_simulation", LUGRE)
    tr = run_scenario(sc).traces
    f = sc.plant.friction
    w = tr["omega_reducer"]
    # steady: |w| well above the bristle's settling velocity and w constant to 1 % over the last 20 ms
    steady = np.zeros(w.size, bool)
    for k in range(20, w.size):
        win = w[k - 20:k + 1]
        steady[k] = abs(w[k]) > 0.05 and np.all(np.sign(win) == np.sign(w[k])) and np.ptp(win) < 0.01 * abs(w[k])
    ss = np.sign(w) * (f.coulomb + f.stiction * np.exp(-(w / f.stribeck_velocity) ** 2)) + f.viscous * w
    assert steady.mean() > 0.3
    assert np.abs(tr["friction_true"][steady] - ss[steady]).max() <= 0.01 * f.breakaway


# ------------------------------------------------------------------ convergence with the timestep


def _free_reducer_run(overrides, amplitude, t_end):
    """The run model with the play opened to +-1 rad (the load never engages): a torque
    amplitude*sin(pi t) per physics step; returns (dt, reducer velocity after each step)."""
    sc = load_scenario("paper_simulation", LUGRE + ["plant.backlash.half_width=1.0"] + overrides)
    built = build_model(sc)
    plant = Plant(built, sc)
    dt = built.model.opt.timestep
    n = int(round(t_end / dt))
    w = np.empty(n)
    for i in range(n):
        plant.set_command(amplitude * np.sin(np.pi * i * dt))
        plant.step_physics()
        w[i] = plant.d.qvel[plant.ir]
    assert abs(plant.d.qpos[plant.qs]) < 0.9 and plant.warnings() == 0
    return sc, dt, w


@pytest.mark.slow
def test_bristle_integration_converges_to_the_ode_with_the_timestep():
    amplitude, t_end = 20.0, 2.0    # above the 9.5 N*m breakaway: sticks, breaks away, slides, reverses
    sc0 = load_scenario("paper_simulation", LUGRE)
    ref = _solve(sc0, lambda t: amplitude * np.sin(np.pi * t), t_end)
    errs = []
    for dt in (5e-4, 2.5e-4, 1.25e-4):
        _, h, w = _free_reducer_run([f"sim.timestep={dt}"], amplitude, t_end)
        wr = ref(np.arange(1, w.size + 1) * h)[1]
        errs.append(np.abs(w - wr).max())
        peak = np.abs(wr).max()
    # first order (the torque is held over each step, the bristle force is explicit): each halving
    # of dt halves the error; at the built-in 0.5 ms the worst velocity error is < 1 % of the peak
    assert 0.4 < errs[1] / errs[0] < 0.6 and 0.4 < errs[2] / errs[1] < 0.6, errs
    assert errs[0] < 0.01 * peak, (errs, peak)


@pytest.mark.slow
def test_mujoco_dcmotor_lugre_is_these_equations_but_its_implicit_sigma1_makes_it_less_accurate():
    """Why the plant does not use MuJoCo's <dcmotor lugre="...">: same equations (static = a0 + a1) and
    the same exact bristle update, but implicitfast takes d(force)/d(w) = -sigma1 for every state,
    while sliding the true derivative is ~0, so the reducer responds as if it were heavier."""
    sc = load_scenario("paper_simulation", LUGRE)
    a0, a1, a2, s0, s1, ws, J = _params(sc)
    xml = f"""<mujoco><option timestep="0.0005" integrator="implicitfast" gravity="0 0 0"/>
      <worldbody><body><inertial pos="0 0 0" mass="1" diaginertia="{J} {J} {J}"/>
      <joint name="j" type="hinge" axis="0 0 1" damping="{a2}"/></body></worldbody>
      <actuator><dcmotor joint="j" input="none" resistance="1" motorconst="0 0" lugre="{s0} {s1} {a0} {a0 + a1} {ws}"/>
      </actuator></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    args = (a0, a1, ws, s0)
    for w, z in ((0.003, 5e-5), (-0.2, -3e-5), (1.0, 9e-5)):
        mujoco.mj_resetData(m, d)
        d.qvel[0], d.act[0] = w, z
        mujoco.mj_forward(m, d)
        assert abs(d.act_dot[0] - laws.lugre_z_dot(z, w, *args)) <= 1e-12
        assert abs(-d.actuator_force[0] - laws.lugre_bristle_force(z, w, *args, s1)) <= 1e-9
        mujoco.mj_step(m, d)
        assert d.qDeriv[0] == pytest.approx(-a2 - s1)       # implicitfast's derivative: constant -sigma1
        assert abs(d.act[0] - laws.lugre_observer_step(z, w, 0.0, m.opt.timestep, 0.0, *args)[0]) <= 1e-15
    # the same free-reducer motion as the convergence test, both against the ODE
    amplitude, t_end = 20.0, 2.0
    ref = _solve(sc, lambda t: amplitude * np.sin(np.pi * t), t_end)
    mujoco.mj_resetData(m, d)
    n = int(round(t_end / m.opt.timestep))
    w_dc = np.empty(n)
    for i in range(n):
        d.qfrc_applied[0] = amplitude * np.sin(np.pi * i * m.opt.timestep)
        mujoco.mj_step(m, d)
        w_dc[i] = d.qvel[0]
    _, h, w_native = _free_reducer_run([], amplitude, t_end)
    wr = ref(np.arange(1, n + 1) * h)[1]
    err_dc, err_native = np.abs(w_dc - wr).max(), np.abs(w_native - wr).max()
    assert err_dc > 5 * err_native, (err_dc, err_native)


# ------------------------------------------------------------------ probe friction on a LuGre plant


@pytest.fixture(scope="module")
def lugre_friction_probe(lugre_sc):
    return probe_friction(lugre_sc)


def test_probe_friction_matches_the_lugre_steady_state_within_1pct_of_breakaway(lugre_sc, lugre_friction_probe):
    res, f = lugre_friction_probe, lugre_sc.plant.friction
    w = res.omega
    assert res.model == "lugre" and np.abs(w).min() < 1.05e-3 and np.abs(w).max() > 9.9 and w.min() < 0 < w.max()
    ss = np.sign(w) * (f.coulomb + f.stiction * np.exp(-(w / f.stribeck_velocity) ** 2)) + f.viscous * w
    assert np.allclose(res.torque_model, ss, rtol=1e-12, atol=1e-12)
    assert np.abs(res.torque_measured - ss).max() <= 0.01 * f.breakaway


def test_probe_friction_lugre_breakaway_is_the_rate_dependent_prediction(lugre_sc, lugre_friction_probe):
    res, f = lugre_friction_probe, lugre_sc.plant.friction
    # quasi-static: 1 - sigma0 z/g = rate/(sigma0 v) when the ramp reaches v (formula written out here)
    v, rate, s0 = res.breakaway_velocity, res.ramp_rate, f.bristle_stiffness
    g = f.coulomb + f.stiction * np.exp(-(v / f.stribeck_velocity) ** 2)
    want = g * (1 - rate / (s0 * v)) + f.bristle_damping * rate / s0 + f.viscous * v
    assert lugre_ramp_breakaway(f, rate, v) == pytest.approx(want, rel=1e-12)
    assert abs(res.breakaway_measured - want) <= 0.01 * f.breakaway
    assert res.slide_displacement_110 > 1e-2      # 110 % of g(0) held 2 s slides


def test_probe_friction_lugre_soft_bristles_do_not_carry_the_gear_into_the_load():
    # sigma0 = 3e3 N*m/rad, g(0) = 9 N*m: at the breakaway the bristle has deflected -(g/sigma0)*ln(1 - F/g)
    # ~ 1.0e-2 rad, the whole play j0 = 0.01 rad. With the load met, the ramp's breakaway came out 9.058 N*m
    # against the 8.722 of the quasi-static prediction written out here (3.7 % of g(0)); the probe opens the play
    sets = ["plant.friction.model=lugre", "plant.friction.coulomb=3", "plant.friction.stiction=6", "plant.friction.viscous=0",
            "plant.friction.bristle_stiffness=3e3", "plant.friction.bristle_damping=40", "plant.friction.stribeck_velocity=0.3"]
    sc = load_scenario("paper_simulation", sets)
    res = probe_friction(sc, points_per_decade=1)
    v, rate, s0 = res.breakaway_velocity, res.ramp_rate, 3e3
    g = 3.0 + 6.0 * np.exp(-(v / 0.3) ** 2)
    want = g * (1 - rate / (s0 * v)) + 40.0 * rate / s0
    assert -(9.0 / s0) * np.log(1 - want / 9.0) > sc.plant.backlash.half_width     # the case: deflection > play
    assert abs(res.breakaway_measured - want) <= 0.01 * 9.0
    w = res.omega
    ss = np.sign(w) * (3.0 + 6.0 * np.exp(-(w / 0.3) ** 2))
    assert np.abs(res.torque_measured - ss).max() <= 0.01 * 9.0


# ------------------------------------------------------------------ probe presliding


@pytest.fixture(scope="module")
def lugre_presliding(lugre_sc):
    return probe_presliding(lugre_sc)


def test_presliding_initial_slope_is_one_over_sigma0(lugre_sc, lugre_presliding):
    res, f = lugre_presliding, lugre_sc.plant.friction
    s0, fs = f.bristle_stiffness, f.breakaway
    assert res.initial_slope_model == 1.0 / s0
    # tolerance: the bias of the probe's cubic fit on the quasi-static virgin branch
    # x = -(F_s/sigma0) ln(1 - F/F_s) over the same torque window (computed here), plus 0.5 % for
    # what quasi-statics neglects (the rate offset (sigma1 + alpha2/(1-F/F_s))*dF/dt/sigma0 varies
    # by alpha2*rate/(sigma0*F_s*(1-0.2)^2) < 1e-4 relative over the window; inertia J*rate^2/(sigma0*F_s) ~ 1e-6)
    F = np.linspace(PRESLIDING_FIT[0] * fs, PRESLIDING_FIT[1] * fs, 2001)
    c = np.polynomial.polynomial.polyfit(F, -(fs / s0) * np.log1p(-F / fs), 3)
    bias = abs(c[1] * s0 - 1.0)
    assert bias < 0.005
    assert abs(res.initial_slope_measured * s0 - 1.0) <= bias + 0.005, res.initial_slope_measured * s0


def test_presliding_loop_has_lugre_hysteresis_with_its_sign(lugre_sc, lugre_presliding):
    res, f = lugre_presliding, lugre_sc.plant.friction
    s0, fs, a = f.bristle_stiffness, f.breakaway, res.amplitude / f.breakaway
    # quasi-static LuGre (g = F_s at presliding velocities): the descending branch crosses zero torque
    # at -(F_s/sigma0) ln(1 - a^2) above the rising one (which returns to 0); the virgin branch
    # reaches -(F_s/sigma0) ln(1 - a) at +a F_s
    residual = -(fs / s0) * np.log(1 - a * a)
    peak = -(fs / s0) * np.log(1 - a)
    # what quasi-statics neglects: the bristle carries the ramp (rate A/T) minus the damping torques
    # sigma1*dz/dt + alpha2*w, dz/dt = rate/sigma0 and w = dz/dt/(1 -+ sigma0 z/g): a lag of
    # lag0 = (sigma1 + alpha2)*rate/sigma0 at zero deflection, lag_a = (sigma1 + alpha2/(1 - a))*rate/sigma0
    # at the peak. It moves x by lag*dx/dF: at the peak by lag_a/(sigma0*(1 - a)); at zero torque by
    # lag0/sigma0 on each branch, plus the lower peak carried down the descending branch,
    # (1/(1 - a) - 1/(1 + a))*lag_a/sigma0. Plus 0.3 % for inertia and g(w) < F_s.
    rate = res.amplitude / res.leg_time
    lag0 = (f.bristle_damping + f.viscous) * rate / s0
    lag_a = (f.bristle_damping + f.viscous / (1 - a)) * rate / s0
    assert res.residual_measured > 0.5 * fs / s0                    # nonzero, and descending above rising
    tol_r = (2 * lag0 + (1 / (1 - a) - 1 / (1 + a)) * lag_a) / s0 + 0.003 * residual
    assert abs(res.residual_measured - residual) <= tol_r
    assert abs(res.peak_displacement_measured - peak) <= lag_a / (s0 * (1 - a)) + 0.003 * peak
    assert res.max_abs_transmitted == 0.0                           # the load never engaged


@pytest.mark.slow
def test_presliding_loop_is_the_ode_solution(lugre_sc, lugre_presliding, tmp_path):
    res = lugre_presliding
    T, A = res.leg_time, res.amplitude
    ref = _solve(lugre_sc, lambda t: presliding_torque(np.array([t]), A, T)[0], 4 * T, breaks=(T, 3 * T))
    dt = lugre_sc.sim.timestep
    t = np.arange(res.torque.size) * dt
    x = ref(t)[0]
    assert np.abs(res.displacement - x).max() <= 0.005 * np.abs(x).max()
    # the CSV carries the loop
    res.write_csv(tmp_path / "presliding.csv")
    rows = np.genfromtxt(tmp_path / "presliding.csv", delimiter=",", names=True)
    assert rows.dtype.names == ("torque", "displacement") and rows.size > 1000
    assert np.abs(rows["torque"]).max() == pytest.approx(A)


def test_presliding_on_a_tustin_plant_does_not_move(plant_scenario):
    res = probe_presliding(plant_scenario)
    # the frictionloss constraint sticks below breakaway: no displacement at all (the same probe
    # on the LuGre plant moves 1.5e-4 rad); bound 1e-9 rad, five orders below that
    assert res.model == "tustin"
    assert res.max_abs_displacement <= 1e-9
    assert abs(res.residual_measured) <= 1e-9 and res.initial_slope_model == 0.0


@pytest.mark.slow
def test_probe_presliding_cli_writes_csv_and_summary(tmp_path):
    vals = ["plant.friction.model=lugre", "plant.friction.bristle_stiffness=5e4", "plant.friction.coulomb=6"]
    r = subprocess.run([sys.executable, "-m", "actuator_bench", "probe", "presliding", "paper_simulation",
                        "--out", str(tmp_path), *[x for v in vals for x in ("--set", v)]],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    summ = json.loads((tmp_path / "presliding_summary.json").read_text())
    assert summ["initial_slope_model"] == 1 / 5e4
    assert abs(summ["initial_slope_measured"] * 5e4 - 1) < 0.01
    assert (tmp_path / "presliding.csv").read_text().splitlines()[0] == "torque,displacement"


# ------------------------------------------------------------------ scenario keys


@pytest.mark.parametrize("overrides, key", [
    (LUGRE + ["plant.friction.stribeck=10"], "plant.friction.stribeck"),          # Tustin's beta on LuGre
    (["plant.friction.bristle_stiffness=1e5"], "plant.friction.bristle_stiffness"),  # LuGre's sigma0 on Tustin
    (["plant.friction.stribeck_velocity=0.1"], "plant.friction.stribeck_velocity"),
    (LUGRE + ["plant.friction.coulomb=0"], "plant.friction.coulomb"),             # g divides dz/dt
    (LUGRE + ["plant.friction.bristle_stiffness=0"], "plant.friction.bristle_stiffness"),
    (LUGRE + ["plant.friction.stribeck_velocity=-1"], "plant.friction.stribeck_velocity"),
    (LUGRE + ["plant.friction.bristle_damping=5000"], "plant.friction.bristle_damping"),
    (LUGRE + ["plant.friction.bristle_damping=10"], "plant.friction.bristle_damping"),     # too little for the spring
    (LUGRE + ["sim.integrator=rk4"], "plant.friction.model"),             # its stages mix the exact step
    (["plant.friction.model=dahl"], "plant.friction.model"),
])
def test_lugre_keys_are_validated_by_name(overrides, key):
    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", overrides)
    assert ei.value.key == key and "\n" not in str(ei.value)


def test_switching_the_model_keeps_the_shared_keys_and_drops_the_others(tmp_path):
    sc = load_scenario("paper_simulation", ["plant.friction.coulomb=7", "plant.friction.model=lugre",
                                            "plant.friction.bristle_damping=250"])
    f = sc.plant.friction
    assert (f.model, f.coulomb, f.stiction, f.viscous, f.bristle_damping) == ("lugre", 7.0, 1.5, 16.0, 250.0)
    # the nominal model is the plant as written (Tustin, beta = 10 s/rad): --set never changes beliefs
    assert sc.nominal.friction.stribeck == 10.0 and sc.nominal.friction.coulomb == 8.0
    # a plant written as LuGre gives a compensator assuming eq (2) beta = 1/omega_s by default
    p = tmp_path / "lugre.yaml"
    p.write_text("plant:\n  friction: {model: lugre, coulomb: 6.0, stribeck_velocity: 0.05}\n")
    sc2 = load_scenario(p)
    assert sc2.nominal.friction.stribeck == 20.0 and sc2.nominal.friction.coulomb == 6.0
    # the resolved scenario round-trips and the default stays Tustin
    q = tmp_path / "resolved.yaml"
    q.write_text(sc2.to_yaml())
    assert load_scenario(q) == sc2
    assert load_scenario("paper_simulation").plant.friction.model == "tustin"


def test_the_bristle_damping_bounds_are_the_stability_limits_of_the_explicit_step():
    # J x'' + sigma1 x' + sigma0 x = 0 with the force and the z update from the start of the step,
    # the damper alpha2 implicit: stable iff sigma1 + alpha2 > sigma0*dt and (2 sigma1 dt - sigma0 dt^2)/J < 4.
    # The plant (validation bypassed) under a presliding torque step, on either side of each edge;
    # scenarios are refused with margins (1.5 and 3.2).
    sc = load_scenario("paper_simulation", LUGRE + ["plant.backlash.half_width=1.0"])
    *_, J = _params(sc)
    p = sc.plant
    dt, a2 = sc.sim.timestep, p.friction.viscous
    for s0 in (1e5, 1e6):
        lo = s0 * dt - a2
        hi = (4 * J + s0 * dt * dt) / (2 * dt)
        for s1, stable in ((0.8 * lo, False), (1.2 * lo, True), (0.9 * hi, True), (1.1 * hi, False)):
            bad = dataclasses.replace(sc, plant=dataclasses.replace(
                p, friction=dataclasses.replace(p.friction, bristle_stiffness=s0, bristle_damping=s1)))
            plant = Plant(build_model(bad), bad)
            plant.set_command(2.0)
            xs = np.empty(4000)
            for i in range(4000):
                plant.step_physics()
                xs[i] = plant.d.qpos[plant.qr]
            settled = plant.warnings() == 0 and np.ptp(xs[-400:]) <= 1e-3 * abs(xs[-1])
            assert settled == stable, (s0, s1, stable)
            if stable:   # held below breakaway within a few presliding lengths (path-dependent: it rang)
                assert 0 < xs[-1] < 5 * p.friction.breakaway / s0
    with pytest.raises(ScenarioError, match=r"in \[59, 738.6\]"):
        load_scenario("paper_simulation", LUGRE + ["plant.friction.bristle_damping=800"])
    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", LUGRE + ["plant.friction.bristle_stiffness=2e6"])
    assert ei.value.key == "plant.friction.bristle_stiffness" and "1.459e+06" in str(ei.value)
    assert load_scenario("paper_simulation", LUGRE + ["plant.friction.bristle_damping=800", "sim.timestep=0.00025"])
    assert load_scenario("paper_simulation", LUGRE + ["plant.friction.bristle_stiffness=1e6",
                                                      "plant.friction.bristle_damping=944"])   # critical damping fits
