"""Validation: a raw mapping built into typed sections (types, bounds, choices), then the checks across keys.

:func:`build_section` walks a section's fields: an unknown key is refused with a did-you-mean, a key
that moved (:data:`MOVED_KEYS`) with its new place, every value against its field's type, bounds and
choices (:func:`check_scalar`), sub-sections recursively, a variant section (``reference.kind``,
``plant.friction.model``) by its discriminator. :func:`validate_cross` then checks what involves
several keys: the time base, the envelope MuJoCo and the double range allow, the drives' defaults
and limits, the faults, LuGre's stability at the time step, the reference's peaks, the judge's
windows, and the controller kind (:func:`check_kind`: a plug-in imported, a built-in kind's own checks,
:attr:`actuator_bench.control.base.Kind.check`). Every refusal is one
:class:`~actuator_bench.errors.ScenarioError` naming the key, the value and what is allowed; nothing
is clipped or ignored.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..control import plugins, registry
from ..control.reference import (
    ChirpReference,
    RampReference,
    Reference,
    SineReference,
    StepReference,
    TableReference,
    load_table,
)
from ..errors import ScenarioError, did_you_mean
from ..fields import DBL_MAX, MJ_MAXVAL, MJ_MINVAL, SQRT_DBL_MAX
from .context import context_of
from .sections import (
    MAX_FAULT_GROUPS,
    MAX_FAULTS,
    MOTOR_DEFAULTS,
    MOTOR_FAULTS,
    BacklashConfig,
    LugreFrictionConfig,
    PlantConfig,
    Scenario,
    SimConfig,
    fault_step,
)

__all__ = ["MOVED_KEYS", "SECTION_TYPES", "check_scalar", "build_section", "type_hints", "field_type", "validate_cross",
           "check_kind", "BACKLASH_OMEGA_DT_MAX", "MAX_SUBSTEPS", "MAX_CONTROL_STEPS", "LUGRE_DAMPING_MIN",
           "LUGRE_STEP_RHO_MAX", "MAX_INERTIA_RATIO", "THERMAL_DT_OVER_TAU_MAX", "ELECTRICAL_DT_OVER_TAU_MAX"]

#: keys that used to hold model beliefs and where they live now
MOVED_KEYS: dict[str, str] = {
    "controller.inertia": "nominal.load_inertia",
    "controller.observer.coulomb": "nominal.friction.coulomb",
    "controller.observer.stiction": "nominal.friction.stiction",
    "controller.observer.viscous": "nominal.friction.viscous",
    "controller.observer.stribeck": "nominal.friction.stribeck",
    "controller.observer.inertia": "nominal.load_inertia",
    "controller.observer.stiffness": "nominal.backlash.stiffness",
    "controller.observer.half_width": "nominal.backlash.half_width",
}


def check_scalar(key: str, value: Any, ftype: Any, meta: Mapping[str, Any]) -> Any:
    """``value`` checked against a scalar field of type ``ftype`` with metadata ``meta`` (:func:`actuator_bench.fields.param`);
    returns it (an int given for a float as a float)."""
    if value is None:
        if meta.get("optional"):
            return None
        raise ScenarioError(key, value, "a value (null is not allowed here)")
    tname = ftype if isinstance(ftype, str) else getattr(ftype, "__name__", str(ftype))
    tname = tname.replace(" | None", "").strip()
    if tname == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(key, value, "true or false")
        return value
    if tname == "str":
        if not isinstance(value, str):
            raise ScenarioError(key, value, "a string")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ScenarioError(key, value, "one of " + ", ".join(choices), did_you_mean(value, choices))
        return value
    if tname == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(key, value, "an integer")
        if not -(2 ** 63) <= value < 2 ** 63:   # what numpy and MuJoCo can hold
            raise ScenarioError(key, value, "an integer of magnitude below 2**63")
        out: float | int = value
    elif tname == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(key, value, "a number")
        try:
            out = float(value)
        except OverflowError:   # an integer beyond the float range
            raise ScenarioError(key, value, "a finite number") from None
        if not math.isfinite(out):
            raise ScenarioError(key, value, "a finite number")
    else:  # pragma: no cover - schema bug
        raise TypeError(f"unsupported field type {ftype!r} for {key}")
    lims = [("gt", lambda x, b: x > b, ">"), ("ge", lambda x, b: x >= b, ">="),
            ("lt", lambda x, b: x < b, "<"), ("le", lambda x, b: x <= b, "<=")]
    conds = [f"{sym} {meta[name]:g}" for name, _, sym in lims if meta.get(name) is not None]
    for name, ok, _ in lims:
        bound = meta.get(name)
        if bound is not None and not ok(out, bound):
            unit = meta.get("unit", "")
            unit_txt = f" [{unit}]" if unit and unit != "-" else ""
            raise ScenarioError(key, value, f"a finite {tname} {' and '.join(conds)}{unit_txt}")
    return out


def _title(cls: type) -> str:
    """A section's name in the refusals (``SimConfig`` -> ``Sim``)."""
    return cls.__name__.removesuffix("Config")


