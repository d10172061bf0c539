"""The typed sections of a scenario: frozen dataclasses, each key with its unit, meaning and bounds.

The time base (:class:`SimConfig`), the plant (:class:`PlantConfig` and its motors, friction model,
backlash, ratings and faults), the judge's thresholds (:class:`MetricsConfig`), what a run stores
(:class:`RecordConfig`), and the :class:`Scenario` that composes them with the sections the controller
side owns: the sensors (:class:`~actuator_bench.control.sensors.SensorsConfig`), the reference
(:mod:`actuator_bench.control.reference`), the controller with its kinds' gains
(:data:`~actuator_bench.control.registry.ControllerConfig`) and the nominal model
(:class:`~actuator_bench.control.nominal.NominalModel`). A ``*Config`` is a section of the scenario; the
runtime objects (the plant's :class:`~actuator_bench.plant.stepper.Plant`, the judge's metrics) keep
their own names. Units are SI; torques are referred to the reducer's output shaft unless a name says
``motor``. Loading and validation: :mod:`actuator_bench.config.scenario`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from ..control import registry
from ..control.nominal import MOTOR_DEFAULTS, NominalModel
from ..control.reference import REFERENCE_KINDS, Reference, SineReference
from ..control.registry import ControllerConfig
from ..control.sensors import SensorsConfig
from ..fields import MJ_MINVAL, param
from .yamlio import dump_section

__all__ = ["SimConfig", "MOTOR_DEFAULTS", "TORQUE_LIMIT_DEFAULT", "DRIVES", "DCMOTOR_DRIVES", "CoggingConfig",
           "ThermalConfig", "SpreadConfig", "MotorsConfig", "FrictionConfig", "LugreFrictionConfig", "FrictionModel",
           "FRICTION_MODELS", "BacklashConfig", "MOTOR_FAULTS", "SENSOR_FAULTS", "MAX_FAULTS", "MAX_FAULT_GROUPS",
           "fault_step", "FaultConfig", "RatingsConfig", "PlantConfig", "MetricsConfig", "RecordConfig", "Scenario"]


@dataclass(frozen=True)
class SimConfig:
    """Time base and solver settings."""

    duration: float = param(20.0, "s", "simulated time", gt=0)
    timestep: float = param(0.0005, "s", "physics step (MuJoCo opt.timestep; >= mjMINVAL = 1e-15 s, checked after the step "
                            "counts)", gt=0, le=0.01)
    control_period: float = param(0.001, "s", "controller and sensor sample period; a whole multiple of timestep", gt=0)
    integrator: str = param("implicitfast", "-", "MuJoCo integrator",
                            choices=("implicitfast", "implicit", "euler", "rk4", "discrete"))
    seed: int = param(0, "-", "seed of the sensor noise generator", ge=0)
    noslip_iterations: int = param(2, "-", "MuJoCo noslip post-solver iterations (removes frictionloss creep)", ge=0, le=1000)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return int(round(self.control_period / self.timestep))

    @property
    def n_control(self) -> int:
        """Number of control periods (samples) in the run."""
        return int(math.floor(self.duration / self.control_period + 1e-9))



# ---- the motors (MOTOR_DEFAULTS, the datasheet-like defaults of the dcmotor drives, live with the nominal model)

#: peak motor torque of the ideal torque drive when plant.motors.torque_limit is not given [N*m]
TORQUE_LIMIT_DEFAULT = 0.6
DRIVES = ("torque", "current", "voltage")
#: the drives whose motors are MuJoCo dcmotor actuators (electrical model)
DCMOTOR_DRIVES = ("current", "voltage")


@dataclass(frozen=True)
class CoggingConfig:
    """Cogging torque of each motor, amplitude*sin(poles*theta_motor) (MuJoCo dcmotor ``cogging``)."""

    amplitude: float = param(0.005, "N*m", "cogging torque amplitude of one motor, motor side", gt=0)
    poles: int = param(8, "-", "cogging cycles per motor revolution", ge=1, le=10000)


@dataclass(frozen=True)
class ThermalConfig:
    """One-node winding thermal model of each motor (MuJoCo dcmotor ``thermal``): R(T) = R*(1 + tc*(T - T_ref))."""

    resistance: float = param(6.5, "K/W", "thermal resistance winding -> ambient", gt=0)
    capacitance: float = param(10.0, "J/K", "thermal capacitance of the winding", gt=0)
    temperature_coefficient: float = param(0.0039, "1/K", "temperature coefficient of the winding resistance (copper 0.0039; "
                                           "<= 1: every metal is below 0.01, and a steeper R(T) makes the current step stiff)",
                                           ge=0, le=1.0)
    reference_temperature: float = param(25.0, "degC", "temperature at which plant.motors.resistance holds", ge=-273.15)
    ambient: float = param(25.0, "degC", "ambient temperature, and the winding's at t = 0", ge=-273.15)


@dataclass(frozen=True)
class SpreadConfig:
    """Per-motor manufacturing spread: each motor's constant = nominal*(1 + sd*z), z ~ N(0, 1)."""

    torque_constant: float = param(0.0, "-", "relative standard deviation of Kt (Ke follows the same draw)", ge=0, le=0.2)
    resistance: float = param(0.0, "-", "relative standard deviation of R", ge=0, le=0.2)
    rotor_inertia: float = param(0.0, "-", "relative standard deviation of the rotor inertia", ge=0, le=0.2)
    seed: int = param(0, "-", "seed of the spread's own generator (numpy default_rng)", ge=0)


@dataclass(frozen=True)
class MotorsConfig:
    """The six (``count``) DC motors driving the reducer input and their drives.

    ``drive: torque`` is an ideal torque source per motor (the paper's plant); ``current`` and
    ``voltage`` make each motor a MuJoCo ``dcmotor`` with the electrical keys below (null = the
    datasheet-like defaults of :data:`MOTOR_DEFAULTS`; refused with the torque drive).
    """

    count: int = param(6, "-", "number of motors on the reducer input", ge=1, le=64)
    rotor_inertia: float = param(1.42e-5, "kg*m^2", "rotor inertia of one motor, motor side", ge=0)
    torque_limit: float | None = param(None, "N*m", "peak torque of one motor, motor side (default 0.6; with a dcmotor "
                                       "drive torque_constant*current_limit)", gt=0, optional=True)
    drive: str = param("torque", "-", "torque: ideal torque source; current: current-controlled drive; voltage: raw "
                       "terminal voltage", choices=DRIVES)
    resistance: float | None = param(None, "Ohm", "terminal resistance R (dcmotor drives; >= mjMINVAL = 1e-15: MuJoCo "
                                     "clamps a smaller one)", ge=MJ_MINVAL, optional=True)
    torque_constant: float | None = param(None, "N*m/A", "torque constant Kt (dcmotor drives)", gt=0, optional=True)
    back_emf_constant: float | None = param(None, "V*s/rad", "back-EMF constant Ke (default = torque_constant, equal in SI)",
                                            gt=0, optional=True)
    inductance: float | None = param(None, "H", "terminal inductance L (0 = algebraic current; dcmotor drives)", ge=0,
                                     optional=True)
    supply_voltage: float | None = param(None, "V", "drive supply voltage: the terminal voltage is limited to +-this",
                                         gt=0, optional=True)
    current_limit: float | None = param(None, "A", "drive current limit (default torque_limit/torque_constant, else 10 A)",
                                        gt=0, optional=True)
    cogging: CoggingConfig | None = param(None, "-", "cogging torque (null = none; dcmotor drives)", optional=True)
    thermal: ThermalConfig | None = param(None, "-", "winding thermal model (null = constant R; dcmotor drives)", optional=True)
    spread: SpreadConfig | None = param(None, "-", "per-motor spread of the constants (null = identical motors)", optional=True)

    @property
    def peak_torque(self) -> float:
        """Peak torque of one motor, motor side [N*m] (torque_limit once validated)."""
        return TORQUE_LIMIT_DEFAULT if self.torque_limit is None else self.torque_limit

    @property
    def is_dcmotor(self) -> bool:
        """The motors are MuJoCo dcmotor actuators (drive current or voltage)."""
        return self.drive in DCMOTOR_DRIVES

    @property
    def ke(self) -> float:
        """Back-EMF constant Ke [V*s/rad] (validated dcmotor drive)."""
        assert self.back_emf_constant is not None
        return self.back_emf_constant

    @property
    def no_load_speed(self) -> float:
        """No-load motor speed at the supply voltage, V/Ke [rad/s] (validated dcmotor drive)."""
        assert self.supply_voltage is not None
        return self.supply_voltage / self.ke


