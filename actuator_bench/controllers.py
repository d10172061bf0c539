"""Controllers: measurement in, output-shaft torque command out. A registry refusing duplicates.

A controller sees only a :class:`~actuator_bench.sensors.Measurement` (encoder angles, velocity
estimates, reference, time, last command). It never imports MuJoCo and holds no reference to the
plant. Each is built from the scenario's ``controller`` section and plant *nominal* values it is
allowed to know (gear ratio, torque limit).

Example
-------
>>> from actuator_bench.scenario import load_scenario
>>> from actuator_bench.sensors import Measurement
>>> ctrl = make_controller(load_scenario("paper_simulation"))
>>> m = Measurement(); m.theta_ref = 0.1
>>> round(ctrl.update(m), 9)   # -Kp*e with e = theta - theta_d = -0.1, Kp = 10
1.0

Batches. Every controller is written once (see :mod:`actuator_bench.ops`) and runs on floats (one
simulation) or on numpy float64 arrays of shape (nsim,) (a batch), bit-identically element-wise.
:func:`stack` (or :func:`make_batch_controller`) turns N scalar controllers of one class into one
whose parameters and states are (nsim,) arrays; its ``update`` takes a :class:`Measurement` whose
fields are (nsim,) arrays and returns the (nsim,) command:

>>> import numpy as np
>>> scs = [load_scenario("paper_simulation", [f"controller.kp={kp}"]) for kp in (10.0, 20.0)]
>>> batch = make_batch_controller(scs)
>>> mb = Measurement(); mb.theta_ref = np.array([0.1, 0.1])
>>> for f in ("time", "theta_load", "theta_motor", "omega_load", "omega_motor", "omega_ref", "alpha_ref", "u_last"):
...     setattr(mb, f, np.zeros(2))
>>> batch.update(mb).tolist()
[1.0, 2.0]
"""

from __future__ import annotations

from typing import Any, Callable, Protocol, Sequence

import numpy as np

from .laws import tustin_friction
from .observers import DeadZoneObserver, FrictionObserver, TransmittedTorqueObserver
from .ops import FLOAT, Batchable
from .ops import stack as _stack
from .scenario import Scenario
from .sensors import Measurement

#: the internal signals every controller reports (0.0 where a variant has no such estimate)
SIGNAL_NAMES: tuple[str, ...] = ("friction_hat", "mu_hat", "j_hat", "w_hat")


class Controller(Protocol):
    """What the runner needs of a controller.

    ``SIGNAL_NAMES`` (class attribute) names the internal signals; :meth:`signal_values` returns
    their current values in that order (cheap: a tuple, meant to be called every control step);
    :meth:`signals` is the same as a dict.
    """

    SIGNAL_NAMES: tuple[str, ...]

    def update(self, meas: Measurement) -> Any:
        """Output-shaft torque command [N*m] for the coming control period."""
        ...

    def signal_values(self) -> tuple[Any, ...]:
        """Internal signals to record beside the truth, in ``SIGNAL_NAMES`` order (SI)."""
        ...

    def signals(self) -> dict[str, Any]:
        """Internal signals to record beside the truth (names -> values, SI)."""
        ...


class _Base(Batchable):
    """Common part of the built-in controllers: the signal interface."""

    __slots__ = ()
    SIGNAL_NAMES: tuple[str, ...] = SIGNAL_NAMES

    def signal_values(self) -> tuple[Any, ...]:
        raise NotImplementedError

    def signals(self) -> dict[str, Any]:
        f, m, j, w = self.signal_values()   # the order of SIGNAL_NAMES
        return {"friction_hat": f, "mu_hat": m, "j_hat": j, "w_hat": w}


Factory = Callable[[Scenario], Controller]
REGISTRY: dict[str, Factory] = {}


def register(name: str) -> Callable[[Factory], Factory]:
    """Register a controller factory under ``name``; a second registration of a name is an error."""

    def deco(factory: Factory) -> Factory:
        if name in REGISTRY:
            raise ValueError(f"controller {name!r} is already registered")
        REGISTRY[name] = factory
        return factory

    return deco


