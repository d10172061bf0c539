"""The nominal model: what the controller's designer believes of the plant (the ``nominal`` section).

The only model values a controller, an observer or a tuner may use (they reach it through
:class:`~actuator_bench.control.base.ControllerContext`). Each key defaults to the matching ``plant``
value of the scenario **as written**, before any ``--set`` or sweep override
(:data:`actuator_bench.config.scenario.NOMINAL_FROM_PLANT`): changing the plant never changes what the
controller believes; only ``nominal.*`` keys do. SI units, output shaft unless a name says motor.

Example
-------
>>> NominalModel().reducer_side_inertia(gear_ratio=50.0, motor_count=6)   # 0.01 + 6*1.42e-5*50^2
0.223
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..fields import MJ_MINVAL, param

__all__ = ["MOTOR_DEFAULTS", "NominalMotors", "NominalFriction", "NominalBacklash", "NominalModel"]

#: datasheet-like defaults of the DC motor drives (a 48 V, 150 W class brush motor with the existing
#: rotor inertia 1.42e-5 kg*m^2): Kt = Ke = 0.06 N*m/A, R = 1.1 Ohm, L = 0.33 mH (L/R = 0.3 ms), 48 V
#: supply, 10 A current limit -> stall torque at the limit Kt*I = 0.6 N*m (the torque drive's peak), no-load
#: speed V/Ke = 800 rad/s at the motor = 16 rad/s on the output (gear 50); the reasoning is in docs/plant.md, Drives. The plant's
#: dcmotor drives start from them (config.sections.MotorsConfig), and so does the nominal model's drive conversion.
MOTOR_DEFAULTS: dict[str, float] = {"resistance": 1.1, "torque_constant": 0.06, "inductance": 3.3e-4,
                                    "supply_voltage": 48.0, "current_limit": 10.0}


@dataclass(frozen=True)
class NominalMotors:
    """The motors as the designer believes them."""

    rotor_inertia: float = param(1.42e-5, "kg*m^2", "rotor inertia of one motor, motor side", ge=0)
    resistance: float = param(MOTOR_DEFAULTS["resistance"], "Ohm", "terminal resistance R the drive conversion assumes "
                              "(voltage drive: V = R*tau_motor/Kt)", gt=0)
    torque_constant: float = param(MOTOR_DEFAULTS["torque_constant"], "N*m/A", "torque constant Kt the drive conversion "
                                   "assumes (current drive: I* = tau_motor/Kt)", gt=0)


@dataclass(frozen=True)
class NominalFriction:
    """Eq (2) as the designer believes it (output shaft)."""

    coulomb: float = param(8.0, "N*m", "alpha0 of eq (2)", ge=0)
    stiction: float = param(1.5, "N*m", "alpha1 of eq (2)", ge=0)
    viscous: float = param(16.0, "N*m*s/rad", "alpha2 of eq (2)", ge=0)
    stribeck: float = param(10.0, "s/rad", "beta of eq (2)", ge=0)
    bristle_stiffness: float = param(1.0e5, "N*m/rad", "sigma0 of the LuGre model (the lugre observer)", gt=0)
    bristle_damping: float = param(300.0, "N*m*s/rad", "sigma1 of the LuGre model (the lugre observer)", ge=0)
    stribeck_velocity: float = param(0.1, "rad/s", "omega_s of LuGre's g(w) = alpha0 + alpha1*exp(-(w/omega_s)^2)", gt=0)

    @property
    def breakaway(self) -> float:
        """alpha0 + alpha1 [N*m]."""
        return self.coulomb + self.stiction


@dataclass(frozen=True)
class NominalBacklash:
    """The gear play as the designer believes it."""

    half_width: float = param(0.01, "rad", "j0 (the dead-zone observer's initial estimate; >= 1e-15, as the plant's)",
                              ge=MJ_MINVAL, le=1.0)
    stiffness: float = param(1.0e4, "N*m/rad", "K of eq (3)/(25)/(34)", gt=0)


@dataclass(frozen=True)
class NominalModel:
    """The nominal model: the only model values a controller or observer may use.

    Each key defaults to the matching ``plant`` value of the scenario **as written** (the file or
    built-in, before any ``--set`` or sweep override): changing the plant never changes what the
    controller believes; only ``nominal.*`` keys do.
    """

    load_inertia: float = param(10.77, "kg*m^2", "I of eq (1)/(42) (> 1e-15, as the plant's)", gt=MJ_MINVAL)
    reducer_inertia: float = param(0.01, "kg*m^2", "output gear inertia before the backlash (> 1e-15, as the plant's)",
                                   gt=MJ_MINVAL)
    motors: NominalMotors = field(default_factory=NominalMotors)
    friction: NominalFriction = field(default_factory=NominalFriction)
    backlash: NominalBacklash = field(default_factory=NominalBacklash)

    def reducer_side_inertia(self, gear_ratio: float, motor_count: int) -> float:
        """Reducer output gear plus the reflected rotors, count*J_rotor*gear_ratio^2 [kg*m^2]."""
        return self.reducer_inertia + motor_count * self.motors.rotor_inertia * gear_ratio ** 2