@dataclass(frozen=True)
class FrictionConfig:
    """Tustin friction of eq (2) on the reducer output shaft: F = (a0 + a1 e^(-b|w|) + a2 |w|) sign(w).

    Asymmetric (``coulomb_negative``/``viscous_negative`` given): a0 = Fc+ = ``coulomb`` and a2 = Fv+ =
    ``viscous`` for w > 0, Fc- and Fv- for w < 0, F(w) = -Fc- + Fv-*w there (the EMPS asymmetric model).
    F is then its symmetric part (Fc and Fv the means of the two directions: MuJoCo's frictionloss and
    damping) plus a constant (Fc+ - Fc-)/2 and (Fv+ - Fv-)/2*|w|, the native passive callback's; that
    constant also acts at rest, which puts the breakaway at Fc+ + a1 forward and -(Fc- + a1) backward.
    """

    model: str = param("tustin", "-", "friction model: tustin (eq 2) | lugre (LuGre, bristle dynamics)", choices=("tustin",))
    coulomb: float = param(8.0, "N*m", "alpha0 of eq (2), Coulomb level", ge=0)
    stiction: float = param(1.5, "N*m", "alpha1 of eq (2), stiction excess (breakaway = alpha0 + alpha1)", ge=0)
    viscous: float = param(16.0, "N*m*s/rad", "alpha2 of eq (2)", ge=0)
    stribeck: float = param(10.0, "s/rad", "beta of eq (2), inverse Stribeck velocity", ge=0)
    coulomb_negative: float | None = param(None, "N*m", "Coulomb level for negative velocity (null: coulomb, symmetric); "
                                           "given, coulomb is the positive-velocity level (asymmetric friction)", ge=0,
                                           optional=True)
    viscous_negative: float | None = param(None, "N*m*s/rad", "viscous coefficient for negative velocity (null: viscous, "
                                           "symmetric); given, viscous is the positive-velocity one", ge=0, optional=True)

    @property
    def breakaway(self) -> float:
        """Breakaway torque alpha0 + alpha1 [N*m] (positive direction)."""
        return self.coulomb + self.stiction

    @property
    def asymmetric(self) -> bool:
        """The two directions differ (``coulomb_negative`` or ``viscous_negative`` given and unequal)."""
        return self.coulomb_bias != 0.0 or self.viscous_bias != 0.0

    @property
    def coulomb_mean(self) -> float:
        """(Fc+ + Fc-)/2 [N*m]: the symmetric Coulomb part (coulomb when symmetric)."""
        neg = self.coulomb if self.coulomb_negative is None else self.coulomb_negative
        return 0.5 * (self.coulomb + neg) if neg != self.coulomb else self.coulomb

    @property
    def viscous_mean(self) -> float:
        """(Fv+ + Fv-)/2 [N*m*s/rad]: the symmetric viscous part (viscous when symmetric)."""
        neg = self.viscous if self.viscous_negative is None else self.viscous_negative
        return 0.5 * (self.viscous + neg) if neg != self.viscous else self.viscous

    @property
    def coulomb_bias(self) -> float:
        """(Fc+ - Fc-)/2 [N*m]: F - (its symmetric part) is this constant plus viscous_bias*|w| in both directions."""
        return 0.0 if self.coulomb_negative is None else 0.5 * (self.coulomb - self.coulomb_negative)

    @property
    def viscous_bias(self) -> float:
        """(Fv+ - Fv-)/2 [N*m*s/rad] (see :attr:`coulomb_bias`)."""
        return 0.0 if self.viscous_negative is None else 0.5 * (self.viscous - self.viscous_negative)

    @property
    def equivalent_stribeck(self) -> float:
        """beta of eq (2) [s/rad]: the Tustin curve a compensator assuming eq (2) is given by default."""
        return self.stribeck


