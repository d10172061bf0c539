"""The controller kinds, one registry: the built-in kinds in :data:`BUILT_IN`, refusing duplicates.

Everything that depends on which kinds exist reads it: the scenario's controller section
(:data:`ControllerConfig`: the shared keys of :class:`~actuator_bench.control.base.ControllerKeys` plus
one field per gains section a registered kind declares), the refusal of a key no kind run reads
(:func:`users_of`), ``scenario.yaml`` (only the keys the kind read, :func:`controller_keys_used`),
``analyze`` (the kind's linear part), ``compare`` (its default variants, :func:`compared_kinds`),
the docs' tables (:func:`kinds_table`) and the plug-in path (any other kind string is
:data:`~actuator_bench.control.plugins.PLUGIN_KIND`).

A new built-in kind is one module in :mod:`actuator_bench.control.kinds` (its gains section, its
controller class, its :class:`~actuator_bench.control.base.Kind`) and one line in :data:`BUILT_IN`.
:func:`register` checks a kind when it comes in: its name is new, every key it reads exists, its
tunable ranges lie inside the keys' bounds.

Example
-------
>>> from actuator_bench.config.context import context_of
>>> from actuator_bench.config.scenario import load_scenario
>>> from actuator_bench.control.sensors import Measurement
>>> ctrl = build_controller(context_of(load_scenario("paper_simulation")))
>>> m = Measurement(); m.theta_ref = 0.1
>>> round(ctrl.update(m), 9)   # -Kp*e with e = theta - theta_d = -0.1, Kp = 10
1.0
>>> controller_keys_used(pid.PID_KIND.name)
('controller.kind', 'controller.acceleration_feedforward', 'controller.pid.bandwidth_hz')
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from . import plugins
from .base import BuiltIn, Controller, ControllerContext, ControllerKeys, Kind, Tunable
from .kinds import backlash_inverse, backlash_servo, dob, eq42, friedland_park, identification, lugre, pd, pid

__all__ = ["REGISTRY", "BUILT_IN", "DEFAULT_KIND", "CONTROLLER_KINDS", "EXPERIMENT_KINDS", "ControllerConfig",
           "register", "unregister", "kind_of", "compared_kinds", "build_controller", "controller_config_type",
           "controller_keys_used", "controller_keys_unread", "conditional_keys", "users_of", "kinds_table"]


#: the built-in kinds, in the order ``compare`` runs them and the refusals list them (one line each)
BUILT_IN: tuple[Kind, ...] = (
    pd.PD_KIND,
    eq42.PAPER_KIND,
    eq42.PAPER_SMOOTH_KIND,
    eq42.PAPER_SMOOTH_W_KIND,
    pd.COULOMB_FF_KIND,
    eq42.PD_EQUIV_KIND,
    pid.PID_KIND,
    pid.PID_FF_KIND,
    lugre.LUGRE_KIND,
    friedland_park.FRIEDLAND_PARK_KIND,
    dob.DOB_KIND,
    backlash_inverse.BACKLASH_INVERSE_KIND,
    backlash_servo.BACKLASH_SERVO_KIND,
    identification.IDENTIFICATION_KIND,
)
#: the kind a scenario runs when it names none (``controller.kind``'s default), the baseline of compare's ratios
DEFAULT_KIND: str = BUILT_IN[0].name

#: every registered kind by name, in registration order
REGISTRY: dict[str, Kind] = {}
#: the gains sections of the registered kinds: name under ``controller.`` -> frozen dataclass, in order of first use
SECTIONS: dict[str, type] = {}

if TYPE_CHECKING:
    #: (for the type checker: the controller section is ControllerKeys plus the sections, read by type)
    ControllerConfig = ControllerKeys


def _key_meta(key: str, sections: Mapping[str, type]) -> Mapping[str, Any] | None:
    """The field metadata of ``key`` (dotted under ``controller.``) among the shared keys and ``sections``."""
    shared = {f.name: f for f in dataclasses.fields(ControllerKeys)}
    parts = key.split(".")
    if len(parts) == 1:
        return shared[key].metadata if key in shared and key != "kind" else None
    if len(parts) == 2 and parts[0] in sections:
        own = {f.name: f for f in dataclasses.fields(sections[parts[0]])}
        return own[parts[1]].metadata if parts[1] in own else None
    return None


def _check_tunable(kind: Kind, t: Tunable, sections: Mapping[str, type]) -> None:
    meta = _key_meta(t.key, sections)
    if meta is None or t.key not in kind.reads:
        raise ValueError(f"kind {kind.name}: tunable {t.key} is not a key it reads")
    if not t.low < t.high or (t.log and not t.low > 0):
        raise ValueError(f"kind {kind.name}: tunable {t.key}: expected low < high (and low > 0 on a log scale), got "
                         f"{t.low:g}, {t.high:g}")
    for name, ok in (("gt", lambda b: t.low > b), ("ge", lambda b: t.low >= b), ("lt", lambda b: t.high < b),
                     ("le", lambda b: t.high <= b)):
        if meta.get(name) is not None and not ok(meta[name]):
            raise ValueError(f"kind {kind.name}: tunable {t.key} range [{t.low:g}, {t.high:g}] is outside its bound "
                             f"{name} {meta[name]:g}")


def register(kind: Kind) -> Kind:
    """Add ``kind`` to :data:`REGISTRY` (and its gains sections to the controller section); returns it.

    Refused (:class:`ValueError`): a name already registered, a name of the plug-in syntax, a controller
    class that is not a :class:`~actuator_bench.control.base.BuiltIn`, a section name of a shared key
    or of another type, a key it reads (or makes structural, conditional or tunable) that no field has,
    a tunable range outside its key's bounds.
    """
    if kind.name in REGISTRY:
        raise ValueError(f"controller kind {kind.name!r} is already registered")
    if not kind.name.isidentifier():
        raise ValueError(f"controller kind {kind.name!r}: expected a Python identifier (an import path is a plug-in)")
    if kind.controller is None or not (isinstance(kind.controller, type) and issubclass(kind.controller, BuiltIn)):
        raise ValueError(f"controller kind {kind.name}: its controller must be a BuiltIn subclass, got {kind.controller!r}")
    shared = {f.name for f in dataclasses.fields(ControllerKeys)}
    sections = dict(SECTIONS)
    for name, cls in kind.sections:
        if name in shared or not name.isidentifier() or not dataclasses.is_dataclass(cls):
            raise ValueError(f"controller kind {kind.name}: section {name!r} must be a new name and a dataclass")
        if sections.get(name, cls) is not cls:
            raise ValueError(f"controller kind {kind.name}: section {name!r} is already {sections[name].__name__}, "
                             f"not {cls.__name__}")
        sections[name] = cls
    for key in (*kind.reads, *kind.structure, *kind.conditional, *(s for s, _ in kind.conditional.values())):
        if _key_meta(key, sections) is None:
            raise ValueError(f"controller kind {kind.name}: controller.{key} is no key of the controller section")
    for t in kind.tunable:
        _check_tunable(kind, t, sections)
    REGISTRY[kind.name] = kind
    SECTIONS.clear()
    SECTIONS.update(sections)
    _rebuild()
    return kind


def unregister(name: str) -> Kind:
    """Remove kind ``name`` (and the sections no other kind declares); returns it. For tests of a kind registered
    at run time: with the built-ins alone the controller section is the same class again."""
    kind = REGISTRY.pop(name)
    used = {n for k in REGISTRY.values() for n, _ in k.sections}
    for n in [n for n in SECTIONS if n not in used]:
        del SECTIONS[n]
    _rebuild()
    return kind


# ---- the controller section: ControllerKeys + one field per section


_CONFIG_TYPES: dict[tuple, type] = {}


def _rebuild_config(values: dict[str, Any]) -> ControllerKeys:
    """A controller section from its field values (unpickling: the class of the registry as it is now)."""
    return controller_config_type()(**values)


def _reduce(self: ControllerKeys) -> tuple[Callable[..., ControllerKeys], tuple[dict[str, Any]]]:
    return _rebuild_config, ({f.name: getattr(self, f.name) for f in dataclasses.fields(self)},)


def _make_config(names: tuple[str, ...], sections: tuple[tuple[str, type], ...]) -> type:
    base = {f.name: f for f in dataclasses.fields(ControllerKeys)}["kind"]
    doc = ("controller variant: " + ", ".join(names) + ", or a plug-in: package.module:Name, path/to/file.py:Name or an "
           "installed entry point (docs/api.md)")
    kind_field = dataclasses.field(default=DEFAULT_KIND, metadata={**base.metadata, "doc": doc})
    fields: list[Any] = [("kind", str, kind_field)]
    fields += [(name, cls, dataclasses.field(default_factory=cls)) for name, cls in sections]
    cls = dataclasses.make_dataclass("ControllerConfig", fields, bases=(ControllerKeys,), frozen=True,
                                     namespace={"__doc__": ControllerKeys.__doc__, "__reduce__": _reduce})
    cls.__module__ = __name__
    return cls


def controller_config_type() -> type:
    """The scenario's controller section class for the registry as it is: :data:`ControllerConfig`."""
    key = (tuple(REGISTRY), tuple(SECTIONS.items()))
    if key not in _CONFIG_TYPES:
        _CONFIG_TYPES[key] = _make_config(key[0], key[1])
    return _CONFIG_TYPES[key]


