"""The observers against the paper's own claims (eq 18, 22, 33/40) and the measurement-only rule."""

from __future__ import annotations

import numpy as np
import pytest

from actuator_bench.control import laws
from actuator_bench.control.observers import DeadZoneObserver, FrictionObserver, TransmittedTorqueObserver, measured_delta_theta

# paper_simulation values
COULOMB, STICTION, VISCOUS, SIGMA0, RATE = 8.0, 1.5, 16.0, 1.0e4, 10.0
DT = 1e-3


@pytest.mark.parametrize("sign_v", [1.0, -1.0])
def test_mu_hat_follows_closed_form_of_eq18_when_e_is_zero(sign_v: float) -> None:
    fo = FrictionObserver(COULOMB, STICTION, VISCOUS, SIGMA0, RATE, rho=500.0)
    a = fo.a
    n = 2000
    got = np.array([fo.update(sign_v, 0.0, 0.0, DT) and fo.mu_hat for _ in range(n)])
    t = np.arange(n) * DT          # the first update is the reset: t = 0
    want = laws.mu_hat_closed_form(t, sign_v, RATE, a, COULOMB + STICTION, COULOMB)
    # the update integrates eq (19) exactly for a held input: agreement to rounding (~1e-13 relative)
    np.testing.assert_allclose(got, want, rtol=1e-10)
    # and F_hat at rest is the breakaway (b = 2a/pi), then tends to the Coulomb level
    fo2 = FrictionObserver(COULOMB, STICTION, VISCOUS, SIGMA0, RATE)
    assert fo2.update(sign_v, 0.0, 0.0, DT) == pytest.approx(sign_v * (COULOMB + STICTION), rel=1e-12)


def test_mu_hat_reset_on_sign_change_and_correction_direction() -> None:
    fo = FrictionObserver(COULOMB, STICTION, VISCOUS, SIGMA0, RATE, rho=100.0)
    for _ in range(100):
        fo.update(1.0, 0.0, 0.0, DT)
    assert fo.update(-1.0, 0.0, 0.0, DT) == pytest.approx(-(COULOMB + STICTION), rel=1e-12)
    # a lagging load (e < 0 while moving forward) must raise F_hat (eq 46 sign, Lyapunov-consistent)
    fa, fb = (FrictionObserver(COULOMB, STICTION, VISCOUS, SIGMA0, RATE, rho=100.0) for _ in range(2))
    for _ in range(200):
        x = fa.update(1.0, 0.0, -0.1, DT)
        y = fb.update(1.0, 0.0, 0.0, DT)
    # steady extra torque of the leaky integral: rho*|e|/rate*(1 - e^-0.2*... ) ~ 1 N*m after 0.2 s; > 0.5 is ample
    assert x - y > 0.5


def test_w_tilde_decays_as_first_order_eq33_for_prescribed_direct_motion() -> None:
    K, j, gamma = 1.0e4, 0.01, 20.0
    tt = TransmittedTorqueObserver(K, gamma)
    rate = 0.5                       # |dtheta_dot| [rad/s], dtheta(t) = 1e-3 + rate*t > 0, growing: direct
    t = np.arange(0, 0.2, DT)
    dth = 1e-3 + rate * t
    w = -K * j * np.sign(dth)        # eq (24)
    w_tilde = np.array([w_i - tt.update(d, rate, j, DT) for w_i, d in zip(w, dth)])
    assert tt.mode == 1
    want = w_tilde[0] * np.exp(-gamma * rate * t)   # solution of eq (33)
    # eq (33) is exact for eq (24)-(25) away from dtheta = 0: rounding-level agreement
    np.testing.assert_allclose(w_tilde, want, rtol=1e-9)


def test_reverse_motion_mode_uses_eq34_and_keeps_mode_on_zero_rate() -> None:
    K, j, gamma = 1.0e4, 0.01, 20.0
    tt = TransmittedTorqueObserver(K, gamma)
    w_rev = tt.update(0.005, -0.3, j, DT)
    assert tt.mode == -1
    assert w_rev == pytest.approx(laws.w_hat_reverse(0.005, K, j, gamma), rel=1e-12)
    assert tt.update(0.005, 0.0, j, DT) == pytest.approx(w_rev, rel=1e-12)   # rate 0: mode kept