def make_controller(sc: Scenario) -> Controller:
    """Build the controller the scenario names (``controller.kind``)."""
    try:
        factory = REGISTRY[sc.controller.kind]
    except KeyError:
        raise ValueError(f"controller.kind: expected one of {', '.join(REGISTRY)}, got {sc.controller.kind!r}") from None
    return factory(sc)


def stack(ctrls: Sequence[Controller]) -> Controller:
    """One controller of the same class running ``ctrls`` as a batch (see the module docstring).

    Its float parameters and states are (nsim,) arrays taken from the ``nsim = len(ctrls)``
    instances (observers included), and it computes with :data:`~actuator_bench.ops.ARRAY`:
    ``update(meas)`` takes a :class:`Measurement` whose fields are (nsim,) float64 arrays and
    returns the (nsim,) command; ``signal_values()``/``signals()`` give (nsim,) arrays. Element i
    is bit-identical to ``ctrls[i]`` fed element i. All instances must be of one class with the
    same structural options (for :class:`Eq42`: sign_source, viscous_source, dz_excitation,
    keep_correction), else :class:`ValueError` names the difference. ``ctrls`` are not modified.
    """
    ctrls = list(ctrls)
    if not ctrls:
        raise ValueError("stack: no controllers given")
    for c in ctrls:
        if not isinstance(c, _Base):
            raise ValueError(f"stack: {type(c).__name__} is not a built-in (batchable) controller")
    return _stack(ctrls)  # type: ignore[no-any-return]


def make_batch_controller(scenarios: Sequence[Scenario]) -> Controller:
    """:func:`stack` of :func:`make_controller` of each scenario (one ``controller.kind`` class for all)."""
    return stack([make_controller(sc) for sc in scenarios])


def _derive_pd(c: Any) -> None:
    """The derived values of the PD + feed-forward part (:func:`_pd_ff`) of a controller with kp, inertia."""
    c._neg_kp = -c.kp   # (-Kp)*e is -Kp*e exactly; negated once, not every period
    # the I*theta_dd_d term is computed only when some element has it (x + 0*a is x)
    c._ff = bool(np.any(np.asarray(c.inertia) != 0.0))


def _pd_ff(c: Any, e: Any, e_dot: Any, alpha_ref: Any) -> Any:
    """-Kp*e - Kd*e_dot + I*theta_dd_d of eq (42) [N*m] (the I term only where :func:`_derive_pd` found one)."""
    u = c._neg_kp * e - c.kd * e_dot
    return u + c.inertia * alpha_ref if c._ff else u


class PD(_Base):
    """Eq (42) without F_hat and w_hat: U = -Kp*e - Kd*e_dot + I*theta_dd_d, e = theta - theta_d.

    ``e`` uses the measured load angle; ``e_dot`` the encoder-differentiated load velocity minus the
    reference velocity. ``I*theta_dd_d`` is on when ``controller.acceleration_feedforward``.
    """

    __slots__ = ("kp", "kd", "inertia", "e", "u", "_zero", "_neg_kp", "_ff")
    _DERIVED = ("_neg_kp", "_ff")

    def __init__(self, kp: float, kd: float, inertia: float, feedforward: bool) -> None:
        self.op = FLOAT
        self.kp = kp
        self.kd = kd
        self.inertia = inertia if feedforward else 0.0
        self.e = 0.0
        self.u = 0.0
        self._zero = 0.0   # the signals it does not have (an array of zeros in a batch)
        self._derive()

    def _derive(self) -> None:
        _derive_pd(self)

    def update(self, meas: Measurement) -> Any:
        e = meas.theta_load - meas.theta_ref
        e_dot = meas.omega_load - meas.omega_ref
        self.e = e
        self.u = _pd_ff(self, e, e_dot, meas.alpha_ref)
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        z = self._zero
        return (z, z, z, z)