def _rebuild() -> None:
    globals()["ControllerConfig"] = controller_config_type()


# ---- what the rest of the package asks of the registry


def kind_of(name: str) -> Kind:
    """The registered kind ``name``, or :data:`~actuator_bench.control.plugins.PLUGIN_KIND` for any other string
    (a plug-in: an import path, a file path or an entry point; it is validated when the scenario is)."""
    return REGISTRY.get(name, plugins.PLUGIN_KIND)


def compared_kinds() -> list[str]:
    """The kinds ``compare`` runs by default: every registered kind but the experiments."""
    return [name for name, k in REGISTRY.items() if not k.experiment]


def build_controller(ctx: ControllerContext, factory: Callable[[ControllerContext], Any] | None = None) -> Controller:
    """Build the controller ``ctx.controller.kind`` names.

    A registered kind is built by its class; any other kind names a plug-in
    (:func:`actuator_bench.control.plugins.resolve`). ``factory``, if given, is called with the context
    instead (a controller handed over in Python, ``actuator_bench.run(sc, controller=...)``) and
    treated as a plug-in named ``controller.kind``. A plug-in's object is wrapped in a
    :class:`~actuator_bench.control.plugins.PluginController`; its failures raise
    :class:`~actuator_bench.control.plugins.PluginError`.
    """
    kind = ctx.controller.kind
    if factory is not None:
        return plugins.build(kind, factory, ctx)
    builtin = REGISTRY.get(kind)
    if builtin is not None:
        return builtin.build(ctx)
    if plugins.is_plugin_kind(kind):
        return plugins.build(kind, plugins.resolve(kind), ctx)
    raise ValueError(f"controller.kind: expected one of {', '.join(REGISTRY)} or a plug-in, got {kind!r}")


