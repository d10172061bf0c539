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

Example
-------
>>> from actuator_bench.scenario import load_scenario
>>> built = build_model(load_scenario("paper_simulation"))
>>> bool(abs(built.backlash_stiffness_measured / 1.0e4 - 1.0) < 1e-9)
True
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from . import passive
from .scenario import Scenario

Variant = Literal["run", "friction_probe", "backlash_probe"]

#: impedance of the backlash limit (constant over the penetration): small, so the limit is a spring.
LIMIT_IMPEDANCE = 1.0e-4
#: impedance of the frictionloss constraint: as high as MuJoCo allows, so the stuck shaft slips least.
FRICTION_IMPEDANCE = 0.9999
#: velocity-servo gain of the friction probe [N*m*s/rad] (integrated implicitly by implicitfast).
PROBE_KV = 1.0e6

_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


def model_path() -> Path:
    """Path of ``actuator.xml``: ``models/`` of a checkout, or the copy packaged inside the wheel."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "models" / "actuator.xml", here / "models" / "actuator.xml"):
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


def _apply_scenario(spec: mujoco.MjSpec, sc: Scenario) -> None:
    p = sc.plant
    spec.option.timestep = sc.sim.timestep
    spec.option.integrator = _INTEGRATORS[sc.sim.integrator]
    spec.option.noslip_iterations = sc.sim.noslip_iterations

    red = spec.joint("reducer")
    red.damping = [p.friction.viscous, 0.0, 0.0]  # linear term only: f = -alpha2 * w
    red.frictionloss = p.friction.breakaway
    red.solref_friction = [2.0 * sc.sim.timestep, 1.0]
    red.solimp_friction = [FRICTION_IMPEDANCE, FRICTION_IMPEDANCE, 0.001, 0.5, 2.0]

    slack = spec.joint("slack")
    slack.range = [-p.backlash.half_width, p.backlash.half_width]
    slack.solimp_limit = [LIMIT_IMPEDANCE, LIMIT_IMPEDANCE, 0.001, 0.5, 2.0]

    for name, inertia in (("reducer", p.reducer_inertia), ("load", p.load_inertia)):
        body = spec.body(name)
        body.explicitinertial = True
        body.inertia = [inertia, inertia, inertia]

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
        act.ctrlrange = [-p.motors.torque_limit, p.motors.torque_limit]
        act.armature = p.motors.rotor_inertia


def _make_variant(spec: mujoco.MjSpec, variant: Variant, sc: Scenario) -> None:
    """Add the probe servos. Joints, inertias and constraints stay those of the run model, so the
    probes measure the very friction and backlash constraints that ``run`` simulates."""
    if variant == "run":
        return
    if variant == "friction_probe":
        act = spec.add_actuator(name="probe_velocity", target="reducer", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=PROBE_KV)
        return
    if variant == "backlash_probe":
        p = sc.plant
        i_red = p.reducer_inertia + p.motors.count * p.motors.rotor_inertia * p.gear_ratio ** 2
        # hold the output gear: a stiff position servo (natural frequency 0.1/timestep, critically damped)
        kp_hold = i_red * (0.1 / sc.sim.timestep) ** 2
        hold = spec.add_actuator(name="probe_hold", target="reducer", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        hold.set_to_position(kp=kp_hold, kv=2.0 * np.sqrt(kp_hold * i_red))
        # impose delta_theta through a spring of stiffness K, critically damped on the load
        kp = p.backlash.stiffness
        act = spec.add_actuator(name="probe_position", target="slack", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp, kv=2.0 * np.sqrt(kp * p.load_inertia))
        return
    raise ValueError(f"variant: expected run, friction_probe or backlash_probe, got {variant!r}")


def _limit_row(model: mujoco.MjModel, data: mujoco.MjData, jnt_slack: int) -> int:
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
    row = _limit_row(model, data, jnt_slack)
    f_static = abs(data.efc_aref[row] / data.efc_R[row])
    v = 1e-3
    data.qvel[dof_slack] = v
    mujoco.mj_forward(model, data)
    row = _limit_row(model, data, jnt_slack)
    f_moving = abs(data.efc_aref[row] / data.efc_R[row])
    return f_static / r, (f_moving - f_static) / v


def build_model(sc: Scenario, variant: Variant = "run") -> BuiltModel:
    """Compile the actuator for scenario ``sc`` (and probe ``variant``), with K calibrated."""
    spec = mujoco.MjSpec.from_file(str(model_path()))
    _apply_scenario(spec, sc)
    passive.add_to_spec(spec)
    bl = sc.plant.backlash

    def compile_with(solref: tuple[float, float]) -> mujoco.MjModel:
        spec.joint("slack").solref_limit = [-solref[0], -solref[1]]
        return spec.compile()

    # calibration on the run variant; probe variants only add actuators, which leave the limit's
    # effective inertia (dof_invweight0) unchanged - measured again on the final model below.
    m = compile_with((1.0, 1.0))
    jnt = m.joint("slack")
    k_unit, d_unit = _measure_limit(m, int(jnt.dofadr[0]), int(jnt.qposadr[0]), jnt.id, bl.half_width)
    solref = (bl.stiffness / k_unit, bl.damping / d_unit)
    spec.joint("slack").solref_limit = [-solref[0], -solref[1]]
    _make_variant(spec, variant, sc)
    m = spec.compile()
    jnt = m.joint("slack")
    k_meas, d_meas = _measure_limit(m, int(jnt.dofadr[0]), int(jnt.qposadr[0]), jnt.id, bl.half_width)

    def dof(name: str) -> int:
        try:
            return int(m.joint(name).dofadr[0])
        except KeyError:
            return -1

    # the Stribeck term of eq (2) and the first-substep force record: native callbacks (passive.py)
    passive.configure(m, dof("reducer"), dof("slack"), sc.plant.friction.stiction, sc.plant.friction.stribeck)
    passive.install()
    motor_ids = tuple(m.actuator(f"motor_{i}").id for i in range(1, sc.plant.motors.count + 1))
    probe = {"friction_probe": "probe_velocity", "backlash_probe": "probe_position"}.get(variant)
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
    )