@register("pd")
def _pd(sc: Scenario) -> PD:
    c = sc.controller
    n = sc.plant.gear_ratio
    assert c.inertia is not None  # filled by scenario validation
    return PD(c.kp_output(n), c.kd_output(n), c.inertia, c.acceleration_feedforward)


class Eq42(_Base):
    """Eq (42) with observers: U = -Kp*e - Kd*e_dot + F_hat - w_hat + I*theta_dd_d.

    The observers get measurements only (see :mod:`actuator_bench.observers`). Options (set by
    the registered variants, each documented at its factory):

    ``sign_source``
        how sign(theta_dot) of eq (19) is taken: ``"measured"`` (sign of the encoder-differentiated
        load velocity, the paper as written), ``"deadband"`` (the measured sign while
        |omega_load_meas| >= ``deadband``, the reference velocity's sign below it) or ``"reference"``.
    ``viscous_source``
        velocity of the alpha2*theta_dot term of eq (20): ``"measured"`` or ``"reference"``.
    ``dz_excitation``
        what drives eq (22): ``"error"`` (the position error e, as written) or ``"gap"``
        (|dtheta_meas| - j_hat).

    These three and ``keep_correction`` are structural (one value per stacked batch); the gains,
    the observer parameters and the switches ``use_friction_hat``/``use_w_hat`` (0.0/1.0
    multipliers ``use_f``/``use_w``; ``apply_w_hat=False`` forces ``use_w`` = 0) may differ.
    """

    __slots__ = ("kp", "kd", "inertia", "use_f", "use_w", "gear", "dt", "sign_source", "viscous_source",
                 "dz_gap", "deadband", "w_hat_sign", "fo", "dz", "tt", "e", "u", "f_hat", "w_hat",
                 "_sign_code", "_visc_ref", "_neg_kp", "_ff", "_f_one", "_w_any")
    _STRUCT = ("sign_source", "viscous_source", "dz_gap", "_sign_code", "_visc_ref")
    _DERIVED = ("_neg_kp", "_ff", "_f_one", "_w_any")

    def __init__(self, sc: Scenario, *, sign_source: str = "measured", viscous_source: str = "measured",
                 dz_excitation: str = "error", w_hat_sign: float = 1.0, keep_correction: bool = False,
                 apply_w_hat: bool = True) -> None:
        c = sc.controller
        o = c.observer
        n = sc.plant.gear_ratio
        assert c.inertia is not None and o.coulomb is not None and o.stiction is not None  # filled by validation
        assert o.viscous is not None and o.inertia is not None and o.stiffness is not None and o.half_width is not None
        if sign_source not in ("measured", "deadband", "reference"):
            raise ValueError(f"Eq42: sign_source must be measured, deadband or reference, got {sign_source!r}")
        if viscous_source not in ("measured", "reference"):
            raise ValueError(f"Eq42: viscous_source must be measured or reference, got {viscous_source!r}")
        if dz_excitation not in ("error", "gap"):
            raise ValueError(f"Eq42: dz_excitation must be error or gap, got {dz_excitation!r}")
        self.op = FLOAT
        self.kp = c.kp_output(n)
        self.kd = c.kd_output(n)
        self.inertia = c.inertia if c.acceleration_feedforward else 0.0
        self.use_f = 1.0 if c.use_friction_hat else 0.0
        self.use_w = 1.0 if (c.use_w_hat and apply_w_hat) else 0.0
        self.gear = n
        self.dt = sc.sim.control_period
        self.sign_source = sign_source
        self.viscous_source = viscous_source
        self.dz_gap = dz_excitation == "gap"
        self._sign_code = ("measured", "reference", "deadband").index(sign_source)
        self._visc_ref = viscous_source == "reference"
        self.deadband = o.velocity_deadband
        self.w_hat_sign = w_hat_sign
        self.fo = FrictionObserver(o.coulomb, o.stiction, o.viscous, o.sigma0, o.lambda_over_theta_s, o.b, o.rho,
                                   keep_correction)
        self.dz = DeadZoneObserver(o.viscous, o.theta0, o.inertia, o.k, o.half_width)
        self.tt = TransmittedTorqueObserver(o.stiffness, o.gamma)
        self.e = 0.0
        self.u = 0.0
        self.f_hat = 0.0
        self.w_hat = 0.0
        self._derive()

    def _derive(self) -> None:
        _derive_pd(self)
        # use_f, use_w in {0.0, 1.0}: x + 1.0*f is x + f, and x - 0.0*w is x (w finite), so the
        # multiplications are skipped where every element allows it
        self._f_one = bool(np.all(np.asarray(self.use_f) == 1.0))
        self._w_any = bool(np.any(np.asarray(self.use_w) != 0.0))

    def update(self, meas: Measurement) -> Any:
        theta = meas.theta_load
        w_meas = meas.omega_load
        w_ref = meas.omega_ref
        e = theta - meas.theta_ref
        e_dot = w_meas - w_ref
        self.e = e
        dt = self.dt
        # --- friction observer, eq (19)/(46)/(20); the sign source is structural
        code = self._sign_code
        if code == 0:       # measured
            s = self.op.sign(w_meas)
        elif code == 1:     # reference
            s = self.op.sign(w_ref)
        else:               # deadband: sign of (measured if |measured| >= deadband else reference)
            s = self.op.sign(self.op.where(abs(w_meas) >= self.deadband, w_meas, w_ref))
        f_hat = self.fo.update(s, w_ref if self._visc_ref else w_meas, e, dt)
        # --- dead zone and transmitted torque, eq (22) and (25)/(34), measurements only
        gear = self.gear
        dth = theta - meas.theta_motor / gear
        if self.dz_gap:     # update_gap
            j_hat = self.dz.update(abs(dth), dt, True)
        else:
            j_hat = self.dz.update(e, dt)
        w_hat = self.w_hat_sign * self.tt.update(dth, w_meas - meas.omega_motor / gear, j_hat, dt)
        self.f_hat = f_hat
        self.w_hat = w_hat
        u = _pd_ff(self, e, e_dot, meas.alpha_ref)
        u = u + f_hat if self._f_one else u + self.use_f * f_hat
        if self._w_any:
            u = u - self.use_w * w_hat
        self.u = u
        return u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.f_hat, self.fo.mu_hat, self.dz.j, self.w_hat)


@register("paper")
def _paper(sc: Scenario) -> Eq42:
    """Eq (42) as written: sign(theta_dot) and alpha2*theta_dot from the measured load velocity,
    eq (22) driven by the position error e, w_hat of eq (25)/(34) subtracted."""
    return Eq42(sc, sign_source="measured", viscous_source="measured", dz_excitation="error")


@register("paper_smooth")
def _paper_smooth(sc: Scenario) -> Eq42:
    """Eq (42) corrected where the literal form fails on this plant (measured, see docs/paper.md):

    1. sign(theta_dot) of eq (19): the measured sign while |omega_load_meas| >= observer.velocity_deadband,
       the reference velocity's sign below it. The literal sign of the differentiated load angle
       flips on every stick, backlash bounce or noise count near a reversal; each flip resets
       mu_hat (eq 19's initial condition) and swings F_hat by 2x the breakaway: chatter.
    2. alpha2*theta_dot of eq (20) from the reference velocity: the measured-velocity form cancels
       the plant's own viscous damping (positive feedback), leaving Kd = 5 alone on 10.77 kg*m^2.
    3. the correction -rho*e of eq (46) survives velocity reversals (only the nominal part of
       mu_hat is re-initialised), so it acts as the leaky integral the Lyapunov argument asks for.
    4. -w_hat of eq (42) is not applied (the observers still run and are recorded): on a
       torque-driven reducer the transmitted torque is whatever U - F leaves, and -w_hat is a
       +-K*j*(1 - e^(-gamma*|dtheta|)) ~ 18 N*m torque opposing motion in contact that flips with
       the direct/reverse mode when dtheta_dot ~ 0 (variant ``paper_smooth_w`` keeps it).
    The dead-zone observer is driven by the measured gap |dtheta_meas| - j_hat instead of e.
    """
    return Eq42(sc, sign_source="deadband", viscous_source="reference", dz_excitation="gap",
                keep_correction=True, apply_w_hat=False)


