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
"""

from __future__ import annotations

import math
from typing import Callable, Protocol

from .laws import tustin_friction
from .observers import DeadZoneObserver, FrictionObserver, TransmittedTorqueObserver
from .scenario import Scenario
from .sensors import Measurement

#: the internal signals every controller reports (0.0 where a variant has no such estimate)
SIGNAL_NAMES: tuple[str, ...] = ("friction_hat", "mu_hat", "j_hat", "w_hat")


class Controller(Protocol):
    """What the runner needs of a controller."""

    def update(self, meas: Measurement) -> float:
        """Output-shaft torque command [N*m] for the coming control period."""
        ...

    def signals(self) -> dict[str, float]:
        """Internal signals to record beside the truth (names -> values, SI)."""
        ...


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


class PD:
    """Eq (42) without F_hat and w_hat: U = -Kp*e - Kd*e_dot + I*theta_dd_d, e = theta - theta_d.

    ``e`` uses the measured load angle; ``e_dot`` the encoder-differentiated load velocity minus the
    reference velocity. ``I*theta_dd_d`` is on when ``controller.acceleration_feedforward``.
    """

    def __init__(self, kp: float, kd: float, inertia: float, feedforward: bool) -> None:
        self.kp = kp
        self.kd = kd
        self.inertia = inertia if feedforward else 0.0
        self.e = 0.0
        self.u = 0.0

    def update(self, meas: Measurement) -> float:
        e = meas.theta_load - meas.theta_ref
        e_dot = meas.omega_load - meas.omega_ref
        self.e = e
        self.u = -self.kp * e - self.kd * e_dot + self.inertia * meas.alpha_ref
        return self.u

    def signals(self) -> dict[str, float]:
        return {"friction_hat": 0.0, "mu_hat": 0.0, "j_hat": 0.0, "w_hat": 0.0}


@register("pd")
def _pd(sc: Scenario) -> PD:
    c = sc.controller
    n = sc.plant.gear_ratio
    assert c.inertia is not None  # filled by scenario validation
    return PD(c.kp_output(n), c.kd_output(n), c.inertia, c.acceleration_feedforward)


def _sgn(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


class Eq42:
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
    """

    def __init__(self, sc: Scenario, *, sign_source: str = "measured", viscous_source: str = "measured",
                 dz_excitation: str = "error", w_hat_sign: float = 1.0) -> None:
        c = sc.controller
        o = c.observer
        n = sc.plant.gear_ratio
        assert c.inertia is not None and o.coulomb is not None and o.stiction is not None  # filled by validation
        assert o.viscous is not None and o.inertia is not None and o.stiffness is not None and o.half_width is not None
        self.kp = c.kp_output(n)
        self.kd = c.kd_output(n)
        self.inertia = c.inertia if c.acceleration_feedforward else 0.0
        self.use_f = c.use_friction_hat
        self.use_w = c.use_w_hat
        self.gear = n
        self.dt = sc.sim.control_period
        self.sign_source = sign_source
        self.viscous_source = viscous_source
        self.dz_gap = dz_excitation == "gap"
        self.deadband = o.velocity_deadband
        self.w_hat_sign = w_hat_sign
        self.fo = FrictionObserver(o.coulomb, o.stiction, o.viscous, o.sigma0, o.lambda_over_theta_s, o.b, o.rho)
        self.dz = DeadZoneObserver(o.viscous, o.theta0, o.inertia, o.k, o.half_width)
        self.tt = TransmittedTorqueObserver(o.stiffness, o.gamma)
        self.e = 0.0
        self.u = 0.0
        self.f_hat = 0.0
        self.w_hat = 0.0

    def update(self, meas: Measurement) -> float:
        e = meas.theta_load - meas.theta_ref
        e_dot = meas.omega_load - meas.omega_ref
        self.e = e
        dt = self.dt
        # --- friction observer, eq (19)/(46)/(20)
        w_meas = meas.omega_load
        src = self.sign_source
        if src == "measured":
            s = _sgn(w_meas)
        elif src == "reference":
            s = _sgn(meas.omega_ref)
        else:
            s = _sgn(w_meas) if abs(w_meas) >= self.deadband else _sgn(meas.omega_ref)
        w_visc = w_meas if self.viscous_source == "measured" else meas.omega_ref
        f_hat = self.fo.update(s, w_visc, e, dt)
        # --- dead zone and transmitted torque, eq (22) and (25)/(34), measurements only
        dth = meas.theta_load - meas.theta_motor / self.gear
        dom = meas.omega_load - meas.omega_motor / self.gear
        if self.dz_gap:
            j_hat = self.dz.update_gap(abs(dth), dt)
        else:
            j_hat = self.dz.update(e, dt)
        w_hat = self.w_hat_sign * self.tt.update(dth, dom, j_hat, dt)
        self.f_hat = f_hat
        self.w_hat = w_hat
        u = -self.kp * e - self.kd * e_dot + self.inertia * meas.alpha_ref
        if self.use_f:
            u += f_hat
        if self.use_w:
            u -= w_hat
        self.u = u
        return u

    def signals(self) -> dict[str, float]:
        return {"friction_hat": self.f_hat, "mu_hat": self.fo.mu_hat, "j_hat": self.dz.j, "w_hat": self.w_hat}


@register("paper")
def _paper(sc: Scenario) -> Eq42:
    """Eq (42) as written: sign(theta_dot) and alpha2*theta_dot from the measured load velocity,
    eq (22) driven by the position error e, w_hat of eq (25)/(34) subtracted."""
    return Eq42(sc, sign_source="measured", viscous_source="measured", dz_excitation="error")


@register("paper_smooth")
def _paper_smooth(sc: Scenario) -> Eq42:
    """Eq (42) with sign(theta_dot) made robust near zero velocity (see module docs)."""
    return Eq42(sc, sign_source="deadband", viscous_source="reference", dz_excitation="gap")


class CoulombFF:
    """PD of eq (42) + static friction feed-forward: U = PD + F_tustin(omega_ref) with eq (2) and the nominal alphas.

    The textbook baseline: the friction a perfectly tracking load would meet, computed from the
    reference velocity (no measurement in it, so it cannot chatter on velocity noise).
    """

    def __init__(self, sc: Scenario) -> None:
        c = sc.controller
        o = c.observer
        n = sc.plant.gear_ratio
        assert c.inertia is not None and o.coulomb is not None and o.stiction is not None
        assert o.viscous is not None and o.stribeck is not None
        self.kp = c.kp_output(n)
        self.kd = c.kd_output(n)
        self.inertia = c.inertia if c.acceleration_feedforward else 0.0
        self.alphas = (o.coulomb, o.stiction, o.viscous, o.stribeck)
        self.use_f = c.use_friction_hat
        self.f_hat = 0.0
        self.u = 0.0

    def update(self, meas: Measurement) -> float:
        e = meas.theta_load - meas.theta_ref
        e_dot = meas.omega_load - meas.omega_ref
        a0, a1, a2, beta = self.alphas
        self.f_hat = tustin_friction(meas.omega_ref, a0, a1, a2, beta) if self.use_f else 0.0
        self.u = -self.kp * e - self.kd * e_dot + self.inertia * meas.alpha_ref + self.f_hat
        return self.u

    def signals(self) -> dict[str, float]:
        return {"friction_hat": self.f_hat, "mu_hat": 0.0, "j_hat": 0.0, "w_hat": 0.0}


@register("coulomb_ff")
def _coulomb_ff(sc: Scenario) -> CoulombFF:
    return CoulombFF(sc)
