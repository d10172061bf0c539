"""The LuGre paper's experiments (actuator_bench.studies.lugre1995) against independent solutions.

The reference model is written here from Canudas de Wit, Olsson, Astrom, Lischinsky (1995), Table I:
a unit mass, dz/dt = v - sigma0 |v| z / g(v), g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2),
F = sigma0 z + sigma1 dz/dt + sigma2 v, integrated by scipy's Radau (rtol 1e-10, analytic Jacobian),
with the detectors re-implemented on its dense output or its events. The study's numbers come from
MuJoCo with the bench's native LuGre element at the study's timestep (1e-4 s), whose error is first
order in the step (tested on the stick-slip period): the tolerances are set from the error that
halving the step reveals (docs/lugre1995.md lists both), and the acceptance bars of issue 20
(stick-slip period 0.5 %, presliding corners 1 %, hunting interval 1 %) are asserted as such.

The fast path (``-m "not slow"``) keeps the stick-slip comparison with its Radau reference and the
paper's shape of stick-slip and frictional lag; the other Radau references (2.5 to 10 s each at rtol
1e-10), the half-step convergence, the presliding and break-away runs and the 100 s PID-hunting run are
``slow``.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from actuator_bench.control import laws
from actuator_bench.errors import ScenarioError
from actuator_bench.plant import native
from actuator_bench.studies import lugre1995 as L

S0, S1, S2, FC, FS, VS, M = 1.0e5, math.sqrt(1.0e5), 0.4, 1.0, 1.5, 1.0e-3, 1.0
RTOL = 1e-10


# ------------------------------------------------------------------ the reference model, independently


def _g(v):
    return FC + (FS - FC) * np.exp(-(v / VS) ** 2)


def _friction(v, z):
    return S0 * z + S1 * (v - S0 * np.abs(v) * z / _g(v)) + S2 * v


def _parts(v, z):
    """dz/dt and its derivatives by z and by v."""
    e = np.exp(-(v / VS) ** 2)
    g = FC + (FS - FC) * e
    dg = -2.0 * (FS - FC) * e * v / VS ** 2
    zd = v - S0 * abs(v) * z / g
    return zd, -S0 * abs(v) / g, 1.0 - S0 * z * (np.sign(v) * g - abs(v) * dg) / g ** 2


def _mass(force, dforce_dx=0.0, dforce_dv=0.0):
    """rhs and Jacobian of (x, v, z) for an applied force(t, y) [N] with constant partials."""

    def rhs(t, y):
        zd, _, _ = _parts(y[1], y[2])
        return [y[1], (force(t, y) - (S0 * y[2] + S1 * zd + S2 * y[1])) / M, zd]

    def jac(t, y):
        _, dz, dv = _parts(y[1], y[2])
        return [[0.0, 1.0, 0.0], [dforce_dx / M, (dforce_dv - S1 * dv - S2) / M, -(S0 + S1 * dz) / M], [0.0, dv, dz]]

    return rhs, jac


def _radau(rhs, jac, t_end, y0, t0=0.0, events=None, atol=1e-14):
    sol = solve_ivp(rhs, (t0, t_end), y0, method="Radau", rtol=RTOL, atol=atol, jac=jac, events=events,
                    dense_output=True)
    assert sol.success, sol.message
    return sol


def _event(fun, direction, terminal=False):
    fun.direction, fun.terminal = direction, terminal
    return fun


# ------------------------------------------------------------------ the study's runs (once per module)


@pytest.fixture(scope="module")
def params():
    native.install()
    return L.Lugre1995()


@pytest.fixture(scope="module")
def stick(params):
    return L.stick_slip(params)


@pytest.fixture(scope="module")
def stick_reference():
    """Radau to 21 s (three spring-force maxima, two cycles: the cycle is settled from the first on)."""
    rhs, jac = _mass(lambda t, y: 2.0 * (0.1 * t - y[0]), -2.0)
    sol = _radau(rhs, jac, 21.0, [0.0, 0.0, 0.0], events=[_event(lambda t, y: y[1] - 0.1, 1)], atol=1e-13)
    tc = sol.t_events[0]
    t = np.linspace(tc[-2], tc[-1], 400001)
    x, v, _ = sol.sol(t)
    f = 2.0 * (0.1 * t - x)
    return {"periods": np.diff(tc), "f_min": f.min(), "f_max": f.max(), "v_max": v.max()}


# ------------------------------------------------------------------ the element is the bench's own


def test_the_mass_carries_the_benchs_native_lugre_element_with_the_papers_parameters(params):
    m = L.build_mass(params, "force")
    z_id = m.actuator(native.LUGRE_ACTUATOR).id
    assert m.actuator_dyntype[z_id] == mujoco.mjtDyn.mjDYN_USER and m.actuator_gainprm[z_id, 0] == 0.0
    data = m.numeric(native.NUMERIC_LUGRE).data
    assert list(data) == [0.0, float(z_id), S0, S1, FC, FS - FC, VS]
    assert m.dof_damping[0] == S2 and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_SLIDE
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_the_native_force_and_bristle_step_are_the_benchs_laws(params):
    """F = -qfrc_passive is laws.lugre_bristle_force + sigma2 v, and one step advances z by the exact step
    of laws.lugre_observer_step (k = 0), at states across presliding, Stribeck and sliding."""
    native.install()
    m = L.build_mass(params, "force")
    za = m.actuator(native.LUGRE_ACTUATOR).actadr[0]
    h = m.opt.timestep
    rng = np.random.default_rng(1995)
    for v, z in zip(rng.choice([-1, 1], 40) * 10 ** rng.uniform(-6, 0, 40), rng.uniform(-1.6e-5, 1.6e-5, 40)):
        d = mujoco.MjData(m)
        d.qvel[0], d.act[za] = v, z
        mujoco.mj_forward(m, d)
        expect = laws.lugre_bristle_force(z, v, FC, FS - FC, VS, S0, S1) + S2 * v
        assert -d.qfrc_passive[0] == pytest.approx(expect, rel=1e-12, abs=1e-15)
        mujoco.mj_step(m, d)
        z_next, _ = laws.lugre_observer_step(z, v, 0.0, h, 0.0, FC, FS - FC, VS, S0)
        assert d.act[za] == pytest.approx(z_next, rel=1e-12, abs=1e-20)


def test_without_the_native_element_the_mass_does_not_stick(params):
    """The poison: the same model with the callbacks' LuGre numeric switched off slides away under a
    force ramped to 1 N in 1 s, where the bench's element holds it within micrometres."""
    native.install()
    moved = {}
    for on in (True, False):
        m = L.build_mass(params, "force_rate")
        if not on:
            m.numeric(native.NUMERIC_LUGRE).data[0] = -1.0
        d = mujoco.MjData(m)
        d.ctrl[0] = 1.0                 # N/s
        mujoco.mj_step(m, d, 10000)     # 1 s
        moved[on] = float(d.qpos[0])
    # presliding, quasi-static: -(Fs/sigma0) ln(1 - 1 N/Fs) = 16.5 um
    assert moved[True] == pytest.approx(-(FS / S0) * math.log1p(-1.0 / FS), rel=0.02)
    assert moved[False] > 0.1           # r t^3/(6 m) = 0.17 m, less the damper


