"""analysis: closed forms against python-control, describing functions against numerical Fourier
coefficients, margins of a known loop, the kind analysed, the verdict's logic, and a few predictions
checked against the simulation (CLI)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import control
import numpy as np
import pytest

from actuator_bench.config.context import context_of, make_controller
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.kinds.pid import pid_gains
from actuator_bench.control.registry import CONTROLLER_KINDS, EXPERIMENT_KINDS
from actuator_bench.control.sensors import Measurement
from actuator_bench.judge.analysis import (
    TwoMass,
    analyze,
    analyze_model,
    biased_dead_zone_df,
    closed_loop_matrices,
    coulomb_df,
    dead_zone_df,
    eq47_analysis,
    jsonable,
    limit_cycles,
    linear_controller,
    loop_margins,
    loop_summary,
    loop_transfer,
    measured_oscillation,
    mechanics,
    saturation_df,
    spr_obstruction,
    summary_lines,
    two_mass_of,
)

warnings.simplefilter("ignore", UserWarning)


def cli(*args):
    return subprocess.run([sys.executable, "-m", "actuator_bench", *args], capture_output=True, text=True, timeout=300)


# ---------------------------------------------------------------------------------------------------- closed forms


def test_two_mass_poles_are_the_closed_forms() -> None:
    m = TwoMass(j1=0.223, j2=10.77, stiffness=1e4, damping=0.0, viscous=0.0, half_width=0.01, torque_limit=180,
                coulomb=8.0, breakaway=9.5)
    p = np.sort_complex(np.asarray(mechanics(m, "contact").poles()))
    # undamped: a double pole at 0 (rigid motion) and +-j sqrt(K (1/J1 + 1/J2))
    w = math.sqrt(1e4 * (1 / 0.223 + 1 / 10.77))
    assert np.sum(np.abs(p) < 1e-6) == 2
    osc = p[np.abs(p) > 1e-6]
    np.testing.assert_allclose(np.sort(osc.imag), [-w, w], rtol=1e-9)
    np.testing.assert_allclose(osc.real, 0.0, atol=1e-9 * w)
    assert m.resonance == pytest.approx(w, rel=1e-12)
    # the zeros of u -> theta1 (reducer) are the locked-load frequency sqrt(K/J2)
    z = np.asarray(control.ss2tf(mechanics(m, "contact")[2, 0]).zeros())
    z = z[np.abs(z.imag) > 1.0]    # (real zeros near 0: the free-motion pole of the undamped model, cancelled)
    np.testing.assert_allclose(np.sort(np.abs(z.imag)), [math.sqrt(1e4 / 10.77)] * 2, rtol=1e-7)


def test_rigid_mode_with_viscous_friction_decays_at_alpha2_over_J() -> None:
    m = TwoMass(0.2, 10.0, 1e4, 0.0, 16.0, 0.01, 180, 8.0, 9.5)
    p = np.asarray(mechanics(m, "rigid").poles())
    np.testing.assert_allclose(np.sort(p.real), [-16.0 / 10.2, 0.0], atol=1e-12)


def test_scenario_two_mass_reflects_the_rotors() -> None:
    sc = load_scenario("paper_simulation")
    m = two_mass_of(sc)
    assert m.j1 == pytest.approx(0.01 + 6 * 1.42e-5 * 50 ** 2)
    assert m.j2 == 10.77 and m.viscous == 16.0 and m.stiffness == 1e4
    n = two_mass_of(load_scenario("paper_simulation", ["nominal.load_inertia=20"]), "nominal")
    assert n.j2 == 20.0 and two_mass_of(load_scenario("paper_simulation", ["nominal.load_inertia=20"])).j2 == 10.77


# ---------------------------------------------------------------------------------------------------- describing functions


def _fundamental(y: np.ndarray, th: np.ndarray, A: float) -> complex:
    return complex(2 * np.mean(y * np.sin(th)) / A, 2 * np.mean(y * np.cos(th)) / A)


@pytest.mark.parametrize("A", [1.05, 1.5, 3.0, 20.0])
def test_dead_zone_df_is_the_fundamental_of_a_simulated_sine(A: float) -> None:
    th = np.linspace(0, 2 * np.pi, 200_000, endpoint=False)
    x = A * np.sin(th)
    y = 3.0 * np.sign(x) * np.maximum(np.abs(x) - 1.0, 0.0)     # K = 3, j0 = 1
    n = _fundamental(y, th, A)
    # 2e5 phases: the rectangle rule on a smooth periodic integrand is far below 1e-6
    assert abs(n.imag) < 1e-9 and n.real == pytest.approx(dead_zone_df(A, 1.0, 3.0), abs=1e-6)
    assert dead_zone_df(0.9, 1.0, 3.0) == 0.0


def test_saturation_and_coulomb_df_against_fourier() -> None:
    th = np.linspace(0, 2 * np.pi, 200_000, endpoint=False)
    x = 2.5 * np.sin(th)
    assert _fundamental(np.clip(x, -1, 1), th, 2.5).real == pytest.approx(saturation_df(2.5, 1.0), abs=1e-6)
    # Coulomb friction on v = v0 + V sin: fundamental in phase with v, per unit V
    for v0 in (0.0, 0.6):
        v = v0 + 2.0 * np.sin(th)
        assert _fundamental(8.0 * np.sign(v), th, 2.0).real == pytest.approx(coulomb_df(2.0, 8.0, v0), rel=1e-4)
    assert coulomb_df(1.0, 8.0, 2.0) == 0.0


def test_biased_dead_zone_df_holds_the_bias_and_reduces_to_the_closed_form() -> None:
    n, b = biased_dead_zone_df(5.0, 0.02, 0.01, 1e4)
    th = np.linspace(0, 2 * np.pi, 100_000, endpoint=False)
    x = b + 0.02 * np.sin(th)
    y = 1e4 * np.sign(x) * np.maximum(np.abs(x) - 0.01, 0.0)
    # 512 phases on an integrand with kinks at the flanks: quadrature error O(512^-2), a few 1e-5
    assert np.mean(y) == pytest.approx(5.0, rel=1e-4)
    assert n == pytest.approx(_fundamental(y, th, 0.02).real, rel=1e-4)
    assert biased_dead_zone_df(0.0, 0.02, 0.01, 1e4)[0] == pytest.approx(dead_zone_df(0.02, 0.01, 1e4), rel=1e-5)


def test_relay_limit_cycle_of_a_third_order_loop_matches_the_textbook() -> None:
    # saturation (N = 1 below L) around k/(s (s+1)(s+2)) with k = 12 > 6: 1 + N G = 0 at w = sqrt(2), N = 6/12
    # here as the drive's torque limit of a rigid load with no spring in the way: checked through the two-mass
    # harmonic balance's saturation factor in a plain control loop instead (independent closed form)
    G = control.tf([12.0], [1.0, 3.0, 2.0, 0.0])
    w = math.sqrt(2.0)
    g = complex(G(1j * w))
    assert g.imag == pytest.approx(0.0, abs=1e-12) and -1.0 / g.real == pytest.approx(0.5)
    # the amplitude B at which the saturation's DF is 0.5: 1 - n(L/B) = 0.5
    from scipy.optimize import brentq
    B = brentq(lambda b: saturation_df(b, 1.0) - 0.5, 1.0001, 100.0)
    assert 2.4 < B < 2.6 and saturation_df(B, 1.0) == pytest.approx(0.5)


# ---------------------------------------------------------------------------------------------------- margins


def test_margins_of_a_known_loop() -> None:
    # L = 2/(s (s+1)) sampled fast: |L| = 1 at w^4 + w^2 - 4 = 0, PM = 180 - 90 - atan(w); GM infinite
    T = 1e-4
    L = control.c2d(control.tf([2.0], [1.0, 1.0, 0.0]), T, method="zoh")
    out = loop_summary(L)
    wc = math.sqrt((-1 + math.sqrt(17)) / 2)
    pm = 90 - math.degrees(math.atan(wc))
    assert out["stable"]
    assert out["crossover_hz"] == pytest.approx(wc / (2 * math.pi), rel=1e-3)
    # the ZOH's half-period lag at wc: wc*T/2 rad, below 0.01 deg here
    assert out["phase_margin_deg"] == pytest.approx(pm, abs=0.02)
    # a pure gain of 3 on 1/(s+1)^3 has GM 8/3 at w = sqrt(3) (continuous: (1 + jw)^3 real at w = sqrt 3)
    L3 = control.c2d(control.tf([3.0], [1.0, 3.0, 3.0, 1.0]), T, method="zoh")
    out3 = loop_summary(L3)
    assert out3["gain_margin_db"] == pytest.approx(20 * math.log10(8 / 3), abs=0.01)
    assert out3["phase_crossover_hz"] == pytest.approx(math.sqrt(3) / (2 * math.pi), rel=1e-3)


# ------------------------------------------------- margins python-control cannot give: null, with a reason


def _independent_loop_response(m: TwoMass, ctrl, mode: str):
    """w [rad/s] -> L(e^{jwT}) without python-control's transfer functions: the drive train's equations
    (analysis module docstring) as a state space, its exact ZOH step from the matrix exponential of
    [[A, B], [0, 0]] (Van Loan), C (zI - Ad)^-1 Bd solved at every frequency, times the controller's
    C(z) = num(z)/den(z) from its coefficients (checked against the controller object elsewhere)."""
    from scipy.linalg import expm

    if mode == "rigid":
        j = m.j1 + m.j2
        A = np.array([[0.0, 1.0], [0.0, -m.viscous / j]])
        B, C = np.array([0.0, 1.0 / j]), np.array([1.0, 0.0])
    else:
        k, d, j1, j2 = m.stiffness, m.damping, m.j1, m.j2
        A = np.array([[0.0, 1.0, 0.0, 0.0], [-k / j1, -(m.viscous + d) / j1, k / j1, d / j1],
                      [0.0, 0.0, 0.0, 1.0], [k / j2, d / j2, -k / j2, -d / j2]])
        B, C = np.array([0.0, 1.0 / j1, 0.0, 0.0]), np.array([0.0, 0.0, 1.0, 0.0])
    T = ctrl.tf.dt
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B
    E = expm(M * T)
    Ad, Bd = E[:n, :n], E[:n, n]
    num, den = (np.asarray(c[0][0], dtype=float) for c in (ctrl.tf.num, ctrl.tf.den))

    def response(w: np.ndarray) -> np.ndarray:
        z = np.exp(1j * np.asarray(w, dtype=float) * T)
        x = np.linalg.solve(z[:, None, None] * np.eye(n)[None] - Ad[None], np.broadcast_to(Bd, (z.size, n))[..., None])
        return (x[:, :, 0] @ C) * np.polyval(num, z) / np.polyval(den, z)

    return response


def _independent_margins(m: TwoMass, ctrl, mode: str) -> dict:
    """Gain crossovers (|L| = 1) and phase crossovers (Im L = 0 with Re L < 0, not through a pole) on a
    dense log grid from 1e-5 Hz to the Nyquist frequency, refined by brentq; python-control's choice
    among several: the smallest |PM|, the GM closest to 0 dB."""
    from scipy.optimize import brentq

    T = ctrl.tf.dt
    response = _independent_loop_response(m, ctrl, mode)
    f = lambda x: complex(response(np.array([x]))[0])  # noqa: E731
    w = np.geomspace(2 * math.pi * 1e-5, math.pi / T * (1 - 1e-9), 20000)
    L = response(w)
    g = np.abs(L) - 1.0
    wc = [brentq(lambda x: abs(f(x)) - 1.0, w[i], w[i + 1], xtol=1e-13, rtol=1e-12)
          for i in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]]
    pm = [float(np.remainder(np.angle(f(x), deg=True), 360.0) - 180.0) for x in wc]
    w180 = []
    for i in np.nonzero(np.sign(L.imag[:-1]) * np.sign(L.imag[1:]) < 0)[0]:
        x = brentq(lambda x: f(x).imag, w[i], w[i + 1], xtol=1e-13, rtol=1e-12)
        r = f(x)
        if r.real < 0 and abs(r.imag) <= 1e-6 * abs(r):     # a zero of Im L, not its sign change through a pole
            w180.append(x)
    gm = [1.0 / abs(f(x)) for x in w180]
    out: dict = {"max_abs": float(np.abs(L).max()), "min_abs": float(np.abs(L).min()),
                 "phase_margin_deg": None, "crossover_hz": None, "gain_margin_db": None, "phase_crossover_hz": None}
    if wc:
        i = int(np.argmin(np.abs(pm)))
        out["phase_margin_deg"], out["crossover_hz"] = pm[i], wc[i] / (2 * math.pi)
    if gm:
        i = int(np.argmin(np.abs(np.log(gm))))
        out["gain_margin_db"], out["phase_crossover_hz"] = 20 * math.log10(gm[i]), w180[i] / (2 * math.pi)
    return out


def _check_against_independent(summary: dict, m: TwoMass, ctrl, mode: str, where: str) -> None:
    """Every margin is a value or null with a reason; a value agrees with the independent computation,
    and a null says 'infinite' / 'no gain crossover' only where that computation finds no crossing."""
    from actuator_bench.judge.analysis import MARGIN_KEYS

    why = summary["null_reasons"]
    for k in MARGIN_KEYS:
        assert (summary[k] is None) == (k in why), (where, k, summary[k], why)
        assert k not in why or (isinstance(why[k], str) and why[k].split(":")[0] in
                                ("infinite", "no gain crossover", "not computed")), (where, k, why.get(k))
    ind = _independent_margins(m, ctrl, mode)
    for value, freq in (("phase_margin_deg", "crossover_hz"), ("gain_margin_db", "phase_crossover_hz")):
        if summary[value] is not None:
            assert ind[value] is not None, (where, value, summary[value])
            assert summary[value] == pytest.approx(ind[value], abs=0.05), (where, value)
            assert summary[freq] == pytest.approx(ind[freq], rel=1e-3), (where, freq)
        elif not why[value].startswith("not computed"):     # "no crossing": the independent grid finds none
            assert ind[value] is None, (where, value, why[value], ind[value])


NO_VISCOUS = ["nominal.friction.viscous=0"]


@pytest.mark.parametrize("kind", [k if k in ("pd", "pid", "paper") else pytest.param(k, marks=pytest.mark.slow)
                                  for k in CONTROLLER_KINDS if k not in EXPERIMENT_KINDS])   # ~1 s each
def test_margins_without_viscous_friction_are_values_that_check_or_null_with_a_reason(kind: str) -> None:
    # the nominal rigid loop is then a double integrator (poles at z = 1), the contact loop has an undamped
    # mode (no contact damping in the nominal model): python-control's stability_margins raised on the first
    # ("Invalid inputs", from its frequency-response fallback) and gave a gain margin at the second's
    # resonance that L does not have; both go through loop_summary, the one place margins are computed
    sc = load_scenario("paper_simulation", [f"controller.kind={kind}", *NO_VISCOUS])
    ctx = context_of(sc)
    lm = loop_margins(ctx, sc.sensors)              # compare's loop (nominal model), as analyze's nominal block
    ctrl = linear_controller(ctx, sc.sensors)
    m = two_mass_of(sc, "nominal")
    assert m.viscous == 0.0 and m.damping == 0.0
    for mode in ("rigid", "contact"):
        _check_against_independent(lm[mode], m, ctrl, mode, f"{kind}/{mode}")
        assert lm[mode] == loop_summary(loop_transfer(m, ctrl, mode))   # the same numbers analyze reports
    json.dumps(jsonable(lm), allow_nan=False)          # strict JSON: nulls, never NaN


def test_a_loop_with_no_gain_crossover_says_so_and_its_gain_margin_still_checks() -> None:
    # kp = 0: velocity feedback only; V(z) cancels the position integrator, |L| <= kd/alpha2 = 5/16 < 1
    sc = load_scenario("paper_simulation", ["controller.kp=0"])
    ctrl = linear_controller(context_of(sc), sc.sensors)
    m = two_mass_of(sc, "plant")
    assert ctrl.gains["kd"] / m.viscous < 1.0
    for mode in ("rigid", "contact"):
        s = loop_summary(loop_transfer(m, ctrl, mode))
        _check_against_independent(s, m, ctrl, mode, mode)
        assert s["phase_margin_deg"] is None and s["null_reasons"]["phase_margin_deg"].startswith("no gain crossover")
        assert _independent_margins(m, ctrl, mode)["max_abs"] < 1.0
        assert s["gain_margin_db"] is not None      # its phase still crosses -180 deg (the ZOH lag near Nyquist)
    # no loop at all (L = 0) and a first-order lag of DC gain 1/2: no crossover, an infinite gain margin
    T = 1e-3
    for L in (control.tf([0.0], [1.0], T), control.tf([0.05], [1.0, -0.9], T)):
        s = loop_summary(L)
        assert s["stable"] and s["phase_margin_deg"] is None and s["crossover_hz"] is None
        assert s["null_reasons"]["phase_margin_deg"].startswith("no gain crossover: |L| < 1")
        assert s["gain_margin_db"] is None and s["null_reasons"]["gain_margin_db"].startswith("infinite")


def test_analyze_without_viscous_friction_stands_and_says_which_margins_are_not_computed() -> None:
    for kind in ("pd", "pd_equiv"):
        res = analyze(load_scenario("paper_simulation", [f"controller.kind={kind}", *NO_VISCOUS]))
        doc = json.loads(json.dumps(jsonable(res), allow_nan=False))
        for block in ("plant", "nominal"):
            mg = doc[block]["margins"]
            assert {"gain_margin_db", "phase_margin_deg", "crossover_hz", "null_reasons"} <= set(mg)
            assert set(mg["null_reasons"]) == {k for k in ("gain_margin_db", "phase_margin_deg", "crossover_hz")
                                               if mg[k] is None}
            assert isinstance(doc[block]["stable"], bool) and len(doc[block]["checks"]) == 4
        # the nominal rigid loop: a double integrator, two poles at z = 1 reported with it
        assert doc["nominal"]["rigid"]["unit_circle_poles_hz"] == [0.0, 0.0]
        # the plant (viscous friction 16 N*m*s/rad) keeps its margins
        assert doc["plant"]["margins"]["null_reasons"] == {} and doc["plant"]["margins"]["gain_margin_db"] > 0
        text = "\n".join(summary_lines(res))
        gm_nominal = text.splitlines()[2]
        assert gm_nominal.startswith("  nominal") and "GM n/a" in gm_nominal, text
        assert "n/a: not computed" in text


# ---------------------------------------------------------------------------------------------------- the kind analysed


def test_pid_is_analysed_with_its_own_gains() -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=pid", "controller.pid.bandwidth_hz=3.2"])
    res = analyze(sc)
    kp, ki, kd = pid_gains(context_of(sc).total_inertia, 2 * math.pi * 3.2)
    assert res["kind"] == "pid"
    assert res["gains"] == pytest.approx({"kp": kp, "ki": ki, "kd": kd})


PID32 = ["controller.kind=pid", "controller.pid.bandwidth_hz=3.2"]


@pytest.mark.parametrize("sets", [["controller.kind=pd"], PID32, ["controller.kind=paper_smooth"],
                                  ["controller.kind=pd_equiv"], ["controller.kind=paper", "controller.use_w_hat=false",
                                                                  "controller.use_friction_hat=false"],
                                  ["controller.kind=pid", "controller.pid.bandwidth_hz=3.2", "sensors.velocity_filter_hz=50"]])
def test_linear_controller_reproduces_the_controller_it_models(sets: list[str]) -> None:
    """The small-signal response of the real controller object to a load-angle sequence equals the
    transfer function's (reference at rest; signals far below every deadband and limit)."""
    sc = load_scenario("paper_simulation", sets)
    ctx = context_of(sc)
    lc = linear_controller(ctx, sc.sensors)
    ctrl = make_controller(ctx)
    from actuator_bench.control.sensors import SensorBank
    bank = SensorBank(sc.sensors, ctx.control_period, 0)
    bank.draw(400)
    rng = np.random.default_rng(1)
    y = 1e-6 * np.cumsum(rng.standard_normal(400)) * 1e-3     # |v| << velocity_deadband (0.02 rad/s)
    y[0] = 0.0       # the sensors report v = 0 on their first sample, as a transfer function from rest does
    u = []
    for k, yk in enumerate(y):
        m: Measurement = bank.sample(k, k * ctx.control_period, float(yk), 0.0)   # sample k of the drawn block
        m.theta_ref = m.omega_ref = m.alpha_ref = 0.0
        u.append(ctrl.update(m))
    resp = control.forced_response(-lc.tf, T=np.arange(400) * ctx.control_period, U=y)
    np.testing.assert_allclose(np.asarray(u), resp.outputs, rtol=1e-7, atol=1e-12 * max(1.0, np.abs(u).max()))


