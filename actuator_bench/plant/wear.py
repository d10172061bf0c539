"""Gear wear's per-control-period hook: the slack joint's range follows j0 + the wear integral.

The native sensor callback (:mod:`actuator_bench.plant.native`) integrates dj0/dt = k_w*|C|*|w_reducer|
every physics step into the MjData (``userdata``); MuJoCo's joint range is model data, which a physics
callback may not write, so the stepper (:class:`~actuator_bench.plant.stepper.Plant`, one model;
:class:`~actuator_bench.plant.batch.BatchPlant`, one per simulation) moves the slack joint's range to
+-(j0 + wear) before each control period through :class:`WearSync`. No Python between substeps.
"""

from __future__ import annotations

import mujoco

__all__ = ["WearSync"]


class WearSync:
    """Per-control-period hook of gear wear: the slack joint's range follows j0 + the wear integral.

    One instance per model (the models of a batch are per simulation). :meth:`half_width` is the
    half-width [rad] the next control period runs with; it writes it into the model's range.
    """

    __slots__ = ("j0", "range", "last")

    def __init__(self, model: mujoco.MjModel, half_width: float) -> None:
        self.j0 = half_width
        self.range = model.jnt_range[model.joint("slack").id]   # a live view of the model's row
        self.range[0] = -half_width
        self.range[1] = half_width
        self.last = half_width

    def half_width(self, wear: float) -> float:
        """Set the range to +-(j0 + ``wear``) ([rad], from ``userdata``); return the half-width."""
        hw = self.j0 + wear
        if hw != self.last:      # out of contact the play does not grow: nothing to write
            self.range[0] = -hw
            self.range[1] = hw
            self.last = hw
        return hw