def test_an_experiment_run_first_in_a_process_installs_the_element_it_steps(params, stick):
    """With MuJoCo's callback slots empty (as in a fresh process that ran nothing else), ``stick_slip`` still
    simulates the LuGre element: its result is, to the bit, the one with the callbacks installed beforehand
    (the poison: without the element the mass does not stick, and the period is another)."""
    for _, _, put, _ in native._SLOTS:
        getattr(mujoco, put)(None)
    try:
        again = L.stick_slip(params)
    finally:
        native.install()
    assert mujoco.get_mjcb_passive() is not None
    assert again.metrics["period_s"] == stick.metrics["period_s"]
    assert np.array_equal(again.traces["friction_N"], stick.traces["friction_N"])


# ------------------------------------------------------------------ stick-slip


def test_stick_slip_period_matches_the_ode_within_half_a_percent(stick, stick_reference):
    ref = stick_reference["periods"]
    assert abs(ref[-1] / ref[-2] - 1.0) < 1e-7                 # the reference's cycle is settled
    mt = stick.metrics
    assert mt["period_s"] == pytest.approx(ref[-1], rel=5e-3)  # issue 20's bar (measured: 6e-5)
    assert len(mt["periods_s"]) >= 3 and mt["period_change_last_rel"] < 1e-5


def test_stick_slip_forces_and_velocity_match_the_ode(stick, stick_reference):
    """Within 0.1 %: ~10x the first-order error the halved step shows (3e-5 .. 7e-5 relative)."""
    mt, ref = stick.metrics, stick_reference
    assert mt["spring_force_min_N"] == pytest.approx(ref["f_min"], rel=1e-3)
    assert mt["spring_force_max_N"] == pytest.approx(ref["f_max"], rel=1e-3)
    assert mt["peak_velocity"] == pytest.approx(ref["v_max"], rel=1e-3)


def test_stick_slip_has_the_papers_sawtooth(stick):
    """Sticks until the spring reaches the stiction level, slips below the Coulomb level."""
    mt = stick.metrics
    assert FS <= mt["spring_force_max_N"] < 1.01 * FS
    assert 0.5 < mt["spring_force_min_N"] < FC
    assert mt["friction_max_N"] < 1.01 * FS


@pytest.mark.slow
def test_stick_slip_period_converges_at_first_order_with_the_timestep(params, stick, stick_reference):
    half = L.stick_slip(replace(params, timestep=params.timestep / 2.0))
    ref = stick_reference["periods"][-1]
    e1, e2 = stick.metrics["period_s"] - ref, half.metrics["period_s"] - ref
    assert 1.6 < e1 / e2 < 2.4                                   # halving the step halves the error
    assert abs(e1) / ref < 2e-4


# ------------------------------------------------------------------ presliding


@pytest.fixture(scope="module")
def slide(params):
    return L.presliding(params)


@pytest.fixture(scope="module")
def slide_reference():
    knots = L.PRESLIDING_KNOTS
    kt, ku = np.array([k[0] for k in knots]), np.array([k[1] for k in knots])
    rhs, jac = _mass(lambda t, y: np.interp(t, kt, ku))
    y, out = [0.0, 0.0, 0.0], {}
    for a, b in zip(kt[:-1], kt[1:]):      # one solve per linear piece: no kink inside a step
        sol = _radau(rhs, jac, b, y, t0=a)
        out.update({c: float(sol.sol(c)[0]) * 1e6 for c in L.PRESLIDING_CORNERS if a < c <= b})
        y = sol.y[:, -1]
    return out


@pytest.mark.slow
def test_presliding_corners_match_the_ode_within_one_percent(slide, slide_reference):
    """Each corner within 1 % of the reference (issue 20's bar); the zero-force corner at 50 s, whose
    reference is -0.0045 um, within 1 % of the loop's span (measured: all within 0.03 %)."""
    got = slide.metrics["displacement_um"]
    span = max(slide_reference.values()) - min(slide_reference.values())
    assert set(got) == {"10", "15", "25", "35", "40", "50", "60"}
    for c, ref in slide_reference.items():
        assert abs(got[f"{c:g}"] - ref) <= 0.01 * max(abs(ref), span if c == 50.0 else 0.0), (c, got[f"{c:g}"], ref)


@pytest.mark.slow
def test_presliding_is_micrometres_and_a_hysteresis_loop(slide):
    """The paper's presliding: spring-like micro-displacements of order Fs/sigma0 = 15 um, a loop
    that does not return (35 um between the branches at zero force), and the quasi-static closed
    forms where the ramp's lag has died out (after the holds)."""
    mt = slide.metrics
    x = mt["displacement_um"]
    assert 10.0 < mt["span_um"] < 100.0 and mt["max_abs_velocity"] < 0.1 * VS
    L_um, a = FS / S0 * 1e6, 1.425 / FS
    assert mt["zero_force_gap_um"] == pytest.approx(-L_um * math.log1p(-a * a), rel=0.02)
    assert x["40"] == pytest.approx(-L_um * math.log1p(a), rel=1e-4)      # after the hold at -0.95 Fs
    assert x["10"] == pytest.approx(-L_um * math.log1p(-a), rel=5e-3)     # the ramp's lag: -0.17 %
    assert x["60"] == pytest.approx(x["10"], rel=1e-6)                     # the loop closes on the virgin peak
    assert x["15"] > x["10"] and x["40"] < x["35"]                         # the holds move on in the force's sense


# ------------------------------------------------------------------ frictional lag


@pytest.fixture(scope="module")
def lag(params):
    return L.frictional_lag(params)


