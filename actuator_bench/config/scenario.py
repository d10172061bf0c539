"""The scenario: every input of a run, read from YAML, overridden with ``--set``, validated, frozen.

A scenario is read from YAML (a built-in name or a path), overridden with ``--set KEY=VALUE``
(dotted key, YAML-parsed value) and validated in one place. Unknown keys, wrong types, NaN/inf and
out-of-range values raise :class:`~actuator_bench.errors.ScenarioError` naming the key, the value
and what is allowed. Nothing is clipped or ignored. The nominal model's keys default to the plant
**as written** (:data:`NOMINAL_FROM_PLANT`), before any override.

The layer: :mod:`.yamlio` (YAML in and out), :mod:`.sections` (the typed sections and the
:class:`Scenario`), :mod:`.validation` (types, bounds, the checks across keys), :mod:`.keys` (the
controller keys against the kinds that read them), :mod:`.overrides` (``--set``), :mod:`.context` (what
a controller is given) and this module (loading, :func:`scenario_from_dict`, :func:`with_kind`).

Units are SI; torques are referred to the reducer's output shaft unless a name says ``motor``.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> sc = load_scenario("paper_simulation", overrides=["controller.kp=20"])
>>> sc.controller.kp, sc.sim.substeps
(20.0, 2)
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..control import plugins, registry
from ..errors import ScenarioError, did_you_mean
from .keys import check_conditional_keys, check_controller_keys, leaf_keys, lookup
from .overrides import apply_overrides, override_key
from .sections import PlantConfig, Scenario
from .validation import build_section, check_kind, field_type, is_section, validate_cross
from .yamlio import MAX_SCENARIO_BYTES, YAMLInputError, parse_yaml, refuse_bad_text

__all__ = ["Scenario", "load_scenario", "resolve_files", "scenario_from_dict", "read_scenario_source", "builtin_names",
           "with_kind", "key_types", "NOMINAL_FROM_PLANT", "BUILTIN_DIR"]

#: the built-in scenarios (``actuator-bench run NAME``)
BUILTIN_DIR = Path(__file__).parent / "scenarios"

#: the nominal keys and the plant key each one defaults to (as written)
NOMINAL_FROM_PLANT: dict[str, str] = {
    "load_inertia": "load_inertia", "reducer_inertia": "reducer_inertia",
    "motors.rotor_inertia": "motors.rotor_inertia",
    # null in the plant (torque drive, or a dcmotor default): the datasheet default of MOTOR_DEFAULTS
    "motors.resistance": "motors.resistance", "motors.torque_constant": "motors.torque_constant",
    "friction.coulomb": "friction.coulomb", "friction.stiction": "friction.stiction",
    "friction.viscous": "friction.viscous", "friction.stribeck": "friction.equivalent_stribeck",   # LuGre: 1/omega_s
    "backlash.half_width": "backlash.half_width", "backlash.stiffness": "backlash.stiffness",
    # the LuGre beliefs: from a plant with LuGre friction (plant.friction.model: lugre); a plant without
    # these keys leaves the nominal defaults (those of the LuGre plant's defaults)
    "friction.bristle_stiffness": "friction.bristle_stiffness", "friction.bristle_damping": "friction.bristle_damping",
    "friction.stribeck_velocity": "friction.stribeck_velocity",
}


# ---- the nominal model's defaults: the plant as written


_ABSENT = object()


def _fill_nominal(raw: dict[str, Any]) -> None:
    """Write every ``nominal.*`` key the mapping leaves out, from its ``plant`` section as written."""
    nominal = raw.get("nominal")
    if nominal is None:
        nominal = raw["nominal"] = {}
    if not isinstance(nominal, dict):
        return  # refused by the section builder
    plant = build_section(PlantConfig, raw.get("plant"), "plant.")
    for nkey, pkey in NOMINAL_FROM_PLANT.items():
        node = nominal
        parts = nkey.split(".")
        for part in parts[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                node = None  # type: ignore[assignment]
                break
            node = child
        if node is None or parts[-1] in node:
            continue
        value: Any = plant
        for part in pkey.split("."):
            value = getattr(value, part, _ABSENT)
        if value is not _ABSENT and value is not None:   # (a plant without this key: the nominal default stands)
            node[parts[-1]] = value



def builtin_names() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.yaml"))


def _not_found(source: str | Path) -> ScenarioError:
    return ScenarioError("scenario", str(source), "an existing YAML file or a built-in name (" + ", ".join(builtin_names()) + ")",
                         did_you_mean(str(source), builtin_names()))


def read_scenario_source(source: str | Path) -> tuple[dict[str, Any], str]:
    """Raw YAML mapping of a built-in name or a file path, and where it came from.

    A relative ``reference.file`` is made absolute, relative to the file's directory (:func:`resolve_files`).
    Refused, each as one :class:`ScenarioError`: a path that is not a regular file, a file larger
    than :data:`MAX_SCENARIO_BYTES`, binary or non-UTF-8 content (a ``traces.npz`` is named as
    such), YAML the loader refuses (:func:`yaml_load`), an empty document (no keys at all: only
    comments or blank lines), and a top level that is not a mapping. Aliased nodes are copied, so
    an override of one use never changes another.
    """
    path = Path(source)
    try:
        exists = path.exists()
    except (OSError, ValueError):   # e.g. a name too long for the file system, an embedded NUL
        exists = False
    if path.suffix in (".yaml", ".yml") or exists:
        try:
            if not path.is_file():
                raise _not_found(source)
            size = path.stat().st_size
            if size > MAX_SCENARIO_BYTES:
                raise ScenarioError("scenario", str(source), f"a scenario YAML file of at most {MAX_SCENARIO_BYTES} bytes "
                                    f"(this one has {size})")
            data = path.read_bytes()
        except OSError as exc:
            raise ScenarioError("scenario", str(source), f"a readable YAML file ({exc.strerror or exc})") from None
        origin = str(path)
    elif str(source) in builtin_names():
        data = (BUILTIN_DIR / f"{source}.yaml").read_bytes()
        origin = f"built-in:{source}"
    else:
        raise _not_found(source)
    if data[:4] == b"PK\x03\x04":
        raise ScenarioError("scenario", origin, "a scenario YAML file, not a zip archive (a traces.npz is an output of "
                            "`actuator-bench run`, not an input)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError("scenario", origin, f"a UTF-8 text YAML file (byte 0x{data[exc.start]:02x} at offset "
                            f"{exc.start} is not UTF-8: is it a binary file?)") from None
    try:
        raw = parse_yaml(text)
    except YAMLInputError as exc:
        if exc.key is None:
            raise ScenarioError("scenario", origin, exc.expected) from None
        raise ScenarioError(exc.key, exc.value if exc.value is not None else origin, f"{exc.expected} in {origin}") from None
    if raw is None:
        raise ScenarioError("scenario", origin, "a non-empty scenario (an empty scenario, or one with only comments, "
                            "is refused: start from a built-in, e.g. `name: x` plus the keys to change)")
    if not isinstance(raw, dict):
        raise ScenarioError("scenario", origin, f"a YAML mapping of scenario keys at the top level, not a {type(raw).__name__}")
    refuse_bad_text(raw, "")
    return resolve_files(raw, BUILTIN_DIR if origin.startswith("built-in:") else path.parent), origin


def scenario_from_dict(raw: Mapping[str, Any], overrides: list[str] | tuple[str, ...] = (),
                       kinds: tuple[str, ...] | None = None) -> Scenario:
    """Validate a raw mapping (a scenario as written) with ``KEY=VALUE`` overrides into a :class:`Scenario`.

    The nominal model's missing keys are filled from ``raw``'s plant *before* the overrides apply
    (:data:`NOMINAL_FROM_PLANT`; the overrides in the order of :func:`apply_overrides`).
    ``controller.*`` keys the mapping sets must be read by its own ``controller.kind``; those the
    overrides set must be read by the final kind, or by one of ``kinds`` when given (compare and
    sweep run several kinds on one scenario).
    """
    refuse_bad_text(raw, "")
    written = copy.deepcopy(dict(raw))
    ctrl_raw = written.get("controller")
    written_kind = ctrl_raw.get("kind", registry.DEFAULT_KIND) if isinstance(ctrl_raw, Mapping) else registry.DEFAULT_KIND
    file_keys = [k for k in leaf_keys(ctrl_raw, "controller") if k != "controller.kind"] \
        if isinstance(ctrl_raw, Mapping) else []
    _fill_nominal(written)
    apply_overrides(written, overrides)   # their order does not matter
    set_keys: list[str] = []
    for assignment in overrides:
        key = override_key(assignment)
        if key == "controller" or key.startswith("controller."):
            set_keys += [k for k in leaf_keys(lookup(written, key), key) if k != "controller.kind"]
    sc = validate_cross(build_section(Scenario, written, ""))
    if isinstance(written_kind, str) and (written_kind in registry.REGISTRY or plugins.is_import_path(written_kind)):
        check_controller_keys(file_keys, (written_kind,), written, "the scenario, for its controller.kind")
    check_controller_keys(set_keys, kinds if kinds is not None else (sc.controller.kind,), written, "--set")
    if isinstance(written_kind, str) and written_kind == sc.controller.kind:
        check_conditional_keys(file_keys, sc.controller, (written_kind,), written, "the scenario, for its controller.kind")
    check_conditional_keys(set_keys, sc.controller, kinds if kinds is not None else (sc.controller.kind,), written, "--set")
    return sc


def load_scenario(source: str | Path, overrides: list[str] | tuple[str, ...] = (),
                  kinds: tuple[str, ...] | None = None) -> Scenario:
    """Load a built-in scenario by name or a YAML file, apply ``KEY=VALUE`` overrides and validate.

    See :func:`scenario_from_dict` for the nominal defaults and the controller-key checks.
    """
    raw, _ = read_scenario_source(source)
    return scenario_from_dict(raw, overrides, kinds)


def resolve_files(raw: dict[str, Any], base: Path) -> dict[str, Any]:
    """``raw`` with a relative ``reference.file`` made relative to ``base`` (the scenario file's directory);
    the mapping is changed in place and returned. Other values are left to the validation."""
    ref = raw.get("reference")
    if isinstance(ref, dict) and isinstance(ref.get("file"), str) and ref["file"] and not Path(ref["file"]).is_absolute():
        ref["file"] = str((base / ref["file"]).resolve())
    return raw


def with_kind(sc: Scenario, kind: str) -> Scenario:
    """``sc`` with ``controller.kind`` = ``kind``, validated for it (compare runs one scenario per kind).

    A controller section built before a kind was registered gets the registry's present class (the new
    kind's gains sections at their defaults)."""
    c = sc.controller
    cls = registry.controller_config_type()
    if type(c) is not cls:
        names = {f.name for f in dataclasses.fields(cls)}
        c = cls(**{f.name: getattr(c, f.name) for f in dataclasses.fields(c) if f.name in names})
    return check_kind(dataclasses.replace(sc, controller=dataclasses.replace(c, kind=kind)))


def key_types(key: str) -> frozenset[str]:
    """Type names (``float``, ``int``, ``str``, ``bool``, ``section``) a dotted scenario key can hold;
    empty when no section has that key. ``reference.*`` keys are looked up in every reference kind,
    ``plant.friction.*`` keys in every friction model.

    >>> sorted(key_types("plant.friction.coulomb")), sorted(key_types("sim.seed")), sorted(key_types("sim.nope"))
    (['float'], ['int'], [])
    >>> sorted(key_types("plant.friction.bristle_stiffness")), sorted(key_types("plant.friction.model"))
    (['float'], ['str'])
    """
    classes: list[type] = [Scenario]
    out: set[str] = set()
    parts = key.split(".")
    for i, part in enumerate(parts):
        nxt: list[type] = []
        for cls in classes:
            fields = {f.name for f in dataclasses.fields(cls)}
            if part not in fields:
                continue
            f = {g.name: g for g in dataclasses.fields(cls)}[part]
            if "variants" in f.metadata:   # reference kinds, friction models: every variant
                nxt.extend(f.metadata["variants"][1].values())
                continue
            ftype = field_type(cls, f)
            if is_section(ftype):
                nxt.append(ftype)
            elif i == len(parts) - 1:
                out.add(getattr(ftype, "__name__", str(ftype)))
        if i == len(parts) - 1 and nxt:
            out.add("section")
        classes = nxt
    return frozenset(out)