def test_literal_paper_is_never_stable_and_says_why() -> None:
    res = analyze(load_scenario("paper_simulation", ["controller.kind=paper", "controller.observer.rho=300"]))
    assert res["plant"]["contact"]["stable"]            # its linear loop at rho = 300 is stable ...
    assert not res["stable"]                            # ... but the resets are not in it: conservative
    assert any("resets" in c["detail"] for c in res["plant"]["checks"] if not c["ok"])


def test_stable_is_false_whenever_a_check_fails() -> None:
    m = two_mass_of(load_scenario("paper_simulation"))
    sc = load_scenario("paper_simulation", ["controller.kind=pid", "controller.pid.bandwidth_hz=3.2"])
    out = analyze_model(m, linear_controller(context_of(sc), sc.sensors), [(0.942, 3.19)])
    assert out["limit_cycle"]["predicted"] and not out["stable"]
    assert all(c["ok"] for c in out["checks"]) == out["stable"]
    sc = load_scenario("paper_simulation", ["controller.kind=paper_smooth", "plant.friction.viscous=2"])
    res = analyze(sc)
    assert not res["plant"]["rigid"]["stable"] and not res["stable"]
    assert res["nominal"]["stable"]                     # the designer's model (viscous 16) is stable


def test_correction_bound_of_the_sampled_loop_matches_routh() -> None:
    """paper_smooth's rigid loop with eq (46): the sampled loop is stable just below the continuous Routh
    bound (Kd' = Kd + alpha2, r = 10) and unstable just above it (1 ms sampling moves it < 1 %)."""
    def rigid_stable(rho: float, visc: float) -> bool:
        sc = load_scenario("paper_simulation", ["controller.kind=paper_smooth", f"controller.observer.rho={rho}",
                                                f"plant.friction.viscous={visc}"])
        lc = linear_controller(context_of(sc), sc.sensors)
        from actuator_bench.judge.analysis import loop_transfer
        return loop_summary(loop_transfer(two_mass_of(sc), lc, "rigid"))["stable"]
    J, kd, kp, r, a2 = 10.77 + 0.223, 5.0, 10.0, 10.0, 2.0
    rho_max = (kd + a2 + J * r) * (kp + (kd + a2) * r) / J - kp * r
    assert rigid_stable(0.99 * rho_max, a2) and not rigid_stable(1.01 * rho_max, a2)


