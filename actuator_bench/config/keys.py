"""The ``controller.*`` keys a scenario sets, checked against the kinds that read them (the registry says which).

A key none of the kinds run reads is refused in one line naming the kinds that do
(:func:`check_controller_keys`); so is a key the kinds' other settings leave unread
(:func:`check_conditional_keys`, :attr:`actuator_bench.control.base.Kind.conditional`). ``compare``
and ``sweep`` pass every kind they run: a key one of them reads is accepted.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from ..control import plugins, registry
from ..control.base import ControllerKeys
from ..errors import ScenarioError
from .sections import Scenario
from .validation import field_type, is_section

__all__ = ["field_meta", "leaf_keys", "lookup", "check_controller_keys", "check_conditional_keys"]


def field_meta(path: str) -> Mapping[str, Any] | None:
    """Metadata of the scenario field at dotted ``path`` (None if it is not a leaf field)."""
    cls: Any = Scenario
    parts = path.split(".")
    for i, part in enumerate(parts):
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if part not in fields:
            return None
        ftype = field_type(cls, fields[part])
        if i == len(parts) - 1:
            return None if is_section(ftype) else fields[part].metadata
        if not is_section(ftype):
            return None
        cls = ftype
    return None


def leaf_keys(value: Any, prefix: str) -> list[str]:
    """The dotted keys of the leaves of a raw mapping ``value`` under ``prefix`` (an empty mapping is a leaf)."""
    if isinstance(value, Mapping) and value:
        return [k for sub, v in value.items() for k in leaf_keys(v, f"{prefix}.{sub}")]
    return [prefix]


def lookup(raw: Mapping[str, Any], path: str) -> Any:
    """The value at dotted ``path`` of a raw mapping (None where it is absent)."""
    node: Any = raw
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def check_controller_keys(keys: Any, kinds: tuple[str, ...], raw: Mapping[str, Any], origin: str) -> None:
    """Refuse a ``controller.*`` key in ``keys`` that none of ``kinds`` reads (one line naming it).

    ``origin`` says where the key was set (``--set``, the scenario file, ...).
    """
    for key in sorted(set(keys)):
        if key.startswith("controller.params."):   # a free-form mapping: its own keys are the plug-in's
            key = "controller.params"
        if key == "controller.kind" or field_meta(key) is None:
            continue
        users = registry.users_of(key)
        if not any(registry.kind_of(k).name in users for k in kinds):
            who = ", ".join(kinds)
            raise ScenarioError(key, lookup(raw, key),
                                f"a key that controller.kind {who} reads (set in {origin}; it is read by "
                                f"{', '.join('plug-in kinds' if u == plugins.PLUGIN else u for u in users)} only): remove it or "
                                "choose such a kind")


def check_conditional_keys(keys: Any, c: ControllerKeys, kinds: tuple[str, ...], raw: Mapping[str, Any],
                           origin: str) -> None:
    """Refuse a key in ``keys`` that each of ``kinds`` either does not read or leaves unread with ``c``'s
    other settings (:func:`~actuator_bench.control.registry.controller_keys_unread`), in one line naming the
    setting that makes it read."""
    def unread(key: str, kind: str) -> bool:
        return key not in registry.controller_keys_used(kind) or \
            key in registry.controller_keys_unread(dataclasses.replace(c, kind=kind))

    conditional = registry.conditional_keys()
    for key in sorted(set(keys)):
        if key not in conditional or not kinds or not all(unread(key, k) for k in kinds):
            continue
        setting, value = conditional[key]
        own = registry.kind_of(c.kind).structure.get(setting)
        given: Any = c
        for part in setting.split("."):
            given = getattr(given, part)
        here = given or (f"{own}, {c.kind}'s own" if own else "none")
        raise ScenarioError(key, lookup(raw, key),
                            f"a key controller.kind {', '.join(kinds)} reads with its settings (set in {origin}; it is "
                            f"read only with controller.{setting} {value}, here {here}): remove it or set "
                            f"controller.{setting}={value}")