@pytest.fixture(scope="module")
def lag_reference():
    out = {}
    for w in L.LAG_OMEGAS:
        def vel(t, w=w):
            return L.LAG_MEAN + L.LAG_AMPLITUDE * np.cos(w * t)

        def rhs(t, y, vel=vel):
            v = vel(t)
            return [v - S0 * abs(v) * y[0] / _g(v)]

        def jac(t, y, vel=vel):
            v = vel(t)
            return [[-S0 * abs(v) / _g(v)]]

        k = L.LAG_PERIODS - 1
        sol = _radau(rhs, jac, L.LAG_PERIODS * 2 * math.pi / w, [0.0], atol=1e-16)
        t_dec, t_acc = (math.pi / 2 + 2 * math.pi * k) / w, (3 * math.pi / 2 + 2 * math.pi * k) / w
        out[w] = (float(_friction(vel(t_dec), sol.sol(t_dec)[0])), float(_friction(vel(t_acc), sol.sol(t_acc)[0])))
    return out


@pytest.mark.slow
def test_frictional_lag_branches_match_the_ode(lag, lag_reference):
    """Each branch within 1 % of the reference loop's width F_acc - F_dec (measured <= 0.52 %: the step's
    first-order lag, twice the change the halved step shows)."""
    for o in lag.metrics["omegas"]:
        dec, acc = lag_reference[o["omega_rad_s"]]
        width = acc - dec
        assert abs(o["friction_decelerating_N"] - dec) <= 0.01 * width, o
        assert abs(o["friction_accelerating_N"] - acc) <= 0.01 * width, o


def test_frictional_lag_loop_is_the_papers(lag, params):
    """Friction higher while accelerating than while decelerating, the loop widening with the
    frequency, and quasi-static (within 0.1 % of g + sigma2 v) at 1 rad/s."""
    loops = lag.metrics["omegas"]
    widths = [o["lag_N"] for o in loops]
    assert all(w > 0 for w in widths) and widths == sorted(widths) and widths[-1] > 10 * widths[0]
    ss = float(params.steady_state(L.LAG_MEAN))
    assert lag.metrics["steady_state_N"] == pytest.approx(ss)
    assert loops[0]["friction_accelerating_N"] == pytest.approx(ss, rel=1e-3)
    assert loops[0]["friction_decelerating_N"] == pytest.approx(ss, rel=1e-3)


# ------------------------------------------------------------------ break-away vs rate


@pytest.fixture(scope="module")
def breakaway(params):
    return L.breakaway_vs_rate(params)


@pytest.fixture(scope="module")
def breakaway_reference():
    out = []
    for r in L.BREAKAWAY_RATES:
        rhs, jac = _mass(lambda t, y, r=r: r * t)
        sol = _radau(rhs, jac, 4.0 * FS / r + 1.0, [0.0, 0.0, 0.0],
                     events=[_event(lambda t, y: y[1] - VS, 1), _event(lambda t, y: y[1] - 10 * VS, 1, True)])
        tb, yb = sol.t_events[0][0], sol.y_events[0][0]
        t = np.linspace(0.0, sol.t_events[1][0], 400001)
        _, v, z = sol.sol(t)
        f = _friction(v, z)
        top = np.nonzero((f[1:-1] >= f[:-2]) & (f[1:-1] > f[2:]))[0]
        out.append({"peak": float(f[top[0] + 1]) if top.size else None, "applied": r * tb,
                    "friction": float(_friction(yb[1], yb[2]))})
    return out


@pytest.mark.slow
def test_breakaway_matches_the_ode(breakaway, breakaway_reference):
    """The friction's first maximum within 0.05 % (measured <= 1.7e-4); at v = vs the applied and friction
    forces within 0.5 % (measured <= 0.22 %, at 50 N/s where the break-away takes 170 steps)."""
    mt = breakaway.metrics
    for i, ref in enumerate(breakaway_reference):
        assert ref["peak"] is not None and mt["breakaway_force_N"][i] == pytest.approx(ref["peak"], rel=5e-4)
        assert mt["at_stribeck_velocity"]["applied_force_N"][i] == pytest.approx(ref["applied"], rel=5e-3)
        assert mt["at_stribeck_velocity"]["friction_force_N"][i] == pytest.approx(ref["friction"], rel=5e-3)


@pytest.mark.slow
def test_breakaway_force_decreases_with_the_rate_as_the_paper_reports(breakaway):
    """LuGre's varying break-away force: the faster the force rises, the lower the friction at
    break-away - by every detector reported - tending to Fs for slow ramps."""
    mt = breakaway.metrics
    assert mt["rate_N_per_s"] == sorted(mt["rate_N_per_s"]) and mt["rate_N_per_s"][-1] / mt["rate_N_per_s"][0] == 500
    for series in (mt["breakaway_force_N"], mt["at_stribeck_velocity"]["applied_force_N"],
                   mt["at_stribeck_velocity"]["friction_force_N"]):
        assert all(a > b for a, b in zip(series, series[1:])), series
    assert 0.98 * FS < mt["breakaway_force_N"][0] < FS
    assert FC < mt["breakaway_force_N"][-1] < 1.05 * FC


