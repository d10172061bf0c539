"""One implementation per law: floats (one simulation) and (nsim,) arrays (a batch) give the same bits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from actuator_bench.config.context import make_batch_controller, make_controller
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control import laws
from actuator_bench.control.base import stack
from actuator_bench.control.observers import DeadZoneObserver, FrictionObserver, TransmittedTorqueObserver
from actuator_bench.control.ops import ARRAY, FLOAT, of
from actuator_bench.control.ops import stack as stack_objects
from actuator_bench.control.registry import REGISTRY, ControllerConfig, controller_keys_unread, controller_keys_used
from actuator_bench.control.sensors import Measurement

FIELDS = ("time", "theta_load", "theta_motor", "omega_load", "omega_motor", "theta_ref", "omega_ref", "alpha_ref")
NSIM, NSTEPS, DT = 5, 2000, 1e-3

#: five parameter sets per kind: gains, observer parameters, nominal values and switches differ
#: (nominal viscous = 0 in one set: the undamped dead-zone branch next to the damped one; rho = 0 in
#: another); each kind gets the controller keys it reads (the others are refused)
OVERRIDES = (
    [],
    ["controller.kp=25.0", "controller.kd=8.0", "controller.observer.rho=0.0", "controller.use_w_hat=false",
     "controller.pid.bandwidth_hz=1.5", "controller.dob.order=3", "controller.lugre.velocity=reducer",
     "controller.friedland_park.mu=2.5", "controller.backlash_inverse.torque_width=0.5",
     "controller.identification.levels=2", "controller.identification.plateau_time=0.3",
     "controller.identification.ramp_time=0.1", "controller.identification.gap_time=0.4"],
    ["controller.observer.k=120.0", "controller.observer.gamma=35.0", "controller.observer.velocity_deadband=0.05",
     "controller.acceleration_feedforward=false", "nominal.friction.coulomb=6.0", "controller.dob.inertia=total",
     "controller.friedland_park.velocity=reducer", "controller.lugre.k=0.01", "nominal.friction.stribeck_velocity=0.03"],
    ["nominal.friction.viscous=0.0", "controller.use_friction_hat=false", "controller.observer.rho=2000.0",
     "controller.observer.lambda_over_theta_s=4.0", "plant.motors.torque_limit=0.05", "controller.dob.order=4",
     "controller.dob.bandwidth_hz=40.0", "controller.friedland_park.rate=50.0", "nominal.friction.bristle_stiffness=2e4"],
    ["controller.kp=3.0", "nominal.load_inertia=9.0", "nominal.backlash.stiffness=5000.0",
     "nominal.backlash.half_width=0.02", "nominal.friction.stribeck=3.0", "plant.gear_ratio=40.0",
     "controller.backlash_inverse.bandwidth_hz=60.0", "nominal.friction.bristle_damping=0.0",
     "controller.friedland_park.mu=2.0"],
)


def overrides_for(kind: str, ov: list[str]) -> list[str]:
    """``ov`` without the controller keys ``kind`` does not read (with its own settings: none of ``ov`` sets eq42)."""
    used = set(controller_keys_used(kind)) - controller_keys_unread(ControllerConfig(kind=kind))
    return [o for o in ov if not o.startswith("controller.") or o.split("=")[0] in used]


def _bits(x: object) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).view(np.int64)


def assert_same_bits(got: object, want: object, what: str = "") -> None:
    g, w = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    assert g.shape == w.shape, what
    assert np.array_equal(g, w, equal_nan=True), f"{what}: max |diff| {np.nanmax(np.abs(g - w))}"
    assert np.array_equal(_bits(g), _bits(w)), f"{what}: same values, different bits (signed zero / NaN payload)"


def measurement_sequences(seed: int, n: int = NSTEPS, nsim: int = NSIM) -> dict[str, np.ndarray]:
    """(n, nsim) arrays of realistic measurements: sines with sign changes, quantised angles, exact
    zeros, velocities crossing the deadband, backlash deflection crossing 0, noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] * DT + np.zeros(nsim)
    amp = rng.uniform(0.05, 2.0, nsim)
    f = rng.uniform(0.3, 3.0, nsim)          # several reversals in 2 s
    ph = rng.uniform(0, 2 * np.pi, nsim)
    w = 2 * np.pi * f
    th_ref = amp * np.sin(w * t + ph)
    om_ref = amp * w * np.cos(w * t + ph)
    al_ref = -amp * w * w * np.sin(w * t + ph)
    q_load = 2 * np.pi / 16384
    q_motor = 2 * np.pi / 4096
    th_load = q_load * np.floor((th_ref + 0.01 * np.sin(3 * w * t) + 1e-3 * rng.standard_normal((n, nsim))) / q_load + 0.5)
    gear = 50.0
    dth = 0.015 * np.sin(5 * w * t + 1.0) + 2e-3 * rng.standard_normal((n, nsim))
    th_motor = q_motor * np.floor(gear * (th_load - dth) / q_motor + 0.5)
    om_load = np.diff(th_load, axis=0, prepend=th_load[:1]) / DT
    om_load[rng.random((n, nsim)) < 0.1] = 0.0                   # standing still between counts
    small = rng.random((n, nsim)) < 0.1
    om_load[small] = rng.uniform(-0.04, 0.04, small.sum())        # around the 0.02 rad/s deadband
    om_motor = np.diff(th_motor, axis=0, prepend=th_motor[:1]) / DT
    om_motor[rng.random((n, nsim)) < 0.05] = 0.0
    th_motor[rng.random((n, nsim)) < 0.02] = 0.0
    th_load[rng.random((n, nsim)) < 0.02] = 0.0
    om_ref[rng.random((n, nsim)) < 0.02] = 0.0
    om_ref[rng.random((n, nsim)) < 0.01] = -0.0
    return {"time": t, "theta_load": th_load, "theta_motor": th_motor, "omega_load": om_load, "omega_motor": om_motor,
            "theta_ref": th_ref, "omega_ref": om_ref, "alpha_ref": al_ref}


