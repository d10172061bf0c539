"""What a controller of a scenario is given: :func:`context_of`, the one place a scenario is read for a controller.

The plant enters only through the drive's nameplate (gear ratio, motor count, torque limit), never
through its friction, backlash or inertias (those a controller knows as ``sc.nominal``). The
controller itself is built from the context alone (:func:`actuator_bench.control.registry.build_controller`);
:func:`make_controller` and :func:`make_batch_controller` do both for a scenario.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> from actuator_bench.control.sensors import Measurement
>>> ctrl = make_controller(load_scenario("paper_simulation"))
>>> m = Measurement(); m.theta_ref = 0.1
>>> round(ctrl.update(m), 9)   # -Kp*e with e = theta - theta_d = -0.1, Kp = 10
1.0

A batch (:func:`actuator_bench.control.base.stack`): N controllers of one class as one whose parameters
and states are (nsim,) arrays, bit-identical element-wise to the N single ones:

>>> import numpy as np
>>> scs = [load_scenario("paper_simulation", [f"controller.kp={kp}"]) for kp in (10.0, 20.0)]
>>> batch = make_batch_controller(scs)
>>> mb = Measurement(); mb.theta_ref = np.array([0.1, 0.1])
>>> for f in ("time", "theta_load", "theta_motor", "omega_load", "omega_motor", "omega_ref", "alpha_ref"):
...     setattr(mb, f, np.zeros(2))
>>> batch.update(mb).tolist()
[1.0, 2.0]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ..control.base import Controller, ControllerContext, stack
from ..control.registry import build_controller
from .sections import Scenario

__all__ = ["context_of", "make_controller", "make_batch_controller"]


def context_of(sc: Scenario) -> ControllerContext:
    """What a controller of scenario ``sc`` may know: the one place a scenario is read for a controller.

    The plant enters only through the drive's nameplate (gear ratio, motor count, torque limit),
    never through its friction, backlash or inertias (those a controller knows as ``sc.nominal``).

    Parameters
    ----------
    sc : Scenario
        A resolved scenario.

    Returns
    -------
    ControllerContext
        Its controller section, nominal model, control period [s] and the drive's nameplate.
    """
    p = sc.plant
    return ControllerContext(controller=sc.controller, nominal=sc.nominal, control_period=sc.sim.control_period,
                             gear_ratio=p.gear_ratio, motor_count=p.motors.count, torque_limit=p.torque_limit_output)


def make_controller(source: ControllerContext | Scenario, factory: Callable[[ControllerContext], Any] | None = None
                    ) -> Controller:
    """The controller ``controller.kind`` names, from a context or a scenario (via :func:`context_of`);
    ``factory``: see :func:`~actuator_bench.control.registry.build_controller`."""
    return build_controller(context_of(source) if isinstance(source, Scenario) else source, factory)


def make_batch_controller(sources: Sequence[ControllerContext | Scenario]) -> Controller:
    """:func:`~actuator_bench.control.base.stack` of :func:`make_controller` of each context or scenario (one class for all)."""
    return stack([make_controller(s) for s in sources])