def controller_keys_used(kind: str) -> tuple[str, ...]:
    """The dotted ``controller.*`` keys that controller ``kind`` reads (``kind`` itself included), in the order
    of the controller section (a plug-in: ``controller.params``)."""
    reads = set(kind_of(kind).reads)
    out = ["controller.kind"]
    cls = controller_config_type()
    for f in dataclasses.fields(cls):
        if f.name in SECTIONS:
            out += [f"controller.{f.name}.{g.name}" for g in dataclasses.fields(SECTIONS[f.name])
                    if f"{f.name}.{g.name}" in reads]
        elif f.name in reads:
            out.append(f"controller.{f.name}")
    return tuple(out)


def controller_keys_unread(c: ControllerKeys) -> frozenset[str]:
    """The keys :func:`controller_keys_used` lists for ``c.kind`` that ``c``'s other settings leave unread
    (:attr:`Kind.conditional`: e.g. ``controller.observer.velocity_deadband`` is read only with the
    friction sign from a deadband, ``controller.eq42.sign_source`` deadband)."""
    kind = REGISTRY.get(c.kind)
    if kind is None:
        return frozenset()
    return frozenset(f"controller.{key}" for key, (setting, value) in kind.conditional.items()
                     if kind.effective(c, setting) != value)


def conditional_keys() -> dict[str, tuple[str, Any]]:
    """Every key some registered kind reads only under a setting: ``controller.key`` -> (setting key, value)."""
    out: dict[str, tuple[str, Any]] = {}
    for k in REGISTRY.values():
        out.update({f"controller.{key}": cond for key, cond in k.conditional.items()})
    return out


def users_of(key: str) -> tuple[str, ...]:
    """The kinds that read ``key`` (dotted under ``controller.``), in registry order; ``plugins.PLUGIN`` last when
    plug-in kinds read it. Empty for a key no kind reads (or that is not a controller key)."""
    short = key.removeprefix("controller.")
    out = [name for name, k in REGISTRY.items() if short in k.reads]
    return tuple(out + ([plugins.PLUGIN] if short in plugins.PLUGIN_KIND.reads else []))


def kinds_table() -> str:
    """The Markdown table of the registered kinds (docs/controllers.md holds it; a test keeps the two equal):
    kind, class, family, the keys it reads (under ``controller.``), the signals it records."""
    lines = ["| kind | class | family | reads (`controller.*`) | signals |", "|---|---|---|---|---|"]
    for name, k in REGISTRY.items():
        cls = k.controller.__name__ if k.controller is not None else "-"
        reads = ", ".join(f"`{key.removeprefix('controller.')}`" for key in controller_keys_used(name)[1:])
        signals = ", ".join(f"`{s}`" for s in k.signals) or "-"
        lines.append(f"| `{name}` | `{cls}`{' (experiment)' if k.experiment else ''} | {k.family} | {reads} | {signals} |")
    return "\n".join(lines) + "\n"


for _kind in BUILT_IN:
    register(_kind)

#: the built-in kinds' names (a kind registered later is in REGISTRY, not here)
CONTROLLER_KINDS: tuple[str, ...] = tuple(k.name for k in BUILT_IN)
#: the built-in experiment kinds (compare leaves them out; ``actuator-bench identify`` runs one)
EXPERIMENT_KINDS: tuple[str, ...] = tuple(k.name for k in BUILT_IN if k.experiment)