def _scenarios(kind: str) -> list:
    return [load_scenario("paper_simulation", [f"controller.kind={kind}", *overrides_for(kind, ov)]) for ov in OVERRIDES]


@pytest.mark.parametrize("kind", sorted(REGISTRY))
def test_stacked_controller_is_bit_identical_to_scalar_instances(kind: str) -> None:
    scs = _scenarios(kind)
    batch = make_batch_controller(scs)          # built first: stacking must not share state with the inputs
    singles = [make_controller(sc) for sc in scs]
    assert type(batch) is type(singles[0]) and batch.op is ARRAY and singles[0].op is FLOAT
    SIGNAL_NAMES = type(batch).SIGNAL_NAMES
    seq = measurement_sequences(seed=sum(map(ord, kind)))
    mb, ms = Measurement(), Measurement()
    u_b = np.empty((NSTEPS, NSIM))
    u_s = np.empty((NSTEPS, NSIM))
    sig_b = np.empty((NSTEPS, len(SIGNAL_NAMES), NSIM))
    sig_s = np.empty((NSTEPS, len(SIGNAL_NAMES), NSIM))
    rows = {f: seq[f].tolist() for f in FIELDS}
    with np.errstate(all="raise"):              # the batch path raises no floating-point warning
        for k in range(NSTEPS):
            for f in FIELDS:
                setattr(mb, f, seq[f][k].copy())
            u = batch.update(mb)
            assert isinstance(u, np.ndarray) and u.shape == (NSIM,)
            u_b[k] = u
            sig_b[k] = np.reshape(batch.signal_values(), (len(SIGNAL_NAMES), NSIM))
    for i, c in enumerate(singles):
        for k in range(NSTEPS):
            for f in FIELDS:
                setattr(ms, f, rows[f][k][i])
            u = c.update(ms)
            assert isinstance(u, float)
            u_s[k, i] = u
            sig_s[k, :, i] = np.asarray(c.signal_values(), dtype=float)
    assert_same_bits(u_b, u_s, f"{kind}: command")
    assert_same_bits(sig_b, sig_s, f"{kind}: signals")
    # the commands are not trivially equal across the parameter sets, and signals() is the dict form
    assert not all(np.array_equal(u_s[:, 0], u_s[:, i]) for i in range(1, NSIM))
    d = batch.signals()
    assert tuple(d) == SIGNAL_NAMES == type(singles[0]).SIGNAL_NAMES
    for j, name in enumerate(SIGNAL_NAMES):
        assert_same_bits(d[name], sig_b[-1, j], name)
        assert np.shape(d[name]) == (NSIM,)
    assert tuple(singles[0].signals()) == SIGNAL_NAMES