def field_type(cls: type, f: dataclasses.Field) -> Any:
    """The type of field ``f`` of section ``cls``: a section's class, a scalar type, or the annotation as it is.

    A field whose metadata holds ``section`` (a callable: the scenario's controller section, whose class is the
    registry's) gets that class.
    """
    if "section" in f.metadata:
        return f.metadata["section"]()
    return type_hints(cls)[f.name]


def is_section(ftype: Any) -> bool:
    """``ftype`` is a section: a dataclass type."""
    return isinstance(ftype, type) and dataclasses.is_dataclass(ftype)


def build_section(cls: type, data: Any, prefix: str, section: str | None = None) -> Any:
    """The section ``cls`` from the raw mapping ``data`` whose keys sit under dotted ``prefix`` (``"plant."``),
    each value checked; refusals name the full key."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ScenarioError(prefix.rstrip(".") or "scenario", data, f"a mapping of {_title(cls)} keys")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k in data:
        if f"{prefix}{k}" in MOVED_KEYS:
            new = MOVED_KEYS[f"{prefix}{k}"]
            raise ScenarioError(f"{prefix}{k}", data[k], f"no such key: model beliefs live in the nominal section now, "
                                                          f"use {new}")
        if k not in fields:
            raise ScenarioError(f"{prefix}{k}", data[k], f"a known key of {section or prefix.rstrip('.') or 'the scenario'}: "
                                + ", ".join(fields), did_you_mean(k, fields, prefix))
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        key = f"{prefix}{name}"
        if name not in data:
            continue
        ftype = field_type(cls, f)
        value = data[name]
        if is_section(ftype):
            # an optional section may be null (absent feature); otherwise a mapping of its keys
            optional_null = value is None and f.metadata.get("optional")
            kwargs[name] = None if optional_null else build_section(ftype, value, key + ".")
        elif (item_cls := _section_list(ftype)) is not None:
            kwargs[name] = _build_list(item_cls, value, key)
        elif "variants" in f.metadata:
            kwargs[name] = _build_variant(value, key, *f.metadata["variants"])
        elif typing.get_origin(ftype) is dict:
            kwargs[name] = _check_mapping(key, value)
        else:
            kwargs[name] = check_scalar(key, value, ftype, f.metadata)
    return cls(**kwargs)


def _check_mapping(key: str, value: Any) -> dict[str, Any]:
    """A free-form YAML mapping (``controller.params``), deep-copied: string keys; numbers (finite),
    strings, booleans, null, lists and mappings of them. null is the empty mapping."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ScenarioError(key, value, "a mapping {name: value, ...} (the plug-in's parameters)")

    def clean(v: Any, k: str) -> Any:
        if isinstance(v, Mapping):
            out = {}
            for sub, item in v.items():
                if not isinstance(sub, str):
                    raise ScenarioError(f"{k}.{sub}", item, "a mapping with string keys")
                out[sub] = clean(item, f"{k}.{sub}")
            return out
        if isinstance(v, (list, tuple)):
            return [clean(item, f"{k}[{i}]") for i, item in enumerate(v)]
        if isinstance(v, float) and not math.isfinite(v):
            raise ScenarioError(k, v, "a finite number (use null for 'none')")
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        raise ScenarioError(k, v, "a number, string, true/false, null, a list or a mapping")

    return clean(value, key)


def _section_list(ftype: Any) -> type | None:
    """The section type of a ``tuple[Section, ...]`` field (a YAML list of mappings), else None."""
    if typing.get_origin(ftype) is tuple:
        args = typing.get_args(ftype)
        if len(args) == 2 and args[1] is Ellipsis and is_section(args[0]):
            return args[0]
    return None


def _build_list(cls: type, data: Any, key: str) -> tuple:
    """A YAML list of ``cls`` mappings; each entry validated with its list index in the key (``key[i].x``)."""
    if data is None:
        return ()
    if not isinstance(data, (list, tuple)):
        raise ScenarioError(key, data, f"a list of {cls.__name__} mappings (or [] for none)")
    return tuple(build_section(cls, item, f"{key}[{i}].") for i, item in enumerate(data))


def _build_variant(data: Any, key: str, disc: str, kinds: dict[str, type], default: str) -> Any:
    """A variant section: the dataclass ``kinds[data[disc]]`` (``default`` when the discriminator is absent); each
    variant has only the keys it uses, so a key of another variant is refused by name."""
    if not isinstance(data, Mapping):
        raise ScenarioError(key, data, f"a mapping with a '{disc}' key")
    kind = data.get(disc, default)
    if not isinstance(kind, str) or kind not in kinds:
        raise ScenarioError(f"{key}.{disc}", kind, "one of " + ", ".join(kinds), did_you_mean(kind, kinds))
    return build_section(kinds[kind], data, key + ".", f"{key} with {disc} {kind}")


_HINTS: dict[type, dict[str, Any]] = {}


def type_hints(cls: type) -> dict[str, Any]:
    """The fields' types of section ``cls``, an optional one (``X | None``) as ``X`` (cached)."""
    if cls not in _HINTS:
        hints = typing.get_type_hints(cls)
        out = {}
        for k, v in hints.items():
            if v is float or v is int or v is str or v is bool or is_section(v):
                out[k] = v
            elif type(None) in typing.get_args(v):
                inner = [a for a in typing.get_args(v) if a is not type(None)]
                out[k] = inner[0] if len(inner) == 1 else v
            else:
                out[k] = v
        _HINTS[cls] = out
    return _HINTS[cls]


def _section_types(cls: type, out: set[type]) -> set[type]:
    out.add(cls)
    for f in dataclasses.fields(cls):
        t = field_type(cls, f)
        item = _section_list(t)
        for sub in ([t] if is_section(t) else []) + ([item] if item is not None else []):
            if sub not in out:
                _section_types(sub, out)
    return out


#: every section class of the scenario of the built-in kinds (the fuzzing strategies walk them)
SECTION_TYPES: frozenset[type] = frozenset(_section_types(Scenario, set()))


# ---- across keys


#: stability bound of the backlash contact mode: omega_n * timestep (semi-implicit Euler diverges near 2;
#: the margin below it is argued with measurements in docs/scenarios.md)
BACKLASH_OMEGA_DT_MAX = 1.5
#: most physics steps per control period (a control period of more is seconds of wall time per sample)
MAX_SUBSTEPS = 1_000_000
#: the most control steps a run may have (about two days of wall time at the measured speed,
#: docs/speed.md); a longer one is refused by the validation, before anything is built
MAX_CONTROL_STEPS = 10 ** 10


#: stability of the LuGre presliding mode J x'' + sigma1 x' + sigma0 x = 0 as the plant integrates
#: it: the bristle force sigma0 z + sigma1 dz/dt is taken from the state at the start of the step
#: and z is advanced with the velocity at the start of the step (explicit), the joint damper alpha2
#: is implicit. Its 2x2 step matrix (Jury criterion) is stable iff sigma1 + alpha2 > sigma0*dt (the
#: explicit bristle spring needs damping) and (2*sigma1*dt - sigma0*dt^2)/J < 4 (both edges checked
#: on the plant: docs/plant.md). Margins: a factor 1.5 and 3.2 of 4.
LUGRE_DAMPING_MIN = 1.5
LUGRE_STEP_RHO_MAX = 3.2
#: integrators whose step evaluates the activation rate once, at the start of the step: the LuGre
#: bristle update (the exact step over it) is defined for them; rk4 combines four stage rates
#: (how far that is off: docs/plant.md)
_ONE_PASS_INTEGRATORS = ("implicitfast", "implicit", "euler", "discrete")


#: the largest acceleration plant.offset alone may give the inertia it acts on [rad/s^2]: 1e-3 x mjMAXVAL, so
#: that the other torques of a period (drive, friction, the play's spring) cannot carry it past mjMAXVAL
OFFSET_ACCELERATION_MAX = 1e-3 * MJ_MAXVAL


def _validate_offset(p: PlantConfig) -> None:
    """``plant.offset`` alone must not accelerate the axis past :data:`OFFSET_ACCELERATION_MAX` [rad/s^2] (it acts on
    the reducer side, and on the load too when there is no play)."""
    inertia = p.reducer_side_inertia + (0.0 if p.backlash.enabled else p.load_inertia)
    if _too_big(abs(p.offset) / inertia, OFFSET_ACCELERATION_MAX):
        raise ScenarioError("plant.offset", p.offset, f"|offset| <= {OFFSET_ACCELERATION_MAX * inertia:.4g} N*m (alone it "
                            f"would accelerate the inertia it acts on, {inertia:.4g} kg*m^2, beyond "
                            f"{OFFSET_ACCELERATION_MAX:g} rad/s^2, 1e-3 x MuJoCo's mjMAXVAL)")


def _validate_rigid(p: PlantConfig) -> None:
    """Without play (``plant.backlash.enabled: false``) the other backlash keys act on nothing: refused unless at their
    defaults."""
    if p.backlash.enabled:
        return
    for f in dataclasses.fields(BacklashConfig):
        value = getattr(p.backlash, f.name)
        if f.name != "enabled" and value != f.default:
            raise ScenarioError(f"plant.backlash.{f.name}", value, f"its default {f.default!r} with plant.backlash.enabled "
                                "false (no play: the slack joint is removed, the key would act on nothing)")


def _validate_friction_and_wear(sim: SimConfig, p: PlantConfig, i_red: float) -> None:
    """LuGre checks: a supported integrator; the bristle mode integrable at the timestep."""
    f = p.friction
    if isinstance(f, LugreFrictionConfig) and sim.integrator not in _ONE_PASS_INTEGRATORS:
        raise ScenarioError("plant.friction.model", "lugre", f"sim.integrator one of {', '.join(_ONE_PASS_INTEGRATORS)} "
                            f"(got {sim.integrator}: its stages would mix the exact bristle step)")
    if isinstance(f, LugreFrictionConfig):
        h, s0 = sim.timestep, f.bristle_stiffness
        lo = LUGRE_DAMPING_MIN * s0 * h - f.viscous                    # sigma1 >= lo
        hi = (LUGRE_STEP_RHO_MAX * i_red + s0 * h * h) / (2.0 * h)     # sigma1 <= hi
        why = (f"the explicit bristle force at dt = {h:g} s on J = {i_red:.4g} kg*m^2 (reducer + rotors): "
               f"sigma1 + alpha2 >= {LUGRE_DAMPING_MIN:g}*sigma0*dt and (2*sigma1*dt - sigma0*dt^2)/J <= {LUGRE_STEP_RHO_MAX:g}")
        if lo > hi:
            s0_max = (LUGRE_STEP_RHO_MAX * i_red + 2.0 * f.viscous * h) / ((2.0 * LUGRE_DAMPING_MIN - 1.0) * h * h)
            raise ScenarioError("plant.friction.bristle_stiffness", s0,
                                f"<= {s0_max:.4g} N*m/rad for {why}; or lower sim.timestep")
        if not lo <= f.bristle_damping <= hi:
            raise ScenarioError("plant.friction.bristle_damping", f.bristle_damping,
                                f"in [{max(lo, 0.0):.4g}, {hi:.4g}] N*m*s/rad at sigma0 = {s0:g} for {why}; "
                                "or lower sim.timestep")


#: largest load_inertia / reducer-side inertia: MuJoCo factors the two-joint mass matrix from the load
#: up, so the reducer's pivot is (I_r + I_load) - I_load, off by about eps*I_load/I_r (measured, the
#: reducer's acceleration under a known torque: 2e-7 off at a ratio of 1e10, 1e-4 at 1e12, 1.6e-2 at
#: 1e14, 11 % at 1e16 and MuJoCo's mjWARN_INERTIA; README "Scenarios")
MAX_INERTIA_RATIO = 1.0e12
#: the winding's thermal time constant R_th*C_th over the physics step: MuJoCo steps the temperature
#: explicitly, which diverges once sim.timestep/(R_th*C_th) passes 2 (measured: 1.92 runs, 2.56
#: diverges); the same margin as :data:`BACKLASH_OMEGA_DT_MAX`
THERMAL_DT_OVER_TAU_MAX = 1.5
#: sim.timestep over the winding's electrical time constant L/R: MuJoCo's current step stays stable far
#: past 2 but not without end (measured, 1 s of paper_simulation on the voltage drive at 0.5 ms:
#: h*R/L = 1.5e9 and 5.5e11 run, 1.5e12 diverges at 0.5 s, 1.5e14 at 0.06 s); a factor 5 below
ELECTRICAL_DT_OVER_TAU_MAX = 1.0e11


def _too_big(x: float, limit: float) -> bool:
    """``x`` is not a finite number <= ``limit`` (NaN and inf included)."""
    return not abs(x) <= limit


def _validate_envelope(sc: Scenario) -> None:
    """The plant's derived quantities that MuJoCo or the model builder computes stay inside the double
    range and MuJoCo's limits (:data:`MJ_MINVAL`, :data:`MJ_MAXVAL`): each refusal names the key and
    its usable range given the others. Products are formed with ``*`` (inf, never OverflowError)."""
    p, h = sc.plant, sc.sim.timestep
    n, mo = p.motors.count, p.motors
    g = p.gear_ratio
    if not g * g <= DBL_MAX:
        raise ScenarioError("plant.gear_ratio", g, f"<= {SQRT_DBL_MAX:.4g} (gear_ratio^2, by which the rotors are "
                            "reflected, must be a finite double)")
    for where, rotor in (("plant", mo.rotor_inertia), ("nominal", sc.nominal.motors.rotor_inertia)):
        if not n * rotor * g * g <= DBL_MAX:
            raise ScenarioError("plant.gear_ratio", g, f"<= {math.sqrt(DBL_MAX / (n * rotor)):.4g} with {n} motors of "
                                f"{where}.motors.rotor_inertia = {rotor:g} kg*m^2 (their reflected inertia "
                                "count*rotor_inertia*gear_ratio^2 must be a finite double)")
    i_r = p.reducer_inertia + n * mo.rotor_inertia * g * g
    if not i_r <= DBL_MAX:
        raise ScenarioError("plant.reducer_inertia", p.reducer_inertia, "a reducer-side inertia (with the reflected "
                            f"rotors, {n * mo.rotor_inertia * g * g:.4g} kg*m^2) that is a finite double")
    if p.load_inertia > MAX_INERTIA_RATIO * i_r:
        raise ScenarioError("plant.load_inertia", p.load_inertia,
                            f"<= {MAX_INERTIA_RATIO * i_r:.4g} kg*m^2, {MAX_INERTIA_RATIO:.0e} x the reducer-side inertia "
                            f"{i_r:.4g} kg*m^2 (reducer + rotors reflected): MuJoCo's factorisation of the mass matrix "
                            "loses the reducer's inertia beyond that ratio; raise plant.reducer_inertia instead")
    # the probes' servos on the reducer: I_r*(0.1/h)^2 (backlash probe), I_r/h (explicit friction probe)
    if not i_r * (0.1 / h) * (0.1 / h) <= DBL_MAX:
        raise ScenarioError("plant.reducer_inertia", p.reducer_inertia,
                            f"a reducer-side inertia <= {DBL_MAX / ((0.1 / h) * (0.1 / h)):.4g} kg*m^2 at sim.timestep = "
                            f"{h:g} s (the probe's holding servo gain I_r*(0.1/h)^2 must be a finite double)")
    c = sc.controller
    if c.gains_referred_to == "motor":
        for key, gain in (("controller.kp", c.kp), ("controller.kd", c.kd)):
            if not gain * g * g <= DBL_MAX:
                raise ScenarioError(key, gain, f"<= {DBL_MAX / (g * g):.4g} with gains_referred_to motor and gear_ratio "
                                    f"{g:g} (the output-shaft gain, gain*gear_ratio^2, must be a finite double)")
    lim = n * mo.peak_torque * g
    if not lim <= DBL_MAX:
        raise ScenarioError("plant.motors.torque_limit", mo.torque_limit,
                            f"a total output torque count*torque_limit*gear_ratio that is a finite double "
                            f"(<= {DBL_MAX / (n * g):.4g} N*m)")


def _validate_drive_envelope(sc: Scenario) -> None:
    """After the drive's defaults are filled: the drive's peak torque cannot accelerate the reducer past
    MuJoCo's :data:`MJ_MAXVAL` [rad/s^2]; the largest drive input the controller can send (its
    command is clipped at the output torque limit) stays below it too; the dcmotor's equivalent
    circuit (:func:`actuator_bench.plant.drives.dcmotor_parameters`) keeps every value MuJoCo divides by
    at or above :data:`MJ_MINVAL`; the thermal time constant is integrable at the timestep."""
    p, h = sc.plant, sc.sim.timestep
    mo, n, g = p.motors, p.motors.count, p.gear_ratio
    i_r = p.reducer_side_inertia
    peak = mo.peak_torque
    acc = n * peak * g / i_r
    # (the ideal torque drive is left to the run: its limit is only the clip of the controller's
    # command, and a command that drives the reducer past mjMAXVAL ends as a one-line divergence;
    # a dcmotor's saturation is compiled into MuJoCo and its winding reaches it on its own)
    if mo.is_dcmotor and _too_big(acc, MJ_MAXVAL):
        key = "plant.motors.current_limit"   # the saturation torque_constant*current_limit
        bound = MJ_MAXVAL * i_r / (n * g)
        raise ScenarioError(key, getattr(mo, key.rsplit(".", 1)[1]),
                            f"a saturation torque_constant*current_limit <= {bound:.4g} N*m (motor side; here "
                            f"{peak:.4g}): the {n} motors at "
                            f"gear_ratio {g:g} would accelerate the reducer-side inertia {i_r:.4g} kg*m^2 beyond "
                            f"mjMAXVAL = {MJ_MAXVAL:g} rad/s^2, which MuJoCo reports as an instability")
    if mo.is_dcmotor and mo.cogging is not None:
        cog = n * mo.cogging.amplitude * g / i_r
        if _too_big(cog, MJ_MAXVAL):
            raise ScenarioError("plant.motors.cogging.amplitude", mo.cogging.amplitude,
                                f"<= {MJ_MAXVAL * i_r / (n * g):.4g} N*m (the cogging of the {n} motors would accelerate "
                                f"the reducer beyond mjMAXVAL = {MJ_MAXVAL:g} rad/s^2)")
    nm = sc.nominal.motors
    if mo.drive == "voltage":
        ctrl = peak * nm.resistance / nm.torque_constant
        if _too_big(ctrl, MJ_MAXVAL):
            raise ScenarioError("nominal.motors.resistance", nm.resistance,
                                f"<= {MJ_MAXVAL * nm.torque_constant / peak:.4g} Ohm (the terminal voltage the controller "
                                f"asks for at the torque limit, R*torque_limit/Kt, must stay <= mjMAXVAL = {MJ_MAXVAL:g} V, "
                                "the largest control MuJoCo accepts)")
    elif mo.drive == "current":
        assert mo.torque_constant is not None
        ctrl = peak / nm.torque_constant * mo.torque_constant
        if _too_big(ctrl, MJ_MAXVAL):
            raise ScenarioError("nominal.motors.torque_constant", nm.torque_constant,
                                f">= {peak * mo.torque_constant / MJ_MAXVAL:.4g} N*m/A (the current set point at the torque "
                                f"limit, times the true Kt, must stay <= mjMAXVAL = {MJ_MAXVAL:g}, the largest control "
                                "MuJoCo accepts)")
    if not mo.is_dcmotor:
        return
    assert mo.torque_constant is not None and mo.resistance is not None and mo.inductance is not None
    kt, ke = mo.torque_constant, mo.ke
    s_ = ke / kt   # the equivalent circuit's factor (drives.dcmotor_parameters)
    circuit = [("plant.motors.back_emf_constant", ke, ke, "V*s/rad", "the dcmotor's motor constant K' = Ke"),
               ("plant.motors.resistance", mo.resistance, mo.resistance * s_, "Ohm", "its resistance R' = R*Ke/Kt")]
    if mo.inductance > 0 and not mo.inductance * ELECTRICAL_DT_OVER_TAU_MAX >= h * mo.resistance:
        raise ScenarioError("plant.motors.inductance", mo.inductance,
                            f"0 (algebraic current) or >= {h * mo.resistance / ELECTRICAL_DT_OVER_TAU_MAX:.4g} H at "
                            f"resistance {mo.resistance:g} Ohm (sim.timestep*R/L must stay <= "
                            f"{ELECTRICAL_DT_OVER_TAU_MAX:.0e}: MuJoCo's step of a stiffer winding current diverges)")
    th = mo.thermal
    if th is not None:
        circuit += [("plant.motors.thermal.resistance", th.resistance, th.resistance * s_, "K/W",
                     "its thermal resistance R_th*Ke/Kt"),
                    ("plant.motors.thermal.capacitance", th.capacitance, th.capacitance / s_, "J/K",
                     "its thermal capacitance C_th*Kt/Ke")]
    for key, value, seen, unit, what in circuit:
        if not MJ_MINVAL <= seen <= DBL_MAX:
            raise ScenarioError(key, value, f"a value that makes {what} = {seen:.4g} {unit} a finite number >= "
                                f"mjMINVAL = {MJ_MINVAL:g} (MuJoCo clamps or divides by it)")
    if th is not None:
        tau = th.resistance * th.capacitance
        if not tau * THERMAL_DT_OVER_TAU_MAX >= h:
            raise ScenarioError("plant.motors.thermal.capacitance", th.capacitance,
                                f">= {h / (THERMAL_DT_OVER_TAU_MAX * th.resistance):.4g} J/K at thermal resistance "
                                f"{th.resistance:g} K/W (MuJoCo steps the winding temperature explicitly: "
                                f"sim.timestep/(R_th*C_th) must stay <= {THERMAL_DT_OVER_TAU_MAX:g}; it diverges past 2)")


def _reference_peaks(ref: Reference, duration: float) -> list[tuple[str, Any, str, float]]:
    """(key, its value, quantity, bound on it) of the reference's peak |theta_d| [rad], |omega_d| [rad/s]
    and |alpha_d| [rad/s^2] over [0, duration] (closed forms; products with ``*``: inf, not OverflowError)."""
    two_pi = 2.0 * math.pi
    if isinstance(ref, SineReference):
        w = two_pi * ref.frequency
        a = abs(ref.amplitude)
        return [("reference.amplitude", ref.amplitude, "|offset| + |amplitude| [rad]", abs(ref.offset) + a),
                ("reference.frequency", ref.frequency, "amplitude*2*pi*frequency [rad/s]", a * w),
                ("reference.frequency", ref.frequency, "amplitude*(2*pi*frequency)^2 [rad/s^2]", a * w * w)]
    if isinstance(ref, StepReference):
        return [("reference.amplitude", ref.amplitude, "|offset| + |amplitude| [rad]", abs(ref.offset) + abs(ref.amplitude))]
    if isinstance(ref, RampReference):
        run = max(0.0, duration - ref.start)
        return [("reference.slope", ref.slope, "|offset| + |slope|*(sim.duration - start) [rad]",
                 abs(ref.offset) + abs(ref.slope) * run),
                ("reference.slope", ref.slope, "|slope| [rad/s]", abs(ref.slope))]
    if isinstance(ref, ChirpReference):
        a = abs(ref.amplitude)
        fkey = "reference.f1" if ref.f1 >= ref.f0 else "reference.f0"
        w = two_pi * max(ref.f0, ref.f1)
        rate = two_pi * abs(ref.f1 - ref.f0) / ref.sweep_time
        return [("reference.amplitude", ref.amplitude, "|offset| + |amplitude| [rad]", abs(ref.offset) + a),
                (fkey, getattr(ref, fkey.split(".")[1]), "amplitude*2*pi*max(f0, f1) [rad/s]", a * w),
                (fkey, getattr(ref, fkey.split(".")[1]),
                 "amplitude*((2*pi*max(f0, f1))^2 + 2*pi*|f1 - f0|/sweep_time) [rad/s^2]", a * (w * w + rate))]
    if isinstance(ref, TableReference):   # (the file's refusals: load_table)
        tt, qq = load_table(ref.file)
        slope = float(np.max(np.abs(np.diff(qq) / np.diff(tt))))
        return [("reference.file", ref.file, "largest |position| [rad]", float(np.max(np.abs(qq)))),
                ("reference.file", ref.file, "largest |slope| between rows [rad/s]", slope)]
    return []


def _validate_reference(sc: Scenario) -> None:
    """The load follows the reference: its peak angle, velocity and acceleration must stay within
    MuJoCo's :data:`MJ_MAXVAL` (a larger qpos, qvel or qacc is reported as an instability)."""
    for key, value, what, peak in _reference_peaks(sc.reference, sc.sim.duration):
        if _too_big(peak, MJ_MAXVAL):
            raise ScenarioError(key, value, f"a reference whose {what} stays <= mjMAXVAL = {MJ_MAXVAL:g} (here "
                                f"{peak:.4g}: the load would leave the range MuJoCo accepts)")


def validate_cross(sc: Scenario) -> Scenario:
    """Checks that involve several keys (the module docstring); returns ``sc`` with the drive's defaults filled."""
    sim = sc.sim
    ratio = sim.control_period / sim.timestep
    if not ratio <= MAX_SUBSTEPS + 0.5:   # also inf: a denormal timestep
        raise ScenarioError("sim.control_period", sim.control_period,
                            f"at most {MAX_SUBSTEPS} physics steps of sim.timestep = {sim.timestep:g} s per control period")
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ScenarioError("sim.control_period", sim.control_period,
                            f"a whole multiple (>= 1) of sim.timestep = {sim.timestep:g} s")
    if sim.duration < sim.control_period:
        raise ScenarioError("sim.duration", sim.duration, f"at least one control period ({sim.control_period:g} s)")
    if not sim.duration / sim.control_period <= MAX_CONTROL_STEPS:   # also inf (1e308 s, a denormal period)
        raise ScenarioError("sim.duration", sim.duration,
                            f"at most {MAX_CONTROL_STEPS * sim.control_period:g} s ({MAX_CONTROL_STEPS:.0e} control steps "
                            f"of sim.control_period = {sim.control_period:g} s)")
    if sim.timestep < MJ_MINVAL:   # (a smaller one with a duration of more than a few steps is refused above)
        raise ScenarioError("sim.timestep", sim.timestep, f"a finite float >= mjMINVAL = {MJ_MINVAL:g} s (MuJoCo's smallest "
                            "time constant; the friction constraint's is 2*timestep)")
    _validate_envelope(sc)
    p = sc.plant
    i_red = p.reducer_side_inertia
    _validate_rigid(p)
    _validate_offset(p)
    i_eff = i_red * p.load_inertia / (i_red + p.load_inertia)   # the two inertias against each other
    k_max = (BACKLASH_OMEGA_DT_MAX / sim.timestep) * (BACKLASH_OMEGA_DT_MAX / sim.timestep) * i_eff  # inf, not OverflowError
    if p.backlash.enabled and p.backlash.stiffness > k_max:
        raise ScenarioError("plant.backlash.stiffness", p.backlash.stiffness,
                            f"<= {k_max:.4g} N*m/rad for sim.timestep = {sim.timestep:g} s (the gear-contact mode "
                            f"sqrt(K/I_eff), I_eff = {i_eff:.4g} kg*m^2, times the timestep must stay <= "
                            f"{BACKLASH_OMEGA_DT_MAX:g}); lower sim.timestep for a stiffer mesh")
    sc = _validate_motors(sc)
    _validate_drive_envelope(sc)
    _validate_faults(sc)
    _validate_friction_and_wear(sim, p, i_red)
    _validate_reference(sc)
    if sc.metrics.settle >= sim.duration:
        raise ScenarioError("metrics.settle", sc.metrics.settle, f"less than sim.duration = {sim.duration:g} s")
    nyquist = 0.5 / sim.control_period
    if not sc.metrics.chatter_cutoff_hz < nyquist:
        raise ScenarioError("metrics.chatter_cutoff_hz", sc.metrics.chatter_cutoff_hz,
                            f"below the Nyquist frequency 0.5/sim.control_period = {nyquist:g} Hz (above it no chatter "
                            "can be measured, and it would never be judged)")
    return check_kind(sc)


_ELECTRICAL_KEYS = ("resistance", "torque_constant", "back_emf_constant", "inductance", "supply_voltage",
                    "current_limit", "cogging", "thermal")


def _validate_motors(sc: Scenario) -> Scenario:
    """The drive's keys: refuse the electrical ones with the torque drive, fill the dcmotor defaults,
    and make torque_limit and current_limit agree (torque_limit = torque_constant * current_limit)."""
    mo = sc.plant.motors
    key = "plant.motors."
    if not mo.is_dcmotor:
        for name in _ELECTRICAL_KEYS:
            if getattr(mo, name) is not None:
                raise ScenarioError(key + name, getattr(mo, name),
                                    "null: it is used only by plant.motors.drive = current or voltage (drive is torque)")
        if mo.spread is not None:
            for name in ("torque_constant", "resistance"):
                if getattr(mo.spread, name) != 0.0:
                    raise ScenarioError(f"{key}spread.{name}", getattr(mo.spread, name),
                                        "0: the ideal torque drive has no electrical constants (drive is torque)")
        filled = dataclasses.replace(mo, torque_limit=mo.peak_torque)
    else:
        fills: dict[str, Any] = {k: v for k, v in MOTOR_DEFAULTS.items() if getattr(mo, k) is None and k != "current_limit"}
        kt = mo.torque_constant if mo.torque_constant is not None else MOTOR_DEFAULTS["torque_constant"]
        if mo.back_emf_constant is None:
            fills["back_emf_constant"] = kt
        if mo.current_limit is None:
            fills["current_limit"] = (mo.torque_limit / kt) if mo.torque_limit is not None else MOTOR_DEFAULTS["current_limit"]
        i_lim = mo.current_limit if mo.current_limit is not None else fills["current_limit"]
        if mo.torque_limit is None:
            fills["torque_limit"] = kt * i_lim
        elif abs(mo.torque_limit - kt * i_lim) > 1e-9 * kt * i_lim:
            raise ScenarioError(key + "current_limit", mo.current_limit,
                                f"torque_limit/torque_constant = {mo.torque_limit / kt:.6g} A (plant.motors.torque_limit = "
                                f"{mo.torque_limit:g} N*m is given: with a dcmotor drive the peak torque is "
                                f"torque_constant*current_limit; give one of the two)")
        filled = dataclasses.replace(mo, **fills)
    if filled != mo:
        sc = dataclasses.replace(sc, plant=dataclasses.replace(sc.plant, motors=filled))
    return sc


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def _validate_faults(sc: Scenario) -> None:
    """Each scheduled fault names what it acts on and carries a value exactly when its kind needs one."""
    faults = sc.plant.faults
    if len(faults) > MAX_FAULTS:
        raise ScenarioError("plant.faults", f"{len(faults)} entries", f"at most {MAX_FAULTS} faults")
    n = sc.plant.motors.count
    T, n_control = sc.sim.control_period, sc.sim.n_control
    for i, f in enumerate(faults):
        key = f"plant.faults[{i}]."
        if fault_step(f.time, T) >= n_control:   # it would never start: refused, not silently dropped
            raise ScenarioError(key + "time", f.time, f"at most {(n_control - 1) * T:.9g} s, the last control step of "
                                f"sim.duration = {sc.sim.duration:g} s (a fault that never starts is no fault)")
        if f.kind in MOTOR_FAULTS:
            if f.sensor is not None:
                raise ScenarioError(key + "sensor", f.sensor,
                                    f"null: {_article(f.kind)} {f.kind} fault acts on a motor (give motor)")
            if f.motor is None or f.motor > n:
                raise ScenarioError(key + "motor", f.motor, f"a motor number 1..{n} (plant.motors.count)")
            if f.kind == "short" and not sc.plant.motors.is_dcmotor:
                raise ScenarioError(key + "kind", f.kind, "open or weak with plant.motors.drive = torque: a short "
                                    "brakes by back-EMF, which needs a dcmotor drive (current or voltage)")
        else:
            if f.motor is not None:
                raise ScenarioError(key + "motor", f.motor,
                                    f"null: {_article(f.kind)} {f.kind} fault acts on an encoder (give sensor)")
            if f.sensor is None:
                raise ScenarioError(key + "sensor", f.sensor, "load or motor (the encoder that fails)")
        if f.kind in ("open", "short", "dropout"):
            if f.value is not None:
                raise ScenarioError(key + "value", f.value, f"null: {_article(f.kind)} {f.kind} fault takes no value")
        elif f.value is None:
            raise ScenarioError(key + "value", f.value, {"weak": "a factor 0 < value <= 1 on Kt and Ke (open for none)",
                                                          "stuck": "the constant reading [rad]",
                                                          "offset": "the offset added to the reading [rad]",
                                                          "spike": "the one-sample offset added to the reading [rad]"}[f.kind])
        elif f.kind == "weak" and not 0.0 < f.value <= 1.0:
            raise ScenarioError(key + "value", f.value, "a factor 0 < value <= 1 on Kt and Ke (open for none)")
        elif _too_big(f.value, MJ_MAXVAL):
            raise ScenarioError(key + "value", f.value, f"a finite number of magnitude <= mjMAXVAL = {MJ_MAXVAL:g} rad "
                                "(the largest angle MuJoCo accepts)")
    faulted = {f.motor for f in faults if f.motor is not None}
    shorted = {f.motor for f in faults if f.kind == "short"}
    if len(faulted) + len(shorted) > MAX_FAULT_GROUPS:
        raise ScenarioError("plant.faults", f"{len(faulted)} faulted motors, {len(shorted)} shorted",
                            f"at most {MAX_FAULT_GROUPS} faulted plus shorted motors (MuJoCo actuator groups 1..30)")


def check_kind(sc: Scenario) -> Scenario:
    """Validate ``controller.kind`` for ``sc``: a plug-in is imported now (a failure is one
    :class:`~actuator_bench.control.plugins.PluginError` line) and a file path made absolute; a registered kind's
    own checks run on the scenario's controller context (:attr:`actuator_bench.control.base.Kind.check`)."""
    kind = sc.controller.kind
    kinds = list(registry.REGISTRY)
    if kind not in registry.REGISTRY:
        if not plugins.is_plugin_kind(kind):
            eps = plugins.entry_point_names()
            raise ScenarioError("controller.kind", kind, "one of " + ", ".join(kinds) + ", a plug-in "
                                "package.module:Name or path/to/file.py:Name, or an installed entry point of group "
                                f"{plugins.GROUP} ({', '.join(eps) if eps else 'none installed'})",
                                did_you_mean(kind, [*kinds, *eps]))
        canonical = plugins.canonical_kind(kind)
        plugins.resolve(canonical)
        if canonical != kind:
            sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind=canonical))
        return sc
    registry.REGISTRY[kind].check(context_of(sc))
    return sc