@dataclass(frozen=True)
class LugreFrictionConfig:
    """LuGre friction on the reducer output shaft (Canudas de Wit, Olsson, Astrom, Lischinsky 1995).

    Bristle state z [rad]: dz/dt = w - sigma0 |w| z / g(w), g(w) = a0 + a1 exp(-(w/w_s)^2),
    F = sigma0 z + sigma1 dz/dt + a2 w (laws.lugre_*; the native callback in plant/csrc/passive.c).

    Defaults (datasheet-like, for the built-in actuator): sigma0 = 1e5 N*m/rad puts the bristle
    deflection at breakaway, (a0 + a1)/sigma0, at 9.5e-5 rad (presliding displacements of geared
    drives are 1e-5..1e-3 rad); sigma1 = 300 N*m*s/rad is 2*sqrt(sigma0*J) with J = 0.223 kg*m^2 the
    reducer inertia with the six rotors reflected (critical damping of the bristle mode, 670 rad/s);
    w_s = 0.1 rad/s = 1/beta of the Tustin default (both Stribeck terms are down to 1/e there).
    """

    model: str = param("lugre", "-", "friction model: tustin (eq 2) | lugre (LuGre, bristle dynamics)", choices=("lugre",))
    coulomb: float = param(8.0, "N*m", "alpha0, Coulomb level (g at high speed); > 0: g divides dz/dt", gt=0)
    stiction: float = param(1.5, "N*m", "alpha1, stiction excess (breakaway = alpha0 + alpha1 = g(0))", ge=0)
    viscous: float = param(16.0, "N*m*s/rad", "alpha2 = sigma2, viscous coefficient", ge=0)
    bristle_stiffness: float = param(1.0e5, "N*m/rad", "sigma0, bristle stiffness: presliding slope dF/dx at rest", gt=0)
    bristle_damping: float = param(300.0, "N*m*s/rad", "sigma1, bristle damping (~2*sqrt(sigma0*J): critical on the reducer)",
                                   ge=0)
    stribeck_velocity: float = param(0.1, "rad/s", "omega_s of g(w) = a0 + a1*exp(-(w/omega_s)^2)", gt=0)

    @property
    def breakaway(self) -> float:
        """Breakaway level g(0) = alpha0 + alpha1 [N*m] (the steady-state friction as w -> 0)."""
        return self.coulomb + self.stiction

    @property
    def equivalent_stribeck(self) -> float:
        """beta of eq (2) [s/rad] a compensator assuming eq (2) is given by default: 1/omega_s."""
        return 1.0 / self.stribeck_velocity


FrictionModel = FrictionConfig | LugreFrictionConfig
FRICTION_MODELS: dict[str, type] = {"tustin": FrictionConfig, "lugre": LugreFrictionConfig}


@dataclass(frozen=True)
class BacklashConfig:
    """Dead zone of half-width j0 between reducer output and load, elastic past its edges (section II.C).

    With ``wear_rate`` k_w > 0 the half-width grows during a run as dj0/dt = k_w*|C|*|w_reducer|
    (Archard: wear volume ~ load x sliding distance); ``half_width`` is then its value at t = 0.
    """

    half_width: float = param(0.01, "rad", "j0: half of the total play 2*j0 (at t = 0 when the gear wears; >= 1e-15 rad: a "
                              "smaller play is below a double's resolution of the load angle)", ge=MJ_MINVAL, le=1.0)
    stiffness: float = param(1.0e4, "N*m/rad", "K: torque per radian past the edge", gt=0)
    damping: float = param(0.0, "N*m*s/rad", "contact damping past the edge (0 = the paper's pure spring)", ge=0)
    wear_rate: float = param(0.0, "rad/(N*m*rad)", "k_w of dj0/dt = k_w*|C|*|w_reducer| (Archard wear; 0 = no wear)", ge=0)
    enabled: bool = param(True, "-", "false: no play at all: the slack joint is removed and the load is fixed to the reducer "
                          "output (one rigid axis); the other backlash keys must then keep their defaults")


MOTOR_FAULTS = ("open", "short", "weak")
SENSOR_FAULTS = ("dropout", "stuck", "offset", "spike")
#: at most this many scheduled faults (the fault_active trace is a bitmask)
MAX_FAULTS = 30
#: faulted motors + shorted motors each need a MuJoCo actuator group (1..30)
MAX_FAULT_GROUPS = 30


def fault_step(time: float, control_period: float) -> int:
    """The first control step k with k*control_period >= time (to 1e-9 of a period): when a fault
    scheduled at ``time`` [s] takes effect (:mod:`actuator_bench.plant.faults`)."""
    return max(0, math.ceil(time / control_period - 1e-9))


