"""Building the MjModel: models/actuator.xml + a Scenario, through ``mujoco.MjSpec``; calibration of K.

One place builds the model. Every scenario value is written into the spec (no XML string edits); the
backlash limit's ``solreflimit`` is then calibrated from the compiled model so that the static torque
per radian past the edge is exactly the K the scenario asks for. MuJoCo's direct-format limit gives
a static stiffness of I_eff*stiffness/(1 - d) (I_eff = 1/diagApprox of the limit row), so the
calibration reads the compiled model's reference acceleration and regulariser (``efc_aref``,
``efc_R``) at a known penetration and scales the spec value; it then re-checks the rebuilt model.

Variants (for the probes) are built here too, from the same spec:

``run``
    the actuator as simulated by ``actuator-bench run``.
``friction_probe``
    a velocity servo added on the reducer joint: imposes constant velocities (load riding along
    inside the play) so the steady servo torque is the friction alone.
``backlash_probe``
    a stiff position servo holding the reducer joint and a position servo on the slack joint:
    imposes delta_theta quasi-statically so the limit force is the transmitted torque alone.
``motor_probe``
    the friction probe's velocity servo with the motors as configured (dcmotor drives): at a
    constant speed the servo torque with the motors driven minus the servo torque with them off is
    the motors' output torque (the friction, the same at the same speed, cancels).

The motors (``plant.motors.drive``): ideal torque sources (``motor``), or MuJoCo ``dcmotor``
actuators with their electrical constants (:mod:`actuator_bench.plant.drives`); each motor's rotor
inertia is its ``armature``. Passive dcmotor actuators (no control) come after every controlled
actuator, so actuator ids and ctrl indices coincide: the cogging of the motors, and one shorted
winding per motor with a scheduled ``short`` fault. Motors with a scheduled fault have their own
actuator group, so the plant switches them with ``opt.disableactuator``.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> built = build_model(load_scenario("paper_simulation"))
>>> bool(abs(built.backlash_stiffness_measured / 1.0e4 - 1.0) < 1e-9)
True
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from ..config.sections import LugreFrictionConfig, MotorsConfig, Scenario
from . import drives, mjlog
from . import native as passive

Variant = Literal["run", "friction_probe", "backlash_probe", "motor_probe"]

mjlog.install()   # MuJoCo's warnings never write MUJOCO_LOG.TXT into the working directory

#: impedance of the backlash limit (constant over the penetration): small, so the limit is a spring.
LIMIT_IMPEDANCE = 1.0e-4
#: impedance of the frictionloss constraint: as high as MuJoCo allows, so the stuck shaft slips least.
FRICTION_IMPEDANCE = 0.9999
#: velocity-servo gain of the friction probe [N*m*s/rad] (integrated implicitly by implicitfast).
PROBE_KV = 1.0e6
#: actuator group of every motor in the motor-probe variant (the probe switches them off with it)
MOTOR_PROBE_GROUP = 1
#: with an integrator that treats actuator velocity gains explicitly (euler, rk4) the probe's servo
#: gain is this fraction of I_reducer/timestep (h*kv/I = 0.5, inside both stability limits, 2 and
#: 2.79), and the probe adds eq (2) at the target velocity as a feed-forward (see probes.py).
PROBE_KV_EXPLICIT_FRACTION = 0.5

#: sim.integrator -> MuJoCo integrator (every choice the scenario offers; tested on a run and the probes)
_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
}
#: integrators under which an actuator's velocity gain is not part of the implicit update
EXPLICIT_ACTUATOR_INTEGRATORS = frozenset({"euler", "rk4"})


def probe_kv(sc: Scenario) -> float:
    """Velocity gain of the friction probe's servo [N*m*s/rad] (see :data:`PROBE_KV_EXPLICIT_FRACTION`)."""
    if sc.sim.integrator in EXPLICIT_ACTUATOR_INTEGRATORS:
        return PROBE_KV_EXPLICIT_FRACTION * sc.plant.reducer_side_inertia / sc.sim.timestep
    return PROBE_KV