def test_stack_covers_the_exercised_branches() -> None:
    # the parameter sets above really mix the damped/undamped dead-zone branches and rho = 0 / != 0
    batch = make_batch_controller(_scenarios("paper_smooth"))
    assert (batch.dz.c == 0.0).any() and (batch.dz.c > 0.0).any()      # undamped and damped dead-zone law
    assert (batch.fo.rho_mu == 0.0).any() and (batch.fo.rho_mu > 0.0).any()
    assert batch.use_w.tolist() == [0.0] * NSIM                      # paper_smooth: apply_w_hat=False
    b2 = make_batch_controller(_scenarios("paper_smooth_w"))
    assert b2.use_w.tolist() == [1.0, 0.0, 1.0, 1.0, 1.0]


def test_paper_smooth_and_paper_smooth_w_stack_together() -> None:
    # same class and structure: -w_hat on/off is the numeric use_w
    scs = [load_scenario("paper_simulation", [f"controller.kind={k}"]) for k in ("paper_smooth", "paper_smooth_w")]
    batch = make_batch_controller(scs)
    singles = [make_controller(sc) for sc in scs]
    seq = measurement_sequences(seed=7, n=300, nsim=2)
    mb, ms = Measurement(), Measurement()
    for k in range(300):
        for f in FIELDS:
            setattr(mb, f, seq[f][k].copy())
        ub = batch.update(mb)
        for i, c in enumerate(singles):
            for f in FIELDS:
                setattr(ms, f, float(seq[f][k][i]))
            assert_same_bits(ub[i], c.update(ms), f"step {k} sim {i}")


def test_stack_of_one_and_all_rho_zero() -> None:
    sc = load_scenario("paper_simulation", ["controller.kind=paper", "controller.observer.rho=0.0"])
    batch = make_batch_controller([sc])
    single = make_controller(sc)
    assert (batch.fo.rho_mu == 0.0).all() and (batch.dz.c > 0.0).all()
    seq = measurement_sequences(seed=3, n=500, nsim=1)
    mb, ms = Measurement(), Measurement()
    for k in range(500):
        for f in FIELDS:
            setattr(mb, f, seq[f][k].copy())
            setattr(ms, f, float(seq[f][k][0]))
        assert_same_bits(batch.update(mb), [single.update(ms)])


def test_stack_refuses_mixed_classes_and_structures() -> None:
    pd = make_controller(load_scenario("paper_simulation", ["controller.kind=pd"]))
    pid = make_controller(load_scenario("paper_simulation", ["controller.kind=pid"]))
    with pytest.raises(ValueError, match="different classes.*PD.*PID"):
        stack([pd, pid])
    paper = make_controller(load_scenario("paper_simulation", ["controller.kind=paper"]))
    smooth = make_controller(load_scenario("paper_simulation", ["controller.kind=paper_smooth"]))
    with pytest.raises(ValueError, match="sign_source differs.*measured.*deadband"):
        stack([paper, smooth])
    with pytest.raises(ValueError, match="no controllers"):
        stack([])
    with pytest.raises(ValueError, match="not a built-in"):
        stack([object()])  # type: ignore[list-item]
    fo1 = FrictionObserver(8.0, 1.5, 16.0, 1e4, 10.0, keep_correction=False)
    fo2 = FrictionObserver(8.0, 1.5, 16.0, 1e4, 10.0, keep_correction=True)
    with pytest.raises(ValueError, match="keep_correction differs"):
        stack_objects([fo1, fo2])


def test_stack_leaves_the_inputs_alone() -> None:
    scs = _scenarios("paper")
    singles = [make_controller(sc) for sc in scs]
    before = [c.signal_values() + (c.u, c.fo.mu_corr, c.dz.j_dot, c.tt.mode) for c in singles]
    batch = stack(singles)
    seq = measurement_sequences(seed=11, n=50)
    mb = Measurement()
    for k in range(50):
        for f in FIELDS:
            setattr(mb, f, seq[f][k].copy())
        batch.update(mb)
    assert [c.signal_values() + (c.u, c.fo.mu_corr, c.dz.j_dot, c.tt.mode) for c in singles] == before
    assert all(c.op is FLOAT for c in singles)


# ------------------------------------------------------------------------------------------- observers