# ------------------------------------------------------------------ PID hunting


@pytest.fixture(scope="module")
def hunting(params):
    return L.pid_hunting(params)


@pytest.fixture(scope="module")
def hunting_reference():
    kv, kp, ki = L.PID_GAINS

    def force(t, y):
        return -kv * y[1] - kp * (y[0] - 1.0) - ki * y[3]

    def rhs(t, y):
        zd, _, _ = _parts(y[1], y[2])
        return [y[1], (force(t, y) - (S0 * y[2] + S1 * zd + S2 * y[1])) / M, zd, y[0] - 1.0]

    def jac(t, y):
        _, dz, dv = _parts(y[1], y[2])
        return [[0, 1, 0, 0], [-kp / M, (-kv - S1 * dv - S2) / M, -(S0 + S1 * dz) / M, -ki / M], [0, dv, dz, 0],
                [1, 0, 0, 0]]

    events = [_event(lambda t, y: y[1] - VS, 1), _event(lambda t, y: y[1] + VS, -1),     # slip starts
              _event(lambda t, y: y[1] - VS, -1), _event(lambda t, y: y[1] + VS, 1)]     # slip ends
    sol = _radau(rhs, jac, L.PID_DURATION, [0.0, 0.0, 0.0, 0.0], events=events, atol=1e-13)
    starts = np.sort(np.concatenate(sol.t_events[:2]))
    ends = np.sort(np.concatenate(sol.t_events[2:]))
    a = ends[ends < starts[-1]][-1]
    t = np.linspace(a, starts[-1], 100001)
    return {"intervals": np.diff(starts), "rest_offset": abs(float(sol.sol(t)[0].mean()) - 1.0)}


@pytest.mark.slow
def test_hunting_interval_and_rest_offset_match_the_ode_within_one_percent(hunting, hunting_reference):
    mt, ref = hunting.metrics, hunting_reference
    assert len(mt["slip_interval_s"]) == len(ref["intervals"])
    for got, want in zip(mt["slip_interval_s"], ref["intervals"]):
        assert got == pytest.approx(want, rel=1e-2)                 # issue 20's bar (measured: <= 1e-4)
    assert mt["slip_interval_settled_s"] == pytest.approx(ref["intervals"][-1], rel=1e-3)
    assert mt["rest_offset"] == pytest.approx(ref["rest_offset"], rel=1e-2)


@pytest.mark.slow
def test_pid_with_integral_action_hunts(hunting):
    """The paper's hunting: a limit cycle of sticks on alternate sides of the set point, never settling."""
    mt = hunting.metrics
    assert mt["slip_interval_change_last_rel"] < 1e-4 and 10.0 < mt["slip_interval_settled_s"] < 15.0
    side = np.sign(np.array(mt["rest_positions_m"][-4:]) - 1.0)
    assert np.all(side[1:] == -side[:-1])
    assert mt["rest_offset"] > 0.01 and mt["creep_in_last_stick_um"] < 1e3


# ------------------------------------------------------------------ the outputs and bad input


@pytest.mark.slow   # four runs (each experiment at h and h/2); tests/test_reproduce.py writes the files fast
def test_reproduce_writes_json_csv_and_a_figure_per_experiment_with_the_half_step_change(tmp_path, params):
    names = ["stick_slip", "frictional_lag"]
    doc = L.reproduce_lugre1995(tmp_path / "out", experiments=names)
    on_disk = json.loads((tmp_path / "out" / "lugre1995.json").read_text())
    assert on_disk == json.loads(json.dumps(doc))
    for n in names:
        assert (tmp_path / "out" / f"{n}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    stick_csv = np.loadtxt(tmp_path / "out" / "stick_slip.csv", delimiter=",", skiprows=1)
    assert (tmp_path / "out" / "stick_slip.csv").read_text().split("\n", 1)[0] == \
        "t_s,x_m,spring_end_m,v_m_per_s,spring_force_N,friction_N,z_m"
    assert stick_csv[:, 4] == pytest.approx(2.0 * (stick_csv[:, 2] - stick_csv[:, 1]), abs=1e-8)   # k (y - x)
    assert stick_csv[:, 0].max() == pytest.approx(L.STICK_SLIP_DURATION)
    lag_csv = np.loadtxt(tmp_path / "out" / "frictional_lag.csv", delimiter=",", skiprows=1)
    assert (tmp_path / "out" / "frictional_lag.csv").read_text().split("\n", 1)[0] == "omega_rad_s,t_s,v_m_per_s,friction_N"
    assert sorted(set(lag_csv[:, 0])) == list(L.LAG_OMEGAS)
    conv = doc["convergence"]
    assert conv["half_timestep_s"] == params.timestep / 2
    period = conv["stick_slip"]["period_s"]
    assert period["timestep"] == doc["stick_slip"]["period_s"] and 0 < period["change_rel"] < 1e-4
    assert {"presliding", "pid_hunting"}.isdisjoint(doc)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
        ["lugre1995.json"] + [f"{n}.{e}" for n in names for e in ("csv", "png")])