@register("paper_smooth_w")
def _paper_smooth_w(sc: Scenario) -> Eq42:
    """``paper_smooth`` with the -w_hat term of eq (42) applied (``controller.use_w_hat``), to measure what it does."""
    return Eq42(sc, sign_source="deadband", viscous_source="reference", dz_excitation="gap",
                keep_correction=True, apply_w_hat=True)


class CoulombFF(_Base):
    """PD of eq (42) + static friction feed-forward: U = PD + F_tustin(omega_ref) with eq (2) and the nominal alphas.

    The textbook baseline: the friction a perfectly tracking load would meet, computed from the
    reference velocity (no measurement in it, so it cannot chatter on velocity noise).
    ``use_f`` = 1.0/0.0 from ``controller.use_friction_hat``.
    """

    __slots__ = ("kp", "kd", "inertia", "a0", "a1", "a2", "beta", "use_f", "f_hat", "u", "_zero", "_neg_kp", "_ff")
    _DERIVED = ("_neg_kp", "_ff")

    def __init__(self, sc: Scenario) -> None:
        c = sc.controller
        o = c.observer
        n = sc.plant.gear_ratio
        assert c.inertia is not None and o.coulomb is not None and o.stiction is not None
        assert o.viscous is not None and o.stribeck is not None
        self.op = FLOAT
        self.kp = c.kp_output(n)
        self.kd = c.kd_output(n)
        self.inertia = c.inertia if c.acceleration_feedforward else 0.0
        self.a0, self.a1, self.a2, self.beta = o.coulomb, o.stiction, o.viscous, o.stribeck
        self.use_f = 1.0 if c.use_friction_hat else 0.0
        self.f_hat = 0.0
        self.u = 0.0
        self._zero = 0.0
        self._derive()

    def _derive(self) -> None:
        _derive_pd(self)

    def update(self, meas: Measurement) -> Any:
        e = meas.theta_load - meas.theta_ref
        e_dot = meas.omega_load - meas.omega_ref
        self.f_hat = tustin_friction(meas.omega_ref, self.a0, self.a1, self.a2, self.beta) * self.use_f
        self.u = _pd_ff(self, e, e_dot, meas.alpha_ref) + self.f_hat
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        z = self._zero
        return (self.f_hat, z, z, z)


@register("coulomb_ff")
def _coulomb_ff(sc: Scenario) -> CoulombFF:
    return CoulombFF(sc)


#: closed-loop bandwidth omega_c [rad/s] of the ``pid`` variant, chosen by the procedure in :class:`PID`
PID_BANDWIDTH = 20.0


