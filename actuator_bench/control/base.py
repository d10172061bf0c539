"""What every controller kind is built on: the shared controller keys, the context, the controller protocol,
the built-in base class and the :class:`Kind` object that says everything the bench knows of a kind.

What a controller may know is kept apart by construction:

* it is built from a :class:`ControllerContext` only - the scenario's ``controller`` section, the
  ``nominal`` model (what the designer believes), the control period, the gear ratio, the motor
  count and the drive's torque limit - never from the scenario, so no plant value can reach it
  (:func:`actuator_bench.config.context.context_of` is the one place that reads a scenario for it);
* at run time it sees only a :class:`~actuator_bench.control.sensors.Measurement` (encoder angles,
  velocity estimates, the reference and time). It never imports MuJoCo.

A kind is one object (:class:`Kind`) in its own module under :mod:`actuator_bench.control.kinds`: its
name, its controller class, the scenario keys it reads (its own gains sections, frozen dataclasses with
units, bounds and docs, and the shared keys of :class:`ControllerKeys`), whether it is an experiment, the
signals it reports, its linear model for ``analyze`` (:class:`LinearLaw`, or :class:`NoLinearModel`
with the reason), the keys a tuner may vary (:class:`Tunable`) and its cross-key checks. The registry
(:mod:`actuator_bench.control.registry`) collects them; the scenario's schema, ``analyze``, ``compare``,
the docs tables and the plug-in path read it.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol, TypeVar

from ..fields import param
from .nominal import NominalModel
from .ops import Batchable
from .ops import stack as _stack
from .sensors import Measurement

__all__ = ["ControllerKeys", "ControllerContext", "Controller", "BuiltIn", "stack", "Kind", "LinearLaw", "Term",
           "NoLinearModel", "Tunable", "within_bounds", "PD_KEYS"]

S = TypeVar("S")


@dataclass(frozen=True)
class ControllerKeys:
    """The controller and its gains (output shaft unless ``gains_referred_to: motor``).

    Model beliefs (inertia, friction, backlash) are not here: they are the ``nominal`` section.

    These are the keys any kind may read; which kinds read each one, each kind declares
    (:attr:`Kind.reads`). The scenario's controller section is
    :data:`actuator_bench.control.registry.ControllerConfig`: these keys, ``kind`` with the registry's
    default and list of kinds, and one field per gains section a registered kind declares.
    """

    kind: str = field(metadata=dict(unit="-", doc="controller variant: a registered kind or a plug-in", gt=None,
                                    ge=None, le=None, lt=None, choices=None, optional=False))
    kp: float = param(10.0, "N*m/rad", "proportional gain K_P of eq (42)", ge=0)
    kd: float = param(5.0, "N*m*s/rad", "derivative gain K_D of eq (42)", ge=0)
    gains_referred_to: str = param("output", "-", "shaft kp/kd are expressed on; 'motor' means output gain = gain * "
                                   "gear_ratio^2", choices=("output", "motor"))
    acceleration_feedforward: bool = param(True, "-", "add I*theta_dd_d of eq (42) (I = nominal.load_inertia; kind dob: its "
                                           "J_n)")
    use_friction_hat: bool = param(True, "-", "add the friction estimate / feed-forward F_hat of eq (42)")
    use_w_hat: bool = param(True, "-", "subtract w_hat of eq (42)")
    params: dict[str, Any] = param({}, "-", "a plug-in controller's own parameters: a free-form mapping the plug-in "
                                   "validates (numbers, strings, booleans, null, lists, mappings; no NaN/inf)")

    def kp_output(self, gear_ratio: float) -> float:
        """K_P on the output shaft [N*m/rad]."""
        return self.kp * (gear_ratio ** 2 if self.gains_referred_to == "motor" else 1.0)

    def kd_output(self, gear_ratio: float) -> float:
        """K_D on the output shaft [N*m*s/rad]."""
        return self.kd * (gear_ratio ** 2 if self.gains_referred_to == "motor" else 1.0)

    def section(self, cls: type[S]) -> S:
        """The gains section of type ``cls`` (a kind's own, e.g. ``DOBGains``): typed access for the kind's code."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if type(value) is cls:
                return value
        raise LookupError(f"the controller section has no {cls.__name__} section (its kind is not registered)")


#: the keys of the PD law (-Kp*e - Kd*e_dot + I*theta_dd_d) that every kind built on it reads
PD_KEYS = ("kp", "kd", "gains_referred_to", "acceleration_feedforward")


@dataclass(frozen=True)
class ControllerContext:
    """All a controller may know besides its measurements.

    The one object every controller, built-in or plug-in, is built from (of a scenario:
    :func:`actuator_bench.config.context.context_of`). There is no plant in it: the true friction,
    backlash, inertias and state are not reachable from it.

    Attributes
    ----------
    controller : ControllerConfig
        The scenario's ``controller`` section: gains, observer gains, switches (the built-ins'; a plug-in
        takes its own from :attr:`params`).
    nominal : NominalModel
        The nominal model: inertias [kg*m^2], friction [N*m, N*m*s/rad, s/rad], backlash [rad, N*m/rad]
        and motor constants as the designer believes them (the scenario's ``nominal`` section).
    control_period : float
        The sample period T of the controller and the sensors [s].
    gear_ratio : float
        Motor revolutions per output revolution [-] (the drive's nameplate).
    motor_count : int
        Motors on the reducer input [-] (the drive's nameplate).
    torque_limit : float
        The drive's total torque limit on the output shaft [N*m] (the drive's nameplate).
    """

    controller: ControllerKeys
    nominal: NominalModel
    control_period: float
    gear_ratio: float
    motor_count: int
    torque_limit: float

    @property
    def params(self) -> dict[str, Any]:
        """``controller.params``: the free-form mapping a plug-in validates (a copy: changing it changes nothing else)."""
        return copy.deepcopy(self.controller.params)

    @property
    def kp(self) -> float:
        """K_P on the output shaft [N*m/rad]."""
        return self.controller.kp_output(self.gear_ratio)

    @property
    def kd(self) -> float:
        """K_D on the output shaft [N*m*s/rad]."""
        return self.controller.kd_output(self.gear_ratio)

    @property
    def feedforward_inertia(self) -> float:
        """I of the I*theta_dd_d term of eq (42): the nominal load inertia, or 0 when it is off [kg*m^2]."""
        return self.nominal.load_inertia if self.controller.acceleration_feedforward else 0.0

    @property
    def total_inertia(self) -> float:
        """Nominal inertia of the whole rigid drive train on the output shaft: load + reducer + rotors [kg*m^2]."""
        return self.nominal.load_inertia + self.nominal.reducer_side_inertia(self.gear_ratio, self.motor_count)

    def section(self, cls: type[S]) -> S:
        """The controller section's gains section of type ``cls`` (:meth:`ControllerKeys.section`)."""
        return self.controller.section(cls)


class Controller(Protocol):
    """What the runner needs of a controller.

    ``SIGNAL_NAMES`` (class attribute) names the internal signals it has (possibly none);
    :meth:`signal_values` returns their current values in that order (cheap: a tuple, meant to
    be called every control step); :meth:`signals` is the same as a dict.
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


class BuiltIn(Batchable):
    """The base of the built-in controllers: the signal interface and :meth:`from_context`.

    A subclass is written once on :mod:`actuator_bench.control.ops` and runs on floats (one simulation)
    or on (nsim,) arrays (a batch, :func:`stack`), bit-identically element-wise.
    """

    __slots__ = ()
    SIGNAL_NAMES: tuple[str, ...] = ()

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> BuiltIn:
        """The controller of ``ctx`` (its kind's gains, the nominal model, the nameplate)."""
        raise NotImplementedError(f"{cls.__name__}.from_context")

    def update(self, meas: Measurement) -> Any:
        """Output-shaft torque command [N*m] for the coming control period."""
        raise NotImplementedError(f"{type(self).__name__}.update")

    def signal_values(self) -> tuple[Any, ...]:
        return ()

    def signals(self) -> dict[str, Any]:
        return dict(zip(self.SIGNAL_NAMES, self.signal_values()))


def stack(ctrls: Sequence[Controller]) -> Controller:
    """One controller of the same class running ``ctrls`` as a batch.

    Its float parameters and states are (nsim,) arrays taken from the ``nsim = len(ctrls)``
    instances (observers included), and it computes with :data:`~actuator_bench.control.ops.ARRAY`:
    ``update(meas)`` takes a :class:`Measurement` whose fields are (nsim,) float64 arrays and
    returns the (nsim,) command; ``signal_values()``/``signals()`` give (nsim,) arrays. Element i
    is bit-identical to ``ctrls[i]`` fed element i. All instances must be of one class with the
    same structural options (for the eq (42) kinds: sign_source, viscous_source, dz_excitation,
    keep_correction), else :class:`ValueError` names the difference. ``ctrls`` are not modified.
    """
    ctrls = list(ctrls)
    if not ctrls:
        raise ValueError("stack: no controllers given")
    for c in ctrls:
        if not isinstance(c, BuiltIn):
            raise ValueError(f"stack: {type(c).__name__} is not a built-in (batchable) controller")
    return _stack(ctrls)


# ---------------------------------------------------------------------------------------------------
# the linear part of a kind's law, for analyze (judge.analysis assembles the transfer function)


@dataclass(frozen=True)
class Term:
    """One term of C(z) in u = -C(z) y (y the load encoder reading [rad], sampled every control period).

    ``what``: ``"y"`` (``coef`` times the reading), ``"v"`` (``coef`` times the velocity estimate
    V(z) of the sensors, :func:`actuator_bench.judge.analysis.velocity_estimator`) or ``"filter"``
    (the discrete filter ``num(z)/den(z)``, coefficients in descending powers of z, times ``coef``
    unless it is None).
    """

    what: str
    coef: float | None = None
    num: tuple[float, ...] = ()
    den: tuple[float, ...] = ()


@dataclass(frozen=True)
class LinearLaw:
    """The linear part of a kind's law on the load encoder: u = -C(z) y, C = the sum of ``terms`` in order.

    ``gains`` the gains it used (output shaft, SI), ``names`` the terms as ``analyze`` reports them,
    ``left_out`` what the linear model leaves out, ``covered`` whether the loop is covered completely
    (a kind with an estimate in the loop the model does not hold is not).
    """

    terms: tuple[Term, ...]
    gains: Mapping[str, float]
    names: tuple[str, ...]
    left_out: tuple[str, ...] = ()
    covered: bool = True


@dataclass(frozen=True)
class NoLinearModel:
    """A kind without a loop to analyse; ``expected`` is what ``analyze`` asks for instead (its one-line refusal)."""

    expected: str


class Tunable(NamedTuple):
    """A key a tuner may vary, and its range: ``(key, low, high, log)``.

    ``key`` dotted under ``controller.`` (a key the kind reads), ``low`` < ``high`` inside the key's own
    bounds, in the key's unit; ``log``: search on a log scale (then ``low`` > 0).
    """

    key: str
    low: float
    high: float
    log: bool


def within_bounds(name: str, section: type, key: str, log: bool = False) -> Tunable:
    """The whole allowed range of field ``name`` of ``section`` (its inclusive bounds ``ge`` and ``le``) as the
    :class:`Tunable` of ``key``; a field without both is refused (:class:`ValueError`)."""
    meta = {f.name: f.metadata for f in dataclasses.fields(section)}[name]
    if meta.get("ge") is None or meta.get("le") is None:
        raise ValueError(f"within_bounds: {section.__name__}.{name} has no inclusive bounds ge and le")
    return Tunable(key, float(meta["ge"]), float(meta["le"]), log)


def _no_check(ctx: ControllerContext) -> None:
    return None


@dataclass(frozen=True)
class Kind:
    """Everything the bench knows of one controller kind (one object, in the kind's own module).

    Attributes
    ----------
    name : str
        ``controller.kind``.
    controller : type or None
        The controller class (built by its ``from_context``); None for the plug-in kind (the kind string
        names the class, :mod:`actuator_bench.control.plugins`).
    law : str
        One line: the law (the docs' table of kinds).
    family : str
        The kinds that share code and a page of the docs (``pd``, ``eq42``, ``pid``, ``compensator``,
        ``experiment``, ``plug-in``, ...).
    reads : tuple of str
        The ``controller.*`` keys it reads, dotted under ``controller.`` (``kind`` itself is implied):
        setting another is refused, a written ``scenario.yaml`` holds exactly these.
    sections : tuple of (str, type)
        The gains sections it declares: (name under ``controller.``, frozen dataclass whose fields are
        made by :func:`actuator_bench.fields.param`). Several kinds may declare one section (same type).
    linear : callable
        ``linear(ctx)`` -> :class:`LinearLaw` or :class:`NoLinearModel`: its linear model for ``analyze``.
    experiment : bool
        It runs a designed excitation instead of tracking the reference: ``compare`` leaves it out.
    compared : bool
        ``compare`` runs it by default (False: a kind bound to one rig, e.g. ``emps``, whose gains fit no other).
    structure : mapping
        Its own structural choices, keyed by a key under ``controller.`` whose null means the kind's own
        value (the eq (42) variants); one stacked batch per set of effective values.
    conditional : mapping
        Keys it reads only under a setting: key -> (setting key, value that makes it read); with other
        settings the key is refused and not written.
    check : callable
        ``check(ctx)``: the cross-key checks of a validated scenario for this kind (raises
        :class:`~actuator_bench.errors.ScenarioError` naming the key).
    tunable : tuple of Tunable
        The keys a tuner may vary and their ranges (``low``/``high`` None: the key's own bound).
    eq47 : bool
        Its error model is the paper's eq (43)-(47) (``analyze --dtheta-dot-range``).
    """

    name: str
    controller: type[BuiltIn] | None
    law: str
    family: str
    reads: tuple[str, ...]
    linear: Callable[[ControllerContext], LinearLaw | NoLinearModel]
    sections: tuple[tuple[str, type], ...] = ()
    experiment: bool = False
    compared: bool = True
    structure: Mapping[str, Any] = field(default_factory=dict)
    conditional: Mapping[str, tuple[str, Any]] = field(default_factory=dict)
    check: Callable[[ControllerContext], None] = _no_check
    tunable: tuple[Tunable, ...] = ()
    eq47: bool = False

    @property
    def signals(self) -> tuple[str, ...]:
        """The internal signals its controller reports (recorded beside the truth)."""
        return self.controller.SIGNAL_NAMES if self.controller is not None else ()

    def build(self, ctx: ControllerContext) -> Controller:
        """Its controller for ``ctx``."""
        if self.controller is None:
            raise TypeError(f"kind {self.name}: no built-in controller class (a plug-in is built by control.plugins)")
        return self.controller.from_context(ctx)

    def effective(self, c: ControllerKeys, key: str) -> Any:
        """The value of structural ``key`` for section ``c``: the section's, or the kind's own where it is null."""
        value = _lookup(c, key)
        return self.structure.get(key) if value is None else value


def _lookup(obj: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj
