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

from typing import Callable, Protocol

from .scenario import Scenario
from .sensors import Measurement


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
        return {}


@register("pd")
def _pd(sc: Scenario) -> PD:
    c = sc.controller
    n = sc.plant.gear_ratio
    assert c.inertia is not None  # filled by scenario validation
    return PD(c.kp_output(n), c.kd_output(n), c.inertia, c.acceleration_feedforward)