def test_j_hat_settles_for_constant_excitation() -> None:
    dz = DeadZoneObserver(VISCOUS, 1.0, 10.77, 50.0, j_init=0.0)
    js = [dz.update_gap(0.012, DT) for _ in range(30000)]
    # damping c/2 = 0.74 1/s: after 30 s the envelope is e^-22 of 0.012; 1e-9 rad is generous
    assert abs(js[-1] - 0.012) < 1e-9
    assert abs(js[-1] - js[-1000]) < 1e-9
    # eq (21)-(22) without correction (e = 0): j_hat settles on j0 + j_dot0/c (closed form)
    dz2 = DeadZoneObserver(VISCOUS, 1.0, 10.77, 50.0, j_init=0.01, j_dot_init=0.003)
    for _ in range(20000):
        j = dz2.update(0.0, DT)
    c = laws.dead_zone_decay(VISCOUS, 1.0, 10.77)
    assert j == pytest.approx(laws.dead_zone_closed_form(20.0, 0.01, 0.003, c), rel=1e-9)


def test_measured_delta_theta_uses_encoders_only() -> None:
    dth, dom = measured_delta_theta(0.5, 24.0, 0.2, 11.0, 50.0)
    assert dth == pytest.approx(0.02) and dom == pytest.approx(-0.02)


def test_observers_module_imports_no_mujoco() -> None:
    import ast
    import inspect

    import actuator_bench.control.observers as ob
    import actuator_bench.judge.analysis as an
    from actuator_bench.judge.analysis import describing, eq47, loops, model, report
    for mod in (ob, an, model, loops, describing, report, eq47, laws):
        tree = ast.parse(inspect.getsource(mod))
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
                 for a in n.names} | {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert "mujoco" not in names, mod.__name__


def test_friction_observer_update_is_the_exact_solution_of_eq19_with_eq46_rhs() -> None:
    # laws.mu_hat_rhs is the right-hand side; integrating it over one held period (scipy, tight
    # tolerances) must give the observer's closed-form zero-order-hold step
    from scipy.integrate import solve_ivp

    from actuator_bench.control import laws
    from actuator_bench.control.observers import FrictionObserver

    fo = FrictionObserver(8.0, 1.5, 16.0, 1e4, 10.0, rho=1000.0, keep_correction=True)
    dt, e = 1e-3, 0.003
    fo.update(1.0, 0.2, e, dt)             # start the motion (a reset to breakaway/a^3)
    mu0 = fo.mu_hat
    fo.update(1.0, 0.2, e, dt)
    sol = solve_ivp(lambda t, y: [laws.mu_hat_rhs(y[0], 1.0, e, fo.rate, fo.a, fo.coulomb, fo.rho_mu)],
                    (0.0, dt), [mu0], rtol=1e-12, atol=1e-3)
    assert fo.mu_hat == pytest.approx(sol.y[0, -1], rel=1e-9)
    # and its F_hat is eq (20) of that mu_hat (laws.friction_hat), at the velocity given
    assert fo.update(1.0, 0.37, e, dt) == pytest.approx(laws.friction_hat(fo.mu_hat, 0.37, fo.a, fo.b, fo.viscous),
                                                        rel=1e-14)


def test_dead_zone_observer_update_is_the_exact_solution_of_eq22_rhs() -> None:
    from scipy.integrate import solve_ivp

    from actuator_bench.control import laws
    from actuator_bench.control.observers import DeadZoneObserver

    dz = DeadZoneObserver(viscous=16.0, theta0=1.0, inertia=10.77, k=50.0, j_init=0.01, j_dot_init=0.002)
    decay = laws.dead_zone_decay(16.0, 1.0, 10.77)
    dt, x = 5e-3, 0.004
    j0, jd0 = dz.j, dz.j_dot
    dz.update(x, dt)
    sol = solve_ivp(lambda t, y: list(laws.dead_zone_rhs(y[1], x, decay, 50.0)), (0.0, dt), [j0, jd0],
                    rtol=1e-12, atol=1e-15)
    assert (dz.j, dz.j_dot) == (pytest.approx(sol.y[0, -1], rel=1e-9), pytest.approx(sol.y[1, -1], rel=1e-9))