def test_observers_stacked_match_scalar() -> None:
    rng = np.random.default_rng(5)
    n, ns = 3000, 4
    params = [(8.0, 1.5, 16.0, 1e4, 10.0, None, 1000.0), (6.0, 0.5, 0.0, 2e4, 3.0, 4e-4, 0.0),
              (9.0, 2.5, 30.0, 5e3, 20.0, None, 50.0), (8.0, 0.0, 16.0, 1e4, 10.0, None, 1e4)]
    fos = [FrictionObserver(*p, keep_correction=True) for p in params]
    dzs = [DeadZoneObserver(v, 1.0, 10.0, k, 0.01, jd0) for v, k, jd0 in ((16.0, 50.0, 0.0), (0.0, 10.0, -0.02),
                                                                           (3.0, 200.0, 0.01), (0.0, 0.0, 0.0))]
    tts = [TransmittedTorqueObserver(K, g) for K, g in ((1e4, 20.0), (5e3, 5.0), (2e4, 50.0), (1e4, 1.0))]
    fb, db, tb = stack_objects(fos), stack_objects(dzs), stack_objects(tts)
    sign = rng.choice([-1.0, 0.0, 1.0], size=(n, ns), p=[0.3, 0.1, 0.6])
    sign[200:400] = 1.0                                           # long runs without a reset
    om = rng.standard_normal((n, ns))
    e = 0.01 * rng.standard_normal((n, ns))
    dth = np.round(0.02 * rng.standard_normal((n, ns)), 4)       # quantised: exact zeros occur
    dom = np.round(rng.standard_normal((n, ns)), 1)
    for k in range(n):
        f = fb.update(sign[k], om[k], e[k], DT)
        j = db.update(e[k], DT) if k % 2 else db.update_gap(np.abs(dth[k]), DT)
        w = tb.update(dth[k], dom[k], j, DT)
        for i in range(ns):
            want_f = fos[i].update(float(sign[k, i]), float(om[k, i]), float(e[k, i]), DT)
            want_j = dzs[i].update(float(e[k, i]), DT) if k % 2 else dzs[i].update_gap(float(abs(dth[k, i])), DT)
            want_w = tts[i].update(float(dth[k, i]), float(dom[k, i]), want_j, DT)
            assert_same_bits([f[i], fb.mu_hat[i], j[i], db.j_dot[i], w[i], tb.mode[i]],
                             [want_f, fos[i].mu_hat, want_j, dzs[i].j_dot, want_w, tts[i].mode], f"step {k} obs {i}")


# ------------------------------------------------------------------------------------------------ laws

SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e-12, -1e-12, 1e-3, -1e-3, 0.5, -0.5, 1.0, -1.0, 3.7, -3.7, 50.0,
           -50.0, 1e3, -1e3, 1e300, -1e300, math.inf, -math.inf]