@pytest.mark.slow
def test_reproduce_all_experiments_has_every_key_issue_20_names(tmp_path):
    doc = L.reproduce_lugre1995(tmp_path)
    for key in ("period_s", "spring_force_min_N", "spring_force_max_N", "peak_velocity"):
        assert isinstance(doc["stick_slip"][key], float)
    assert set(doc["presliding"]["displacement_um"]) == {"10", "15", "25", "35", "40", "50", "60"}
    assert [o["omega_rad_s"] for o in doc["frictional_lag"]["omegas"]] == [1.0, 10.0, 25.0]
    assert len(doc["breakaway_vs_rate"]["breakaway_force_N"]) == len(L.BREAKAWAY_RATES)
    assert doc["pid_hunting"]["slip_interval_s"] and doc["pid_hunting"]["rest_offset"] > 0
    for name, numbers in doc["convergence"].items():
        if isinstance(numbers, dict):
            for key, c in numbers.items():      # every headline number moves by < 0.5 % when the step is halved
                assert c["change_rel"] is None or c["change_rel"] < 5e-3 or c["change_abs"] < 1e-3, (name, key, c)


@pytest.mark.parametrize("change, key", [
    ({"timestep": 3e-4}, "timestep"), ({"timestep": 2e-3}, "timestep"), ({"sigma1": 5.0}, "sigma1"),
    ({"sigma1": 2.0e4}, "sigma1"), ({"static": 0.5}, "static"), ({"sigma0": -1.0}, "sigma0"),
    ({"mass": float("nan")}, "mass")])
def test_bad_parameters_are_refused_by_name(change, key):
    with pytest.raises(ScenarioError) as exc:
        L.check_params(replace(L.Lugre1995(), **change))
    assert exc.value.key == key and "\n" not in str(exc.value)


def test_unknown_experiment_and_a_file_as_out_dir_are_refused_before_anything_is_written(tmp_path):
    with pytest.raises(ScenarioError, match="experiments"):
        L.reproduce_lugre1995(tmp_path / "a", experiments=["stick_slip", "stribeck"])
    assert not (tmp_path / "a").exists()
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ScenarioError, match="directory"):
        L.reproduce_lugre1995(f, experiments=["stick_slip"])


def test_a_diverged_experiment_keeps_what_was_finished_and_says_where_it_stopped(tmp_path, params, monkeypatch):
    from actuator_bench.errors import SimulationDiverged

    def diverges(p):
        raise SimulationDiverged(12.5, 12500, "planted")

    monkeypatch.setitem(L.EXPERIMENTS, "frictional_lag", lambda p: L.frictional_lag(p, omegas=(25.0,), periods=2))
    monkeypatch.setitem(L.EXPERIMENTS, "pid_hunting", diverges)
    with pytest.raises(SimulationDiverged, match="planted"):
        L.reproduce_lugre1995(tmp_path, experiments=["frictional_lag", "pid_hunting"], convergence=False)
    doc = json.loads((tmp_path / "lugre1995.json").read_text())
    assert doc["unfinished"]["stopped_in"] == "pid_hunting" and "t=12.5" in doc["unfinished"]["reason"]
    assert doc["unfinished"]["finished"] == ["frictional_lag"] and "pid_hunting" not in doc
    assert doc["frictional_lag"]["omegas"][0]["lag_N"] > 0
    assert (tmp_path / "frictional_lag.csv").is_file() and not (tmp_path / "pid_hunting.csv").exists()