class PID(_Base):
    """PID with conditional-integration anti-windup, same torque limit as the motors; no friction model.

    U = -Kp*e - Kd*e_dot - Ki*integral(e) + I*theta_dd_d, clipped to +-plant.torque_limit_output;
    the integral is frozen while the command is clipped and e would push it further (anti-windup).

    Tuning procedure (reproducible: ``scripts``-free, a loop over :func:`pid_gains`):
      1. gains by pole placement on the rigid nominal model J*theta_dd = U (J = controller.inertia):
         a triple closed-loop pole at -omega_c gives Kp = 3*J*omega_c^2, Kd = 3*J*omega_c,
         Ki = J*omega_c^3 (:func:`pid_gains`);
      2. omega_c swept over {1, 2, 3, 5, 7, 10, 15, 20, 30} rad/s on the ``paper_simulation`` plant
         with a reference it is NOT evaluated on: a chirp 0.05 -> 0.5 Hz, amplitude 0.5 rad, 20 s
         (``reference.kind=chirp reference.amplitude=0.5 reference.f1=0.5``; the default chirp to
         1 Hz at 1 rad needs 425 N*m of I*theta_dd, beyond the 180 N*m limit, so it cannot rank gains);
      3. omega_c = the sweep value with the least rms_error among runs that neither diverge nor
         sit at the torque limit more than 1 % of the time. Measured rms_error [rad]:
         1: 0.226, 2: 0.111, 3: 0.059, 5: 0.020, 7: 0.0089, 10: 0.0035, 15: 0.0011, 20: 0.00055,
         30: 0.0012 (at the limit 54 % of the time, chattering) -> omega_c = 20 rad/s
         (:data:`PID_BANDWIDTH`; Kp = 12924 N*m/rad, Ki = 86160 N*m/(rad*s), Kd = 646 N*m*s/rad).
    The controller's Kp/Kd keys are not used by this variant (they are the paper's PD gains).
    """

    __slots__ = ("kp", "ki", "kd", "inertia", "limit", "dt", "integral", "u", "_zero", "_neg_kp", "_ff")
    _DERIVED = ("_neg_kp", "_ff")

    def __init__(self, kp: float, ki: float, kd: float, inertia: float, limit: float, dt: float) -> None:
        self.op = FLOAT
        self.kp, self.ki, self.kd = kp, ki, kd
        self.inertia = inertia
        self.limit = limit
        self.dt = dt
        self.integral = 0.0
        self.u = 0.0
        self._zero = 0.0
        self._derive()

    def _derive(self) -> None:
        _derive_pd(self)

    def update(self, meas: Measurement) -> Any:
        e = meas.theta_load - meas.theta_ref
        e_dot = meas.omega_load - meas.omega_ref
        u_free = _pd_ff(self, e, e_dot, meas.alpha_ref)
        step = e * self.dt
        integral = self.integral
        u = u_free - self.ki * (integral + step)
        lim = self.limit
        # anti-windup: no integration where it would push further into the limit, i.e. where
        # (u > lim and e < 0) or (u < -lim and e > 0): |u| > lim with u, e of opposite signs (u*e
        # rounds to 0 only below 2.5e-324: not for |u| > lim >= 0.5 N*m and any float e != 0);
        # step - step*hold is step or 0.0 exactly (hold in {False, True}), integral + 0.0 = integral
        hold = (abs(u) > lim) & (u * e < 0.0)
        integral = integral + (step - step * hold)
        self.integral = integral
        u = self.op.clip(u_free - self.ki * integral, -lim, lim)
        self.u = u
        return u

    def signal_values(self) -> tuple[Any, ...]:
        z = self._zero
        return (z, z, z, z)


def pid_gains(inertia: float, omega_c: float) -> tuple[float, float, float]:
    """(Kp, Ki, Kd) placing a triple pole at -omega_c [rad/s] for J = ``inertia`` [kg*m^2].

    >>> pid_gains(1.0, 2.0)
    (12.0, 8.0, 6.0)
    """
    return 3.0 * inertia * omega_c ** 2, inertia * omega_c ** 3, 3.0 * inertia * omega_c


def make_pid(sc: Scenario, omega_c: float = PID_BANDWIDTH) -> PID:
    """The ``pid`` variant for scenario ``sc`` at bandwidth ``omega_c`` [rad/s] (tuning uses other values)."""
    c = sc.controller
    assert c.inertia is not None
    kp, ki, kd = pid_gains(c.inertia, omega_c)
    return PID(kp, ki, kd, c.inertia if c.acceleration_feedforward else 0.0, sc.plant.torque_limit_output,
               sc.sim.control_period)


@register("pid")
def _pid(sc: Scenario) -> PID:
    return make_pid(sc)