def _law_inputs(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([SPECIAL, rng.standard_normal(2000) * 3.0, rng.standard_normal(500) * 0.02,
                           np.round(rng.standard_normal(500), 2)])


@pytest.mark.filterwarnings("ignore:invalid value encountered in multiply:RuntimeWarning")
def test_stribeck_passive_and_tustin_friction_arrays_match_floats() -> None:
    x = _law_inputs(0)
    xs = x.tolist()
    # (inf * 0 with beta = 0 gives NaN in both paths; numpy also warns)
    for stiction, beta in ((1.5, 10.0), (0.0, 10.0), (2.0, 0.0), (0.7, 123.4)):
        assert_same_bits(laws.stribeck_passive(x, stiction, beta),
                         [laws.stribeck_passive(v, stiction, beta) for v in xs], "stribeck_passive")
        assert_same_bits(laws.tustin_friction(x, 8.0, stiction, 16.0, beta),
                         [laws.tustin_friction(v, 8.0, stiction, 16.0, beta) for v in xs], "tustin_friction")
    # parameters as arrays too (a batch with per-sim friction), numpy scalars as floats (the plant's qvel[i])
    rng = np.random.default_rng(1)
    s1 = rng.uniform(0, 3, x.size)
    beta = rng.uniform(0, 30, x.size)
    assert_same_bits(laws.stribeck_passive(x, s1, beta),
                     [laws.stribeck_passive(np.float64(v), a, b) for v, a, b in zip(xs, s1.tolist(), beta.tolist())])
    assert laws.stribeck_passive(0.0, 1.5, 10.0) == 0.0 and laws.stribeck_passive(-0.0, 1.5, 10.0) == 0.0
    # the scalar law, term by term (exp through numpy's kernel, as ops.FLOAT.exp does)
    for v in xs:
        a = v if v >= 0.0 else -v
        f = 1.5 * (1.0 - float(np.exp(-10.0 * a)))
        want = math.copysign(f, v)   # f = 0 at v = +-0: the zero keeps v's sign (no physical effect)
        assert _bits(laws.stribeck_passive(v, 1.5, 10.0)) == _bits(want)


def test_other_laws_arrays_match_floats() -> None:
    x = _law_inputs(2)
    x = x[np.isfinite(x)]
    y = np.roll(x, 7)
    xs, ys = x.tolist(), y.tolist()
    t = np.abs(x)
    cases = [
        (lambda v: laws.dead_zone_torque(v, 1e4, 0.01), x),
        (lambda v: laws.transmitted_torque_split(v, 1e4, 0.01, 20.0)[1], x),
        (lambda v: laws.mu_hat_closed_form(v, -1.0, 10.0, 8e-4, 9.5, 8.0), t),
        (lambda v: laws.dead_zone_closed_form(v, 0.01, 0.015, 1.5), t),
        (lambda v: laws.w_hat_direct(v, 1e4, 0.01, 20.0), x),
        (lambda v: laws.w_hat_reverse(v, 1e4, 0.01, 20.0), x),
        (lambda v: laws.w_error_direct(v, 1e4, 0.01, 20.0), x),
        (laws.sign, x),
    ]
    for fn, arr in cases:
        assert_same_bits(fn(arr), [fn(v) for v in arr.tolist()])
    for tied in (True, False):
        assert_same_bits(laws.w_hat(x, y, 1e4, 0.01, 20.0, tied),
                         [laws.w_hat(a, b, 1e4, 0.01, 20.0, tied) for a, b in zip(xs, ys)])
        # eq (25) when the signs agree, eq (34) when they differ, the tie rule at 0
        for a, b in zip(xs[:200], ys[:200]):
            s = laws.sign(a) * laws.sign(b)
            direct = s > 0 or (s == 0 and tied)
            want = laws.w_hat_direct(a, 1e4, 0.01, 20.0) if direct else laws.w_hat_reverse(a, 1e4, 0.01, 20.0)
            assert laws.w_hat(a, b, 1e4, 0.01, 20.0, tied) == want


# ------------------------------------------------------------------------------------------------- ops

def test_ops_namespaces_agree() -> None:
    x = np.concatenate([_law_inputs(4), [math.nan]])
    y = np.roll(x, 3)
    c = x > y
    xs, ys, cs = x.tolist(), y.tolist(), c.tolist()
    assert of(1.0) is FLOAT and of(np.float64(1.0)) is FLOAT and of(x) is ARRAY
    assert_same_bits(ARRAY.sign(x), [FLOAT.sign(v) for v in xs])
    assert_same_bits(ARRAY.where(c, x, y), [FLOAT.where(a, b, d) for a, b, d in zip(cs, xs, ys)])
    assert_same_bits(ARRAY.sign_or(x, y), [FLOAT.sign_or(a, b) for a, b in zip(xs, ys)])
    assert_same_bits(ARRAY.clip(x, -2.0, 3.0), [FLOAT.clip(a, -2.0, 3.0) for a in xs])
    p, q = ARRAY.where2(c, x, y, y, x)
    assert_same_bits(np.stack([p, q]), np.array([FLOAT.where2(a, b, d, d, b) for a, b, d in zip(cs, xs, ys)]).T)
    z = -np.abs(x[np.isfinite(x)]) * 0.01       # the laws' exp arguments are <= 0 (no overflow)
    assert_same_bits(ARRAY.exp(z), [FLOAT.exp(v) for v in z.tolist()])
    assert_same_bits(ARRAY.tanh(x), [FLOAT.tanh(v) for v in xs])
    f = x[np.isfinite(x) & (np.abs(x) < 1e15)]
    # floor: same values (math.floor gives the int 0 where numpy gives -0.0: equal in arithmetic)
    assert np.array_equal(ARRAY.floor(f), [float(FLOAT.floor(v)) for v in f.tolist()])
    out = ARRAY.sign(np.array([-0.0, 0.0, math.nan]))
    assert out[:2].tolist() == [0.0, 0.0] and math.isnan(out[2]) and math.isnan(FLOAT.sign(math.nan))
    assert _bits(ARRAY.sign(np.array([-0.0]))).tolist() == _bits([0.0]).tolist()
    assert ARRAY.exp(np.zeros((2, 3))).shape == (2, 3)


def test_stacked_controller_pickles() -> None:
    # (a batch may be shipped to a worker process, e.g. by Dask)
    import pickle

    batch = make_batch_controller(_scenarios("paper_smooth_w"))
    copy = pickle.loads(pickle.dumps(batch))
    assert copy.op is ARRAY and copy.fo.op is ARRAY
    seq = measurement_sequences(seed=13, n=100)
    ma = Measurement()
    for k in range(100):
        for f in FIELDS:
            setattr(ma, f, seq[f][k].copy())
        assert_same_bits(copy.update(ma), batch.update(ma))