def model_path() -> Path:
    """Path of ``actuator.xml``: ``models/`` of a checkout, or the copy packaged inside the wheel."""
    package = Path(__file__).resolve().parents[1]   # actuator_bench/ (this module is actuator_bench/plant/builder.py)
    for candidate in (package.parent / "models" / "actuator.xml", package / "models" / "actuator.xml"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("actuator.xml not found in ../models (checkout) nor in actuator_bench/models (wheel)")


@dataclass(frozen=True)
class BuiltModel:
    """A compiled model and what the rest of the code needs to address it by name."""

    model: mujoco.MjModel
    variant: str
    #: dof addresses, resolved once from joint names (-1 when the variant has no such joint)
    dof_reducer: int
    dof_slack: int
    #: actuator ids of the motors, in order motor_1..motor_n
    motor_ids: tuple[int, ...]
    #: id of the probe servo actuator (-1 in the run variant)
    probe_actuator: int
    #: calibrated MuJoCo direct-format solreflimit values
    limit_solref: tuple[float, float]
    #: static stiffness [N*m/rad] and damping [N*m*s/rad] of the limit measured on the compiled model
    backlash_stiffness_measured: float
    backlash_damping_measured: float
    #: each motor's true constants (spread drawn), arrays motor_1..motor_n
    constants: drives.MotorConstants | None = None
    #: actuator group of each motor with a scheduled fault ({motor number: group}; others are group 0)
    motor_groups: dict[int, int] = field(default_factory=dict)
    #: the passive shorted-winding actuator of each motor with a scheduled short: {motor: (id, group)}
    short_ids: dict[int, tuple[int, int]] = field(default_factory=dict)
    #: id of the actuator whose activation is the LuGre bristle state z (-1: Tustin friction)
    lugre_actuator: int = -1
    #: first userdata slot of the voltage drive's current limit (native.NUMERIC_CHOPPER; -1: no chopper)
    chopper_slot: int = -1
    #: MuJoCo's warnings while compiling (one line each; the plant quotes them if the run diverges)
    compile_warnings: tuple[str, ...] = ()


def _compile(spec: mujoco.MjSpec, into: list[str]) -> mujoco.MjModel:
    """``spec.compile()``, MuJoCo's compiler warnings (which its bindings raise as ``UserWarning``)
    appended to ``into`` instead of printed; any other warning passes on."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = spec.compile()
    for w in caught:
        if w.category is UserWarning:
            into.append(" ".join(str(w.message).split()))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return m


def _apply_scenario(spec: mujoco.MjSpec, sc: Scenario) -> None:
    p = sc.plant
    spec.option.timestep = sc.sim.timestep
    spec.option.integrator = _INTEGRATORS[sc.sim.integrator]
    spec.option.noslip_iterations = sc.sim.noslip_iterations

    red = spec.joint("reducer")
    red.damping = [p.friction.viscous, 0.0, 0.0]  # linear term only: f = -alpha2 * w
    # Tustin: the breakaway is a frictionloss constraint (it sticks). LuGre: none, the bristle
    # spring holds the shaft (its state actuator is added last, by build_model)
    red.frictionloss = 0.0 if isinstance(p.friction, LugreFrictionConfig) else p.friction.breakaway
    red.solref_friction = [2.0 * sc.sim.timestep, 1.0]
    red.solimp_friction = [FRICTION_IMPEDANCE, FRICTION_IMPEDANCE, 0.001, 0.5, 2.0]

    slack = spec.joint("slack")
    slack.range = [-p.backlash.half_width, p.backlash.half_width]
    slack.solimp_limit = [LIMIT_IMPEDANCE, LIMIT_IMPEDANCE, 0.001, 0.5, 2.0]

    for name, inertia in (("reducer", p.reducer_inertia), ("load", p.load_inertia)):
        body = spec.body(name)
        body.explicitinertial = True
        body.inertia = [inertia, inertia, inertia]

    consts = drives.motor_constants(p.motors)
    groups, _ = _fault_groups(sc)
    existing = {a.name: a for a in spec.actuators}
    for i in range(1, max(p.motors.count, len(existing)) + 1):
        name = f"motor_{i}"
        act = existing.get(name)
        if i > p.motors.count:
            if act is not None:
                spec.delete(act)
            geom = spec.geom(name)
            if geom is not None:
                spec.delete(geom)
            continue
        if act is None:
            act = spec.add_actuator(name=name, target="reducer", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_motor()
        act.gear = [p.gear_ratio, 0, 0, 0, 0, 0]
        act.ctrllimited = True
        if p.motors.is_dcmotor:
            _set_dcmotor(act, p.motors, consts, i - 1)
        else:
            act.ctrlrange = [-p.motors.peak_torque, p.motors.peak_torque]
        act.armature = consts.rotor_inertia[i - 1]
        act.group = groups.get(i, 0)


def _set_dcmotor(act: mujoco.MjsActuator, mo: MotorsConfig, consts: drives.MotorConstants, j: int,
                 passive_short: bool = False) -> None:
    """Motor ``j`` (0-based) as a MuJoCo dcmotor with its true constants (Kt != Ke through the
    equivalent circuit of :func:`actuator_bench.plant.drives.dcmotor_parameters`).

    current drive: input ``ff`` (the set point Kt*I* in torque units) with the on-board controller's
    Vmax = supply voltage, set point limited to Kt*I_limit, torque saturation Kt*I_limit; voltage
    drive: input ``voltage`` limited to +-supply voltage, no torque saturation: its winding current
    is limited by the drive lowering the terminal voltage (the chopper of
    :mod:`actuator_bench.plant.native`), so the torque is always Kt times the winding current. ``passive_short``: the same winding
    with shorted terminals (``input="none"``), no limit, no rotor inertia (the motor's actuator has it).
    """
    assert mo.inductance is not None and mo.supply_voltage is not None and mo.current_limit is not None
    th = mo.thermal
    par = drives.dcmotor_parameters(float(consts.kt[j]), float(consts.ke[j]), float(consts.resistance[j]),
                                    mo.inductance, th.resistance if th else 0.0, th.capacitance if th else 0.0)
    thermal = [0.0] * 6 if th is None else [par["thermal_resistance"], par["thermal_capacitance"], 0.0,
                                            th.temperature_coefficient, th.reference_temperature, th.ambient]
    kt_lim = float(consts.kt[j]) * mo.current_limit
    if passive_short:
        spec_input, controller, saturation = mujoco.mjtCtrlInput.mjINPUT_NONE, [0.0] * 6, [0.0] * 3
    elif mo.drive == "current":
        spec_input, controller, saturation = mujoco.mjtCtrlInput.mjINPUT_FF, [0.0] * 5 + [mo.supply_voltage], [kt_lim, 0.0, 0.0]
    else:
        spec_input, controller, saturation = mujoco.mjtCtrlInput.mjINPUT_VOLTAGE, [0.0] * 6, [0.0] * 3
    act.set_to_dcmotor(motorconst=[par["motorconst"], 0.0], resistance=par["resistance"], saturation=saturation,
                       inductance=[par["inductance"], 0.0], controller=controller, thermal=thermal,
                       ctrlspec=int(spec_input))
    if passive_short:
        act.ctrllimited = False
    else:
        act.ctrllimited = True
        lim = kt_lim if mo.drive == "current" else mo.supply_voltage
        act.ctrlrange = [-lim, lim]


def _fault_groups(sc: Scenario) -> tuple[dict[int, int], dict[int, int]]:
    """Actuator groups (MuJoCo ``opt.disableactuator`` bits) of the motors with a scheduled fault and
    of the passive short-circuit actuators: {motor number: group}; every other motor is group 0."""
    faulted = sorted({f.motor for f in sc.plant.faults if f.motor is not None})
    shorted = sorted({f.motor for f in sc.plant.faults if f.kind == "short" and f.motor is not None})
    groups = {mot: 1 + r for r, mot in enumerate(faulted)}
    short_groups = {mot: 1 + len(faulted) + r for r, mot in enumerate(shorted)}
    return groups, short_groups


def _add_passive_motor_elements(spec: mujoco.MjSpec, sc: Scenario, consts: drives.MotorConstants) -> None:
    """Passive dcmotor actuators (no control input), added after every controlled actuator so that
    actuator ids and ctrl indices coincide: the motors' cogging (one actuator carrying count x the
    amplitude: all rotors turn together, phase 0) and one shorted winding per motor with a scheduled
    ``short`` fault (disabled through its group until the fault)."""
    mo = sc.plant.motors
    if not mo.is_dcmotor:
        return
    if mo.cogging is not None:
        cog = spec.add_actuator(name="cogging", target="reducer", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        # motorconst 0 disables the electrical branch; a positive resistance is still required
        cog.set_to_dcmotor(motorconst=[0.0, 0.0], resistance=1.0,
                           cogging=[mo.count * mo.cogging.amplitude, float(mo.cogging.poles), 0.0],
                           ctrlspec=int(mujoco.mjtCtrlInput.mjINPUT_NONE))
        cog.gear = [sc.plant.gear_ratio, 0, 0, 0, 0, 0]
        cog.ctrllimited = False
    _, short_groups = _fault_groups(sc)
    for mot, group in short_groups.items():
        act = spec.add_actuator(name=f"motor_{mot}_short", target="reducer", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gear = [sc.plant.gear_ratio, 0, 0, 0, 0, 0]
        _set_dcmotor(act, mo, consts, mot - 1, passive_short=True)
        act.group = group


def _make_variant(spec: mujoco.MjSpec, variant: Variant, sc: Scenario) -> None:
    """Add the probe servos. Joints, inertias and constraints stay those of the run model, so the
    probes measure the very friction and backlash constraints that ``run`` simulates."""
    if variant == "run":
        return
    if variant == "motor_probe":
        for a in spec.actuators:   # faults are not simulated by the probes: all motors in one group
            if a.name.startswith("motor_"):
                a.group = MOTOR_PROBE_GROUP
    if variant in ("friction_probe", "motor_probe"):
        act = spec.add_actuator(name="probe_velocity", target="reducer", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=probe_kv(sc))
        return
    if variant == "backlash_probe":
        p = sc.plant
        i_red = p.reducer_side_inertia
        # hold the output gear: a stiff position servo (natural frequency 0.1/timestep, critically damped)
        kp_hold = i_red * (0.1 / sc.sim.timestep) ** 2
        hold = spec.add_actuator(name="probe_hold", target="reducer", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        hold.set_to_position(kp=kp_hold, kv=2.0 * np.sqrt(kp_hold * i_red))
        # impose delta_theta through a spring of stiffness K, critically damped on the load
        kp = p.backlash.stiffness
        act = spec.add_actuator(name="probe_position", target="slack", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=2.0 * np.sqrt(kp * p.load_inertia))
        return
    raise ValueError(f"variant: expected run, friction_probe, backlash_probe or motor_probe, got {variant!r}")


def _limit_row(data: mujoco.MjData, jnt_slack: int) -> int:
    for i in range(data.nefc):
        if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT and data.efc_id[i] == jnt_slack:
            return i
    raise RuntimeError("backlash limit row not active during calibration")


def _measure_limit(model: mujoco.MjModel, dof_slack: int, qadr_slack: int, jnt_slack: int,
                   half_width: float) -> tuple[float, float]:
    """Static stiffness and damping of the slack limit as the compiled model computes them.

    At a penetration r past the upper edge, at rest, the force the soft constraint settles to is
    aref/R; with a velocity v into the edge, the same quotient grows by D*v.
    """
    data = mujoco.MjData(model)
    r = 1e-3 * half_width
    data.qpos[qadr_slack] = half_width + r
    mujoco.mj_forward(model, data)
    row = _limit_row(data, jnt_slack)
    f_static = abs(data.efc_aref[row] / data.efc_R[row])
    v = 1e-3
    data.qvel[dof_slack] = v
    mujoco.mj_forward(model, data)
    row = _limit_row(data, jnt_slack)
    f_moving = abs(data.efc_aref[row] / data.efc_R[row])
    return f_static / r, (f_moving - f_static) / v


def build_model(sc: Scenario, variant: Variant = "run") -> BuiltModel:
    """Compile the actuator for scenario ``sc`` (and probe ``variant``), with K calibrated."""
    spec = mujoco.MjSpec.from_file(str(model_path()))
    _apply_scenario(spec, sc)
    passive.add_to_spec(spec)
    bl = sc.plant.backlash
    compile_warnings: list[str] = []

    def compile_with(solref: tuple[float, float]) -> mujoco.MjModel:
        spec.joint("slack").solref_limit = [-solref[0], -solref[1]]
        return _compile(spec, compile_warnings)

    # calibration on the run variant; probe variants only add actuators, which leave the limit's
    # effective inertia (dof_invweight0) unchanged - measured again on the final model below.
    m = compile_with((1.0, 1.0))
    jnt = m.joint("slack")
    k_unit, d_unit = _measure_limit(m, int(jnt.dofadr[0]), int(jnt.qposadr[0]), jnt.id, bl.half_width)
    solref = (bl.stiffness / k_unit, bl.damping / d_unit)
    spec.joint("slack").solref_limit = [-solref[0], -solref[1]]
    _make_variant(spec, variant, sc)
    _add_passive_motor_elements(spec, sc, drives.motor_constants(sc.plant.motors))
    fr = sc.plant.friction
    if isinstance(fr, LugreFrictionConfig):   # after every controlled actuator (its own control is unused)
        passive.add_lugre_state(spec, "reducer")
    # the sensor callback also records every actuator's first-substep force (userdata[NUSERDATA:])
    spec.nuserdata = passive.NUSERDATA + len(spec.actuators)
    mo = sc.plant.motors
    # the voltage drive's current limit (a chopper: the native passive callback lowers the terminal voltage)
    chopper = passive.add_chopper(spec, mo.count) if mo.drive == "voltage" else -1
    m = _compile(spec, compile_warnings)
    groups, short_groups = _fault_groups(sc)
    for g in short_groups.values():   # the shorted windings exist only from their fault on
        m.opt.disableactuator |= 1 << g
    jnt = m.joint("slack")
    k_meas, d_meas = _measure_limit(m, int(jnt.dofadr[0]), int(jnt.qposadr[0]), jnt.id, bl.half_width)

    def dof(name: str) -> int:
        try:
            return int(m.joint(name).dofadr[0])
        except KeyError:
            return -1

    # the Stribeck term of eq (2) or the LuGre model, the first-substep force record and the wear
    # integral: native callbacks (passive.py)
    if isinstance(fr, LugreFrictionConfig):
        passive.configure(m, dof("reducer"), dof("slack"), None,
                          (fr.bristle_stiffness, fr.bristle_damping, fr.coulomb, fr.stiction, fr.stribeck_velocity),
                          sc.plant.backlash.wear_rate)
    else:
        passive.configure(m, dof("reducer"), dof("slack"), (fr.stiction, fr.stribeck), None, sc.plant.backlash.wear_rate)
    motor_ids = tuple(m.actuator(f"motor_{i}").id for i in range(1, sc.plant.motors.count + 1))
    consts = drives.motor_constants(mo)
    if chopper >= 0:
        assert mo.current_limit is not None
        passive.configure_chopper(m, chopper, motor_ids, mo.current_limit * consts.kt / consts.ke)
    probe = {"friction_probe": "probe_velocity", "backlash_probe": "probe_position",
             "motor_probe": "probe_velocity"}.get(variant)
    return BuiltModel(
        model=m,
        variant=variant,
        dof_reducer=dof("reducer"),
        dof_slack=dof("slack"),
        motor_ids=motor_ids,
        probe_actuator=m.actuator(probe).id if probe else -1,
        limit_solref=solref,
        backlash_stiffness_measured=k_meas,
        backlash_damping_measured=d_meas,
        constants=consts,
        motor_groups=groups,
        short_ids={mot: (m.actuator(f"motor_{mot}_short").id, g) for mot, g in short_groups.items()},
        lugre_actuator=m.actuator(passive.LUGRE_ACTUATOR).id if isinstance(fr, LugreFrictionConfig) else -1,
        chopper_slot=chopper,
        compile_warnings=tuple(dict.fromkeys(compile_warnings)),
    )