@dataclass(frozen=True)
class FaultConfig:
    """One scheduled fault, active from the first control step at or after ``time`` (never told to the controller).

    Motor faults (``motor`` = 1..count): ``open`` the winding produces no torque; ``short`` the
    terminals are shorted, the motor brakes by its back-EMF (dcmotor drives); ``weak`` Kt and Ke x
    ``value`` (0 < value <= 1). Encoder faults (``sensor`` = load | motor): ``dropout`` holds the last reading; ``stuck``
    reads ``value`` [rad]; ``offset`` adds ``value`` [rad]; ``spike`` adds ``value`` [rad] to one sample.
    """

    time: float = param(0.0, "s", "when the fault starts", ge=0)
    kind: str = param("open", "-", "fault kind", choices=MOTOR_FAULTS + SENSOR_FAULTS)
    motor: int | None = param(None, "-", "motor number 1..count (motor faults)", ge=1, optional=True)
    sensor: str | None = param(None, "-", "encoder (sensor faults)", choices=("load", "motor"), optional=True)
    value: float | None = param(None, "-", "weak: factor on Kt and Ke [-]; stuck: reading [rad]; offset, spike: added [rad]",
                                optional=True)


@dataclass(frozen=True)
class RatingsConfig:
    """Datasheet limits the judge checks a run against (they never act on the physics)."""

    gear_peak_torque: float | None = param(None, "N*m", "peak torque the gear train may transmit, |C| (default 2 x the drive's "
                                           "total output torque limit)", gt=0, optional=True)
    motor_speed: float = param(1000.0, "rad/s", "maximum permissible motor speed, motor shaft (~9500 rpm: a 150 W brushed DC "
                                               "motor's limit)", gt=0)


# ---- the plant: motors, reducer with friction, backlash, load (the physics reads them; the judge its ratings)


@dataclass(frozen=True)
class PlantConfig:
    """The electrical actuator: motors, reducer with friction, backlash, load."""

    load_inertia: float = param(10.77, "kg*m^2", "I of eq (1), the load after the backlash (> mjMINVAL = 1e-15: MuJoCo's "
                                "compiler refuses a smaller body inertia)", gt=MJ_MINVAL)
    reducer_inertia: float = param(0.01, "kg*m^2", "output gear inertia, reducer output side, before the backlash "
                                   "(> mjMINVAL = 1e-15)", gt=MJ_MINVAL)
    gear_ratio: float = param(50.0, "-", "motor revolutions per output revolution (the paper's N = 1/gear_ratio)", ge=1)
    gear_efficiency: float = param(1.0, "-", "mesh efficiency while the motors drive (power flows motor -> output): the "
                                   "output gets this fraction of the motors' torque (1 = lossless; Modelica LossyGear's "
                                   "eta_mf1, Simscape Simple Gear's efficiency)", gt=0, le=1)
    gear_backdrive_efficiency: float | None = param(None, "-", "mesh efficiency while the load drives the motors (power "
                                                    "flows output -> motor): the motors get this fraction of the output's "
                                                    "torque (null = gear_efficiency; LossyGear's eta_mf2)", gt=0, le=1,
                                                    optional=True)
    gear_loss_speed: float = param(1.0e-3, "rad/s", "the mesh loss is blended in as tanh(|w|/this) of the output speed w "
                                   "(0 at rest, full above a few times this: no switch at zero power flow)", gt=0)
    motors: MotorsConfig = field(default_factory=MotorsConfig)
    # plant.friction.model chooses the dataclass: (discriminator, {value: dataclass}, default value)
    friction: FrictionModel = field(default_factory=FrictionConfig, metadata={"variants": ("model", FRICTION_MODELS, "tustin")})
    backlash: BacklashConfig = field(default_factory=BacklashConfig)
    offset: float = param(0.0, "N*m", "constant torque the axis needs to stand still, the offset of tau = I*q'' + F(q') + "
                          "offset (EMPS's model; N on a prismatic axis): the plant applies -offset to the reducer joint")
    ratings: RatingsConfig = field(default_factory=RatingsConfig)
    faults: tuple[FaultConfig, ...] = param((), "-", "scheduled faults, never told to the controller (see Fault)")

    @property
    def backdrive_efficiency(self) -> float:
        """The mesh efficiency while back-driven [-] (:attr:`gear_backdrive_efficiency`, else :attr:`gear_efficiency`)."""
        b = self.gear_backdrive_efficiency
        return self.gear_efficiency if b is None else b

    @property
    def gear_lossy(self) -> bool:
        """Whether the mesh loses torque (an efficiency below 1): the model then carries the loss actuator."""
        return self.gear_efficiency < 1.0 or self.backdrive_efficiency < 1.0

    @property
    def torque_limit_output(self) -> float:
        """Total output-shaft torque the motors can apply [N*m]."""
        return self.motors.count * self.motors.peak_torque * self.gear_ratio

    @property
    def reducer_side_inertia(self) -> float:
        """Inertia on the reducer joint [kg*m^2]: output gear plus the rotors reflected by gear_ratio^2."""
        return self.reducer_inertia + self.motors.count * self.motors.rotor_inertia * self.gear_ratio ** 2

    @property
    def gear_peak_torque(self) -> float:
        """The gear train's peak torque rating [N*m] (default 2 x :attr:`torque_limit_output`)."""
        r = self.ratings.gear_peak_torque
        return 2.0 * self.torque_limit_output if r is None else r