# ---------------------------------------------------------------------------------------------------- eq (47) and (49) -> (50)


def test_eq47_eigenvalues_match_hand_calculation_for_paper_gains() -> None:
    out = eq47_analysis(load_scenario("paper_simulation", ["controller.kind=paper_smooth"]), (0.5, 0.5), n=1)
    re = -5.0 / 21.54
    im = math.sqrt(4 * 10.77 * 10.0 - 25.0) / 21.54
    c = 16.0 * 1.0 / 10.77
    want = sorted([(re, im), (re, -im), (-c, 0.0), (-20.0 * 0.5, 0.0)])
    np.testing.assert_allclose(np.array(sorted(tuple(p) for p in out["eigenvalues"])), np.array(want), atol=1e-9)
    A, P, M = np.array(out["A"]), np.array(out["lyapunov_P"]), np.array(out["M"])
    assert np.abs(A.T @ P + P @ A + M).max() < 1e-9 * np.abs(P).max()


def test_first_row_holds_kd_and_second_row_is_e_dot() -> None:
    A, _ = closed_loop_matrices(10.0, 5.0, 10.77, 1.0, 1.0, 20.0, 0.1, 5e-4, 8e-4)
    assert A[0, 0] == pytest.approx(-5.0 / 10.77) and A[0, 1] == pytest.approx(-10.0 / 10.77)
    assert A[1].tolist() == [1.0, 0.0, 0.0, 0.0]


