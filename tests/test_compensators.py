"""The compensators practitioners compare with (docs/compensators.md), each against an independent expectation.

LuGre observer (Canudas de Wit et al. 1995), Friedland-Park Coulomb observer (1992), disturbance observer with a
binomial Q-filter, and the smooth backlash (dead-zone) inverse: closed forms, a second integration method, the
filter's formula, the inverse's definition; then each on the bench against ``pd`` where its source says it helps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.signal import cont2discrete

from actuator_bench.config.context import make_controller
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control import laws
from actuator_bench.control.kinds.lugre import lugre_default_k
from actuator_bench.control.observers import BinomialLowpass, DisturbanceObserver, FriedlandParkObserver, LuGreObserver
from actuator_bench.control.sensors import Measurement
from actuator_bench.runs.batch import DETERMINISTIC_METRICS, run_batch
from actuator_bench.runs.runner import run_scenario

A0, A1, A2, WS, S0, S1 = 8.0, 1.5, 16.0, 0.1, 1.0e5, 300.0


# ------------------------------------------------------------------------------------------------ LuGre

@pytest.mark.parametrize("z0, w, e, k, dt", [
    (0.0, 1.0, 0.0, 0.0, 1e-3), (5e-5, -0.3, 0.01, 2.0, 1e-3), (-8e-5, 0.02, -0.2, 0.5, 5e-4),
    (1e-5, 1e-9, 0.1, 1.0, 1e-3), (3e-5, 0.0, 0.05, 3.0, 1e-3), (0.0, 2e-7, 0.0, 0.0, 1e-3),
])
def test_lugre_observer_step_is_the_ode_solution(z0: float, w: float, e: float, k: float, dt: float) -> None:
    # second method: the ODE dz/dt = w - sigma0*|w|/g(w)*z - k*e integrated numerically (w, e held)
    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        return w - S0 * abs(w) / laws.lugre_g(w, A0, A1, WS) * z - k * e

    ref = solve_ivp(rhs, (0.0, dt), [z0], method="Radau", rtol=1e-12, atol=1e-18).y[0, -1]
    z, zd = laws.lugre_observer_step(z0, w, e, dt, k, A0, A1, WS, S0)
    assert z == pytest.approx(ref, rel=1e-8, abs=1e-15)
    assert zd == pytest.approx(float(rhs(0.0, np.array([z]))[0]), rel=1e-12, abs=1e-15)


def test_lugre_observer_converges_to_the_static_curve_and_decays_at_its_closed_form_rate() -> None:
    for w in (1.0, -0.25, 0.05):
        ob = LuGreObserver(A0, A1, A2, WS, S0, S1, k=0.0)
        ob.z = 0.0
        g = laws.lugre_g(w, A0, A1, WS)
        r = S0 * abs(w) / g
        dt = 2e-6 / abs(w)             # a few steps per time constant: the decay is seen, not jumped over
        z_ss = math.copysign(g / S0, w)
        for n in range(1, 40):
            f = ob.update(w, 0.0, dt)
            assert ob.z == pytest.approx(z_ss * (1.0 - math.exp(-r * n * dt)), rel=1e-9)
        for _ in range(2000):
            f = ob.update(w, 0.0, dt)
        # steady sliding: F_hat = g(w)*sign(w) + alpha2*w, the LuGre static map
        assert f == pytest.approx(math.copysign(g, w) + A2 * w, rel=1e-9)


def test_lugre_observer_at_rest_integrates_minus_k_e() -> None:
    ob = LuGreObserver(A0, A1, A2, WS, S0, S1, k=0.4)
    for n in range(1, 101):
        f = ob.update(0.0, 0.02, 1e-3)
        assert ob.z == pytest.approx(-0.4 * 0.02 * n * 1e-3, rel=1e-12)
    # F_hat = sigma0*z + sigma1*dz/dt with dz/dt = -k*e
    assert f == pytest.approx(S0 * ob.z - S1 * 0.4 * 0.02, rel=1e-12)


def test_lugre_default_k_is_half_the_routh_bound_of_the_loop_at_rest() -> None:
    # J s^3 + Kd s^2 + (Kp + sigma1 k) s + sigma0 k: roots in the left half plane below the bound (sigma1 = 0: exactly)
    kp, kd, J = 10.0, 5.0, 11.0
    k = lugre_default_k(kp, kd, J, S0)
    bound = kp * kd / (J * S0)
    assert k == pytest.approx(bound / 2)
    for kk, stable in ((k, True), (0.99 * bound, True), (1.01 * bound, False)):
        roots = np.roots([J, kd, kp, S0 * kk])
        assert (roots.real < 0).all() == stable


# ----------------------------------------------------------------------------------------- Friedland-Park

def test_friedland_park_error_is_exactly_geometric_on_the_euler_plant() -> None:
    # plant sampled as the observer assumes: w[k] = w[k-1] + dt*(u[k-1] - a*sign(w[k-1]) - alpha2*w[k-1])/J
    a, J, dt, rate = 6.0, 11.0, 1e-3, 3.0
    k = rate * J
    fp = FriedlandParkObserver(k=k, mu=1.0, inertia=J, viscous=A2, a_init=9.0)
    w, u = 0.4, 0.0
    errors = []
    for n in range(3000):
        a_hat = fp.update(w, u, dt)
        errors.append(a - a_hat)
        u = 10.0 + 6.0 * math.sin(0.01 * n)       # keeps w > 0
        w = w + dt * (u - a * math.copysign(1.0, w) - A2 * w) / J
    q = 1.0 - k * dt / J
    want = np.array([errors[0] * q ** n for n in range(len(errors))])
    assert errors[0] == pytest.approx(-3.0)
    np.testing.assert_allclose(errors, want, rtol=1e-6, atol=1e-11)


@pytest.mark.parametrize("mu", [1.0, 2.0])
def test_friedland_park_converges_on_a_continuous_plant_at_its_rate(mu: float) -> None:
    # second method: J dw/dt = u - a sign(w) - alpha2 w integrated by scipy between samples (u held), the velocity
    # estimated as an encoder drive does (backward difference of the sampled angle); a_hat -> a at the rate
    # k*mu*|w|^(mu-1)/J of the source
    a, J, dt, rate = 7.0, 11.0, 1e-3, 2.0
    k = rate * J / mu
    fp = FriedlandParkObserver(k=k, mu=mu, inertia=J, viscous=A2, a_init=3.0)

    def rhs(_t: float, x: np.ndarray, u: float) -> list[float]:
        return [x[1], (u - a * math.copysign(1.0, x[1]) - A2 * x[1]) / J]

    x = np.array([0.0, 1.0])
    th_prev, u, t_end = 0.0, 0.0, 3.0
    lam_int = 0.0
    a_hat = fp.update(1.0, 0.0, dt)
    for _ in range(1, int(t_end / dt)):
        u = 30.0
        x = solve_ivp(rhs, (0.0, dt), x, args=(u,), rtol=1e-11, atol=1e-13).y[:, -1]
        w_meas = (x[0] - th_prev) / dt
        th_prev = x[0]
        lam_int += k * mu * abs(w_meas) ** (mu - 1.0) / J * dt
        a_hat = fp.update(w_meas, u, dt)
    assert x[1] > 0.5                                          # it kept sliding one way
    # the error has decayed by exp(-integral of the rate) (4 e-folds here), to the sampling error of the velocity
    assert abs(a - a_hat) < 4.0 * math.exp(-lam_int) + 0.02
    assert abs(a - a_hat) < 0.01 * a


def test_power_gives_floats_and_arrays_the_same_bits() -> None:
    # numpy's scalar-exponent fast paths (2.0 -> square, 0.5 -> sqrt) differ from its general loop in the last bit;
    # the law must give a run and a batch (stacked exponent) the same bits for every exponent
    rng = np.random.default_rng(3)
    x = np.concatenate([[0.0, 1e-300, 1.0], np.abs(rng.standard_normal(3000)) * 10.0 ** rng.uniform(-4, 2, 3000)])
    for y in (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 3.7):
        floats = [laws._power(v, y) for v in x.tolist()]
        for arr in (laws._power(x, y), laws._power(x, np.full(x.size, y))):
            assert np.array_equal(arr.view(np.int64), np.array(floats).view(np.int64)), y


def test_friedland_park_holds_its_estimate_at_rest() -> None:
    fp = FriedlandParkObserver(k=20.0, mu=1.0, inertia=1.0, viscous=0.0, a_init=5.0)
    for _ in range(100):
        assert fp.update(0.0, 50.0, 1e-3) == 5.0


# ------------------------------------------------------------------------------------------------- DOB

def _chain(tau: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = (np.eye(n, k=-1) - np.eye(n)) / tau
    B = np.zeros((n, 1))
    B[0, 0] = 1.0 / tau
    C = np.zeros((1, n))
    C[0, -1] = 1.0
    return A, B, C


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_binomial_zoh_matrices_are_the_matrix_exponential(order: int) -> None:
    tau, T = 1.0 / (2 * math.pi * 7.0), 1e-3
    A, B, _ = _chain(tau, order)
    Phi = expm(A * T)
    M = expm(np.block([[A, B], [np.zeros((1, order + 1))]]) * T)   # Van Loan: [[Phi, Gamma], [0, 1]]
    phi, gam = laws.binomial_zoh(T / tau, order)
    for i in range(order):
        for j in range(order):
            assert Phi[i, j] == pytest.approx(phi[i - j] if i >= j else 0.0, rel=1e-12, abs=1e-15)
        assert M[i, order] == pytest.approx(gam[i], rel=1e-12)


@pytest.mark.parametrize("order, fb", [(2, 10.0), (3, 5.0), (4, 20.0)])
def test_q_filter_frequency_response_is_its_formula(order: int, fb: float) -> None:
    T = 1e-3
    tau = 1.0 / (2 * math.pi * fb)
    A, B, C = _chain(tau, order)
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, np.zeros((1, 1))), T, method="zoh")
    for f in (0.3 * fb, fb, 3.0 * fb):
        w = 2 * math.pi * f
        q = BinomialLowpass(fb, order, T)
        n = int(round(40.0 / (f * T)))             # 40 periods: the transient (a few tau) is gone after the first 20
        k = np.arange(n)
        x = np.sin(w * T * k)
        y = np.array([q.update(v) for v in x.tolist()])
        half = n // 2
        # least-squares amplitude/phase on the second half
        M = np.column_stack([np.sin(w * T * k[half:]), np.cos(w * T * k[half:])])
        (s, c), *_ = np.linalg.lstsq(M, y[half:], rcond=None)
        measured = complex(s, c)                    # y = Re(H) sin + Im(H) cos for x = sin
        z = np.exp(1j * w * T)
        h_d = z * (Cd @ np.linalg.solve(z * np.eye(order) - Ad, Bd))[0, 0]   # Q_d(z) = z Q_zoh(z), by scipy
        assert abs(measured - h_d) < 1e-7 * max(1.0, abs(h_d))
        # the continuous formula, with the discrete filter's half-sample lead e^{+jwT/2}: agree to O((wT)^2)
        h_c = complex(laws.binomial_lowpass(w, tau, order)) * np.exp(0.5j * w * T)
        assert abs(h_d - h_c) <= (order * (w * T) ** 2 + (w * T / (1 + w * tau)) ** 2) * abs(h_c) + 1e-12


@pytest.mark.parametrize("order", [2, 3, 4])
def test_dob_estimates_a_constant_disturbance_with_the_step_response_of_q(order: int) -> None:
    # the nominal plant J*theta'' = u - d with u held: exact ZOH samples; d_hat must be d times Q's step response
    J, T, d, fb = 0.223, 1e-3, 7.5, 10.0
    ob = DisturbanceObserver(J, fb, order, T)
    rng = np.random.default_rng(0)
    th, om = 0.0, 0.0
    h = T * 2 * math.pi * fb
    def step(m: int) -> float:   # Q's continuous step response at t = m*T (the ZOH filter is exact on a held step)
        return 1.0 - math.exp(-m * h) * sum((m * h) ** i / math.factorial(i) for i in range(order)) if m > 0 else 0.0

    for k in range(1500):
        d_hat = ob.update(th)
        # r[k] = d from k = 2 on (exact); the history starts at rest (theta[-1] = theta[-2] = theta[0], u[-1] = 0), so
        # r[0] = 0 and r[1] = u[0]/2 - J*(theta[1] - theta[0])/T^2 = d/2 (u[0] = 0): r is d/2 from k = 1 plus d/2
        # from k = 2, and the output after the step with r[k] is the step response after k - j + 1 samples
        want = 0.5 * d * (step(k) + step(k - 1))
        assert d_hat == pytest.approx(want, rel=1e-7, abs=1e-9), k
        u = float(rng.uniform(-20, 20)) if k else 0.0
        ob.applied(u)
        acc = (u - d) / J
        th, om = th + om * T + 0.5 * acc * T * T, om + acc * T
    assert d_hat == pytest.approx(d, rel=1e-9)


def test_dob_compensation_cancels_a_disturbance_with_the_right_sign() -> None:
    # the controller adds d_hat: a plant with a constant drag d holds its position as if d were absent
    sc = load_scenario("paper_simulation", ["controller.kind=dob", "controller.dob.inertia=total", "controller.kp=1000",
                                            "controller.kd=200", "controller.dob.bandwidth_hz=5"])
    ctrl = make_controller(sc)
    J, T, d = 10.77 + 0.01 + 6 * 1.42e-5 * 2500, 1e-3, 5.0   # the nominal total inertia
    th, om, m = 0.0, 0.0, Measurement()
    for _ in range(4000):
        m.theta_load = th
        m.theta_motor = 50.0 * th
        m.omega_load = om
        m.omega_motor = 50.0 * om
        m.theta_ref = 0.1
        u = ctrl.update(m)
        acc = (u - d) / J
        th, om = th + om * T + 0.5 * acc * T * T, om + acc * T
    assert ctrl.signals()["disturbance_hat"] == pytest.approx(d, rel=1e-4)
    assert th == pytest.approx(0.1, abs=1e-4)            # no static error (PD alone: 0.1 - d/Kp)


# -------------------------------------------------------------------------------------- backlash inverse

def test_dead_zone_inverse_is_the_inverse_of_the_dead_zone() -> None:
    K, j0, width = 1.0e4, 0.01, 2.0
    c = np.concatenate([np.linspace(-200, -20, 50), np.linspace(20, 200, 50)])
    p = laws.dead_zone_inverse(c, K, j0, width)
    # the load's torque from the dead zone of section II.C at the relative position p (delta_theta = -p):
    # -C(delta_theta) = C(p); away from C_d = 0 it is C_d up to the smoothing, K*j0*(1 - tanh(|C_d|/width))
    back = laws.dead_zone_torque(p, K, j0)
    np.testing.assert_allclose(back, c, rtol=0, atol=K * j0 * (1 - math.tanh(10.0)) + 1e-9)
    small = np.linspace(-3, 3, 61)
    ps = laws.dead_zone_inverse(small, K, j0, width)
    np.testing.assert_allclose(ps, small / K + j0 * np.tanh(small / width), rtol=1e-15)   # the definition
    assert np.all(np.diff(ps) > 0) and laws.dead_zone_inverse(0.0, K, j0, width) == 0.0   # continuous, monotone


def test_backlash_inverse_command_is_its_definition() -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=backlash_inverse", "controller.acceleration_feedforward=false"])
    ctrl = make_controller(sc)
    jr = 0.01 + 6 * 1.42e-5 * 2500
    wg = 2 * math.pi * 20.0
    kg, dg = jr * wg * wg, 2 * 0.7 * jr * wg
    m = Measurement()
    seen = set()
    for th_load, th_red, w_load, w_red, ref in ((0.0, 0.0, 0.0, 0.0, 0.5), (0.0, -0.012, 0.0, 0.2, 0.5),
                                                 (1.0, 1.011, 0.1, 0.1, 0.9), (0.2, 0.205, 0.0, -0.3, 0.1),
                                                 (0.0, 0.0095, 0.0, 0.0, 0.5), (0.0, 0.012, 0.0, 0.0, 0.5),
                                                 (0.0, -0.01, 0.0, 0.0, 20.0)):
        m.theta_load, m.theta_motor, m.omega_load, m.omega_motor, m.theta_ref = th_load, 50 * th_red, w_load, 50 * w_red, ref
        c_d = -10.0 * (th_load - ref) - 5.0 * w_load
        p_d = c_d / 1e4 + 0.01 * math.tanh(c_d / 1.0)
        push = kg * (p_d - (th_red - th_load))
        push = (push if push * c_d > 0 else 0.0) * abs(math.tanh(c_d / 1.0))
        want = min(max(c_d + push - dg * (w_red - w_load), -180.0), 180.0)     # clipped at the drive's 180 N*m
        assert ctrl.update(m) == pytest.approx(want, rel=1e-12, abs=1e-12)
        seen.add("clipped" if abs(want) == 180.0 else ("pushing" if push else "not pushing"))
    assert seen == {"clipped", "pushing", "not pushing"}


# ---------------------------------------------------------------------------------------------- bench

def _rms(sc_name: str, kind: str, extra: list[str]) -> dict:
    return run_scenario(load_scenario(sc_name, [f"controller.kind={kind}", *extra])).metrics


@pytest.mark.parametrize("kind", ["lugre", "friedland_park", "dob"])
def test_friction_compensators_beat_pd_on_the_bench(kind: str) -> None:
    # paper_experiment, 4 s: the friction dominates PD's error (the sources' claim: compensating it removes it)
    ov = ["sim.duration=4.0"]
    pd = _rms("paper_experiment", "pd", ov)
    m = _rms("paper_experiment", kind, ov)
    assert m["status"] == "ok" and m["rms_error"] < 0.5 * pd["rms_error"]
    assert m["u_total_variation"] < 1.5 * pd["u_total_variation"]      # not bought with a chattering command


def test_friedland_park_finds_the_plant_coulomb_level_on_the_bench() -> None:
    # a known Coulomb level (no Stribeck hump: stiction 0), the observer started from a wrong nominal one
    sc = load_scenario("paper_simulation", ["controller.kind=friedland_park", "plant.friction.stiction=0",
                                            "nominal.friction.coulomb=4.0", "reference.kind=ramp", "reference.slope=0.5",
                                            "sim.duration=6.0"])
    tr = run_scenario(sc).traces
    a_hat = tr["coulomb_hat"]
    assert a_hat[0] == 4.0
    assert a_hat[-1000:].mean() == pytest.approx(8.0, rel=0.03)


def test_backlash_inverse_removes_the_gear_rattle_pd_has_without_friction() -> None:
    # where the play alone limits PD (no friction: nothing damps the gear), the inverse is what the source claims
    ov = ["sim.duration=4.0", "plant.friction.coulomb=0", "plant.friction.stiction=0", "plant.friction.viscous=0"]
    pd = _rms("paper_experiment", "pd", ov)
    bi = _rms("paper_experiment", "backlash_inverse", ov)
    assert bi["rms_error"] < 0.05 * pd["rms_error"]
    assert bi["u_rms"] < 0.5 * pd["u_rms"]


@pytest.mark.slow   # every compensator run alone and in a batch; tests/test_sweep.py's bit-for-bit test is fast
def test_the_compensators_in_a_batch_give_the_metrics_of_run_alone_bit_for_bit() -> None:
    variants = [
        ("paper_experiment", ["controller.kind=lugre"]),
        ("paper_experiment", ["controller.kind=lugre", "controller.lugre.velocity=reducer", "controller.lugre.k=0.05"]),
        ("paper_experiment", ["controller.kind=friedland_park", "nominal.friction.coulomb=5.0"]),
        ("paper_simulation", ["controller.kind=friedland_park", "controller.friedland_park.mu=2.0"]),
        ("paper_experiment", ["controller.kind=dob"]),
        ("paper_experiment", ["controller.kind=dob", "controller.dob.order=3", "controller.dob.inertia=reducer"]),
        ("paper_experiment", ["controller.kind=backlash_inverse", "plant.backlash.half_width=0.02"]),
        ("paper_simulation", ["controller.kind=backlash_inverse"]),
    ]
    scs = [load_scenario(src, ov + ["sim.duration=1.5", "metrics.settle=0"]) for src, ov in variants]
    for sc, res in zip(scs, run_batch(scs)):
        alone = run_scenario(sc).metrics
        for k in DETERMINISTIC_METRICS:
            a, b = alone[k], res.metrics[k]
            assert a == b or (a != a and b != b), (sc.controller.kind, k, a, b)


@pytest.mark.parametrize("ov, key", [
    (["controller.kind=lugre", "controller.lugre.velocity=motor"], "controller.lugre.velocity"),
    (["controller.kind=dob", "controller.dob.order=1"], "controller.dob.order"),
    (["controller.kind=friedland_park", "controller.friedland_park.mu=0.5"], "controller.friedland_park.mu"),
    (["controller.kind=lugre", "controller.dob.bandwidth_hz=5"], "controller.dob.bandwidth_hz"),      # another kind's key
    (["controller.kind=pd", "controller.backlash_inverse.torque_width=2"], "controller.backlash_inverse.torque_width"),
    (["controller.kind=lugre", "nominal.friction.coulomb=0"], "nominal.friction.coulomb"),
])
def test_bad_compensator_keys_are_refused_in_one_line_naming_the_key(ov: list[str], key: str) -> None:
    from actuator_bench.errors import ScenarioError

    with pytest.raises(ScenarioError) as ei:
        load_scenario("paper_simulation", ov)
    assert ei.value.key == key and "\n" not in str(ei.value)


def test_the_lugre_nominal_keys_default_from_a_plant_that_has_them() -> None:
    # a plant friction section with LuGre keys (plant.friction.model: lugre, when the plant has it) sets the
    # nominal beliefs; the Tustin plant has none, and the nominal keeps its own defaults
    from actuator_bench.config import scenario as S

    sc = load_scenario("paper_simulation")
    assert (sc.nominal.friction.bristle_stiffness, sc.nominal.friction.bristle_damping,
            sc.nominal.friction.stribeck_velocity) == (1.0e5, 300.0, 0.1)
    raw = {"plant": {"friction": {"coulomb": 6.0}}}
    S._fill_nominal(raw)
    assert "bristle_stiffness" not in raw["nominal"]["friction"] and raw["nominal"]["friction"]["coulomb"] == 6.0
    sc2 = load_scenario("paper_simulation", ["nominal.friction.bristle_stiffness=2e4"])
    assert sc2.nominal.friction.bristle_stiffness == 2e4