@dataclass(frozen=True)
class MetricsConfig:
    """How the run is scored and when it is judged physically unacceptable (see :mod:`actuator_bench.judge.metrics`)."""

    settle: float = param(0.0, "s", "metrics ignore t < settle", ge=0)
    max_saturation_fraction: float = param(0.05, "-", "largest acceptable fraction of scored time with the applied torque at the "
                                                      "drive limit", ge=0, le=1)
    max_error_growth: float = param(2.0, "-", "largest acceptable rms error of the last quarter of the scored window over that "
                                              "of its second quarter (discounted by the growth of the reference velocity's "
                                              "running peak)", gt=1)
    error_growth_floor: float = param(1.0e-3, "rad", "error growth is not judged while the last quarter's rms error is "
                                      "below this", ge=0)
    error_growth_min_window: float = param(2.0, "s", "error growth is not judged on a scored window shorter than this (a "
                                                     "start-up transient dominates it)", ge=0)
    max_contact_reversal_rate: float = param(1.0, "1/s", "largest acceptable rate of backlash contact reversals (flank to flank) "
                                                         "beyond one per sign change of the reference acceleration: a "
                                                         "drive-train limit cycle", ge=0)
    chatter_cutoff_hz: float = param(20.0, "Hz", "torque chatter is the applied torque above this frequency", gt=0)
    max_chatter_torque: float = param(0.05, "-", "largest acceptable rms torque chatter as a fraction of the drive's "
                                      "torque limit", ge=0)


@dataclass(frozen=True)
class RecordConfig:
    """What a run stores: one sample of the traces every ``every`` control steps (metrics use every step)."""

    every: int = param(1, "control steps", "store the traces of control steps 0, every, 2*every, ... (1 = all); "
                       "metrics are computed on every control step", ge=1, le=1_000_000)


@dataclass(frozen=True)
class Scenario:
    """A whole run: time base, plant, sensors, reference, controller, scoring."""

    name: str = param("unnamed", "-", "scenario name")
    description: str = param("", "-", "free text")
    sim: SimConfig = field(default_factory=SimConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    # reference.kind chooses the dataclass: (discriminator, {value: dataclass}, default value)
    reference: Reference = field(default_factory=SineReference, metadata={"variants": ("kind", REFERENCE_KINDS, "sine")})
    # the class of the registry as it is (its kinds' gains sections)
    controller: ControllerConfig = field(default_factory=lambda: registry.controller_config_type()(),
                                         metadata={"section": registry.controller_config_type})
    nominal: NominalModel = field(default_factory=NominalModel)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    record: RecordConfig = field(default_factory=RecordConfig)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict of every value (defaults filled in), loadable again."""
        return dataclasses.asdict(self)

    def to_yaml(self) -> str:
        """The resolved scenario as YAML, with the unit of each key as a comment.

        The controller section holds only the keys its ``kind`` reads (so the file never records a
        gain that did not run); the nominal section is written in full. Loading the text again gives
        this scenario.
        """
        kind = self.controller.kind
        used = set(registry.controller_keys_used(kind)) - registry.controller_keys_unread(self.controller)
        # the keys the kind reads and the sub-sections holding at least one of them
        keep = used | {".".join(k.split(".")[:i]) for k in used for i in range(2, len(k.split(".")))}
        return dump_section(self, lambda key: not key.startswith("controller.") or key in keep)