def test_step_49_50_is_infeasible_for_the_papers_A_B_C() -> None:
    A, B = closed_loop_matrices(10.0, 5.0, 10.77, 50.0, 1.49, 20.0, 0.1, 5.1e-4, 8e-4)
    C = np.array([[0.0, 1.0, 0.0, 0.0]])
    out = spr_obstruction(A, B, C)
    assert out["P11_forced"] == 0.0 and out["relative_degree"] == 2 and out["min_real_part"] < 0
    # independent: any symmetric P with P B = C^T has P[0, 0] = C[0, 0]/b1 = 0, so e1^T P e1 = 0: P is not > 0.
    # Search: least-squares P with A^T P + P A = -I (unique); its P B is not proportional to C^T
    from scipy.linalg import solve_continuous_lyapunov
    P = solve_continuous_lyapunov(A.T, -np.eye(4))
    PB = (P @ B).ravel()
    assert abs(PB[0]) > 1e-3 * np.abs(PB).max()     # the Lyapunov P of eq (48) has P11 > 0: P B is not C^T


# ---------------------------------------------------------------------------------------------------- prediction vs simulation


def test_measured_oscillation_counts_flank_reversals_and_frequency() -> None:
    T = 1e-3
    t = np.arange(20000) * T
    d = 0.015 * np.sin(2 * np.pi * 8.0 * t)
    mo = measured_oscillation({"time": t, "delta_theta": d, "alpha_ref": np.zeros_like(t)}, 0.01, T)
    assert mo["frequency_hz"] == pytest.approx(8.0, abs=0.1)
    assert mo["reversal_rate"] == pytest.approx(16.0, rel=0.01)
    assert mo["amplitude_rad"] == pytest.approx(0.015, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("sets, cycle", [(PID32 + ["reference.kind=step", "sim.duration=6"], True),
                                         (["controller.kind=pid", "controller.pid.bandwidth_hz=2", "sim.duration=6"], False),
                                         (PID32 + ["plant.friction.viscous=2", "sim.duration=3"], True)])
def test_prediction_agrees_with_the_run(tmp_path, sets: list[str], cycle: bool) -> None:
    args = [a for s in sets for a in ("--set", s)]
    r = cli("analyze", "paper_simulation", "--json", *args)
    assert r.returncode == 0, r.stderr
    pred = json.loads(r.stdout)
    assert pred["stable"] is (not cycle)
    r = cli("run", "paper_simulation", "--out", str(tmp_path), *args)
    assert r.returncode == 0, r.stderr
    sc = load_scenario("paper_simulation", sets)
    with np.load(tmp_path / "traces.npz") as z:
        tr = {k: z[k] for k in ("time", "delta_theta", "alpha_ref")}
    mo = measured_oscillation(tr, 0.01, 1e-3, settle=1.0)
    assert (mo["reversal_rate"] > sc.metrics.max_contact_reversal_rate) is cycle
    lc = pred["plant"]["limit_cycle"]
    if lc["predicted"]:
        # the describing function's frequency within 25 % of the run's (friction at rest lowers it: docs/analysis.md)
        assert abs(math.log(lc["frequency_hz"] / mo["frequency_hz"])) < math.log(1.25)
        assert abs(math.log(lc["amplitude_rad"] / mo["amplitude_rad"])) < math.log(1.25)


@pytest.mark.slow
def test_analyze_text_never_says_stable_true_beside_an_unstable_loop() -> None:
    r = cli("analyze", "paper_simulation", "--set", "controller.kind=paper_smooth", "--set", "plant.friction.viscous=2")
    assert r.returncode == 0, r.stderr
    assert "UNSTABLE" in r.stdout and "stable: True" not in r.stdout and "stable: False" in r.stdout


def test_limit_cycles_reports_json_friendly_solutions() -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=pid", "controller.pid.bandwidth_hz=3.2"])
    out = limit_cycles(two_mass_of(sc), linear_controller(context_of(sc), sc.sensors), mean_velocity=2.0,
                       amplitudes=120, frequencies=1200)
    json.dumps(out)
    st = [s for s in out["solutions"] if s["stable"]]
    # friction constant (sliding fast): the run at a 2 rad/s ramp shows 17.5 Hz, 0.0182 rad (docs/analysis.md)
    assert len(st) == 1 and st[0]["frequency_hz"] == pytest.approx(17.5, rel=0.05)
    assert st[0]["amplitude_rad"] == pytest.approx(0.0182, rel=0.1)


@pytest.mark.parametrize("over", [[], ["controller.kind=paper"], ["controller.kp=40", "controller.kd=2"]])
def test_rho_bound_is_where_the_correction_loop_polynomial_leaves_the_left_half_plane(over: list[str]) -> None:
    """Second method for the Routh bound rho_max that eq47_analysis reports: the roots of
    (I s^2 + Kd s + Kp)(s + r) + rho (analysis.correction_loop_poly) are in the open left half plane
    at 0.99 rho_max and not at 1.01 rho_max."""
    from actuator_bench.judge.analysis import correction_loop_poly, eq47_analysis

    sc = load_scenario("paper_simulation", over)
    res = eq47_analysis(sc, n=1)
    g = res["gains"]
    rho_max = res["rho_max_rigid_continuous"]
    r = sc.controller.observer.lambda_over_theta_s
    assert rho_max > 0
    for f, stable in ((0.99, True), (1.01, False)):
        roots = np.roots(correction_loop_poly(g["kp"], g["kd"], g["inertia"], r, f * rho_max))
        assert bool(np.all(roots.real < 0.0)) is stable, (f, roots)
