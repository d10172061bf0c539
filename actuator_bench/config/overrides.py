"""The ``--set KEY=VALUE`` language: dotted keys, YAML-parsed values, applied to a raw scenario mapping.

The result does not depend on the order of the overrides (:func:`apply_overrides`): ``reference.kind``
and ``plant.friction.model`` first, a key given twice or together with one of its sub-keys refused.
:func:`nominal_overrides` turns a ``nominal:`` YAML file (``actuator-bench identify``'s ``nominal.yaml``)
into such overrides.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from .keys import leaf_keys, lookup
from .sections import FRICTION_MODELS
from .yamlio import MAX_SCENARIO_BYTES, YAMLInputError, parse_yaml, refuse_bad_text, yaml_load, yaml_text

__all__ = ["apply_overrides", "nominal_overrides", "override_key"]


#: the key applied before every other ``--set``: a new kind replaces the reference section
_KIND_KEY = "reference.kind"
#: applied first too: a new friction model keeps the shared alpha's and drops the old model's own keys
_MODEL_KEY = "plant.friction.model"


def _split_assignment(assignment: str) -> tuple[str, Any]:
    if not isinstance(assignment, str) or "=" not in assignment:
        raise ScenarioError("--set", assignment, "KEY=VALUE with a dotted key, e.g. plant.friction.coulomb=6.0")
    key, text = assignment.split("=", 1)
    key = key.strip()
    if not key or any(not part.strip() for part in key.split(".")):
        raise ScenarioError("--set", assignment, "a dotted key such as sim.duration")
    key = ".".join(part.strip() for part in key.split("."))
    value = yaml_load(text, key) if text.strip() else None
    return key, value


def _assign(raw: dict[str, Any], key: str, value: Any) -> None:
    if key == _KIND_KEY and isinstance(raw.get("reference"), dict) and raw["reference"].get("kind", "sine") != value:
        # a new kind starts a fresh reference section: the old kind's keys mean nothing for it
        raw["reference"] = {}
    plant = raw.get("plant")
    friction = plant.get("friction") if isinstance(plant, dict) else None
    if key == _MODEL_KEY and isinstance(friction, dict) and isinstance(value, str) and value in FRICTION_MODELS \
            and friction.get("model", "tustin") != value:
        # a new friction model keeps the shared keys (alpha0, alpha1, alpha2), not the old model's own
        keep = {f.name for f in dataclasses.fields(FRICTION_MODELS[value])}
        for k in [k for k in friction if k not in keep]:
            del friction[k]
    node = raw
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = {}
            node[part] = child
        if not isinstance(child, dict):
            raise ScenarioError(".".join(parts[: i + 1]), child, "a mapping (cannot set a sub-key of a scalar)")
        node = child
    node[parts[-1]] = value


def apply_overrides(raw: dict[str, Any], assignments: Sequence[str]) -> None:
    """Apply ``KEY=VALUE`` overrides to a raw scenario mapping, in place; the result does not
    depend on their order.

    ``reference.kind`` and ``plant.friction.model`` are applied first (a new kind starts from its
    defaults, a new friction model from the shared alpha's), then the others in the order given. A
    key given twice, or a key together with one of its sub-keys (``sim`` and ``sim.duration``), is
    refused: which one wins would depend on the order. So
    ``--set reference.frequency=1 --set reference.kind=step`` is refused in either order (a step
    has no frequency).

    >>> raw = {"reference": {"kind": "sine", "frequency": 0.2}}
    >>> apply_overrides(raw, ["reference.amplitude=2", "reference.kind=step"])
    >>> raw
    {'reference': {'kind': 'step', 'amplitude': 2}}
    """
    pairs = [_split_assignment(a) for a in assignments]
    keys = [k for k, _ in pairs]
    for i, k in enumerate(keys):
        for j, other in enumerate(keys):
            if i == j:
                continue
            if k == other and i < j:
                raise ScenarioError(k, assignments[j], f"each key set once (also set by {assignments[i]!r})")
            if other.startswith(k + "."):
                raise ScenarioError(other, assignments[j],
                                    f"a key not also set as part of {k} ({assignments[i]!r}); set one of them")
    # stable: the reference kind and the friction model first, the rest as given
    for k, v in sorted(pairs, key=lambda kv: kv[0] not in (_KIND_KEY, _MODEL_KEY)):
        _assign(raw, k, v)


def nominal_overrides(path: str | Path) -> list[str]:
    """``nominal.KEY=VALUE`` overrides from a YAML file whose top level is a ``nominal:`` mapping (e.g. the
    ``nominal.yaml`` of ``actuator-bench identify``); refused in one line if it is not one.

    They are validated like any ``--set`` (an unknown nominal key names itself).
    """
    p = Path(path)
    try:
        if not p.is_file():
            raise ScenarioError("--nominal", str(path), "an existing YAML file with a nominal: mapping")
        if p.stat().st_size > MAX_SCENARIO_BYTES:
            raise ScenarioError("--nominal", str(path), f"a YAML file of at most {MAX_SCENARIO_BYTES} bytes")
        text = p.read_bytes().decode("utf-8-sig")
    except (OSError, ValueError) as exc:   # unreadable; not UTF-8 (binary); a path the OS refuses
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError("--nominal", str(path), f"a readable UTF-8 YAML file with a nominal: mapping "
                            f"({type(exc).__name__})") from None
    try:
        raw = parse_yaml(text)
    except YAMLInputError as exc:
        raise ScenarioError(f"nominal.{exc.key}" if exc.key and exc.key != "nominal" and not exc.key.startswith("nominal.")
                            else exc.key or "--nominal", exc.value if exc.value is not None else str(path),
                            f"{exc.expected} in {path}") from None
    refuse_bad_text(raw, "")
    if not isinstance(raw, dict) or set(raw) != {"nominal"} or not isinstance(raw["nominal"], dict):
        raise ScenarioError("--nominal", str(path), "a YAML file whose only top-level key is nominal: (a mapping)")
    return [f"{k}={yaml_text(v)}" for k in leaf_keys(raw["nominal"], "nominal") for v in [lookup(raw, k)]]



def override_key(assignment: str) -> str:
    """The dotted key of a ``KEY=VALUE`` override (its parts stripped)."""
    return ".".join(part.strip() for part in assignment.split("=", 1)[0].split("."))
