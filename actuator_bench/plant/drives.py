"""The motor drives: per-motor constants (with spread), the controller's torque-to-drive conversion,
the parameters of MuJoCo's ``dcmotor`` and the steady torque-speed law. No MuJoCo here.

Three drives (``plant.motors.drive``):

``torque``
    an ideal torque source per motor (the paper's plant): the motor-side torque command is applied
    as is, clipped at +-torque_limit.
``current``
    a current-controlled drive: the controller's output torque becomes the current set point
    I* = tau_motor / Kt_nominal of every motor. MuJoCo's ``dcmotor`` with ``input="ff"`` and the
    controller's Vmax = supply voltage is that drive: its terminal voltage is
    v = clip(R*I* + Ke*omega_motor, +-V_supply) (the back-EMF compensated, as a current-controlled
    driver does), so with no inductance the current is I* exactly until the supply voltage runs out
    against the back-EMF; with inductance L the winding current follows I* as a first-order lag of
    time constant L/R, i.e. a current bandwidth of R/(2*pi*L) [Hz]. The set point is limited to the
    current limit (``ctrlrange``). The drive delivers I* whatever the motor's true Kt: the torque is
    Kt_true*I*.
``voltage``
    the raw terminal voltage from a current-limited (chopper) drive: the controller's torque is
    converted with the *nominal* R and Kt, V = R_nominal * tau_motor / Kt_nominal, limited to
    +-V_supply; the back-EMF (Ke*omega) and the winding's lag L/R are plant effects the controller
    does not know. The drive limits the *winding current*: in every physics step of length h it
    lowers the terminal voltage so that |i| <= current_limit at the step's end,
    v in Ke*omega + R*(+-I_limit - a*i)/(1 - a), a = exp(-h*R/L) (a = 0 without inductance), the
    bound that MuJoCo's exact current update i(t+h) = a*i + (1 - a)*(v - Ke*omega)/R (omega held
    over the step) gives; then the supply. It runs in the native passive callback
    (:mod:`actuator_bench.plant.native`, ``csrc/passive.c``); this drive has no torque saturation,
    so its torque is always Kt times the winding current.

The current drive clips each motor's torque at Kt*current_limit (MuJoCo's ``saturation``; its set
point is limited to the current limit too, so the winding current stays within it).

Record convention (:meth:`actuator_bench.plant.stepper.Plant.drive_traces`): the per-motor traces of
control step k are those of the period's first substep [t_k, t_k + h], computed from the state at
t_k: the terminal voltage during it, and the torque and winding current MuJoCo applies in it, which
are the current at its end, i(t_k + h) (MuJoCo's dcmotor applies the updated current, ``actearly``).
An open motor's terminal voltage is its back-EMF Ke*omega_motor (no current); a shorted one's 0.

MuJoCo's ``dcmotor`` uses ONE motor constant K for torque and back-EMF (the geometric mean when
``motorconst`` gives two). To simulate Kt != Ke exactly, :func:`dcmotor_parameters` passes the
equivalent circuit K' = Ke, R' = R*Ke/Kt, L' = L*Ke/Kt (and thermal R'_th = R_th*Ke/Kt,
C'_th = C_th*Kt/Ke): the torque K'*i' = Kt*i, the back-EMF K'*omega = Ke*omega, the lag L'/R' = L/R
and the temperature rise are those of the motor; MuJoCo's internal current is i' = i*Kt/Ke. With
Kt = Ke (the SI default) the map is the identity.

Example
-------
>>> import numpy as np
>>> float(steady_output_torque(np.array(0.0), 48.0, [0.06] * 6, [0.06] * 6, [1.1] * 6, 10.0, 50.0))  # stall: limit
180.0
>>> round(float(steady_output_torque(np.array(16.0), 48.0, [0.06] * 6, [0.06] * 6, [1.1] * 6, 10.0, 50.0)), 12)
0.0
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config.sections import MotorsConfig
from ..errors import ScenarioError

__all__ = ["MotorConstants", "motor_constants", "drive_divisor", "dcmotor_parameters", "steady_output_torque"]


@dataclass(frozen=True)
class MotorConstants:
    """Each motor's true constants, arrays of length ``count`` (motor side, SI)."""

    #: torque constant Kt [N*m/A]
    kt: np.ndarray
    #: back-EMF constant Ke [V*s/rad]
    ke: np.ndarray
    #: terminal resistance R [Ohm]
    resistance: np.ndarray
    #: rotor inertia [kg*m^2]
    rotor_inertia: np.ndarray


def motor_constants(motors: MotorsConfig) -> MotorConstants:
    """The motors' constants: nominal values, times (1 + sd*z) per motor when ``spread`` is set.

    The spread's generator is ``numpy.random.default_rng(spread.seed)``, drawing one (3, count)
    standard-normal array whose rows are the factors of Kt (Ke follows the same factor: both are the
    same flux), R and the rotor inertia, so a spread of one constant does not change another's
    draw. A factor <= 0 is refused (it would be no motor).
    """
    n = motors.count
    kt0 = motors.torque_constant if motors.torque_constant is not None else 1.0
    ke0 = motors.back_emf_constant if motors.back_emf_constant is not None else kt0
    r0 = motors.resistance if motors.resistance is not None else 1.0
    ones = np.ones(n)
    f_kt, f_r, f_j = ones, ones, ones
    sp = motors.spread
    if sp is not None:
        z = np.random.default_rng(sp.seed).standard_normal((3, n))
        f_kt, f_r, f_j = (1.0 + sd * zi for sd, zi in zip((sp.torque_constant, sp.resistance, sp.rotor_inertia), z))
        for name, f in (("torque_constant", f_kt), ("resistance", f_r), ("rotor_inertia", f_j)):
            if np.any(f <= 0):
                raise ScenarioError(f"plant.motors.spread.{name}", getattr(sp, name),
                                    f"a spread whose draws stay positive (seed {sp.seed} draws a factor {f.min():.3g})")
    return MotorConstants(kt=kt0 * f_kt, ke=ke0 * f_kt, resistance=r0 * f_r, rotor_inertia=motors.rotor_inertia * f_j)


def drive_divisor(drive: str, count: int, gear_ratio: float, r_nominal: float | None = None,
                  kt_nominal: float | None = None) -> float:
    """The controller's conversion of an output-shaft torque u [N*m] into each motor's drive input:
    ``u / drive_divisor(...)`` is the motor torque [N*m] (torque drive), the current set point I* [A]
    (current drive) or the terminal voltage [V] (voltage drive), split equally over ``count`` motors.

    Uses the NOMINAL R [Ohm] and Kt [N*m/A] only (what the controller's designer believes):
    torque: gear*count; current: gear*count*Kt_nom (I* = tau_motor/Kt_nom); voltage:
    gear*count*Kt_nom/R_nom (V = R_nom*tau_motor/Kt_nom, no back-EMF term).
    """
    base = gear_ratio * count
    if drive == "torque":
        return base
    if kt_nominal is None:
        raise ValueError(f"drive {drive!r} needs the nominal torque constant")
    if drive == "current":
        return base * kt_nominal
    if drive == "voltage":
        if r_nominal is None:
            raise ValueError("drive 'voltage' needs the nominal resistance")
        return base * kt_nominal / r_nominal
    raise ValueError(f"drive: expected torque, current or voltage, got {drive!r}")


def dcmotor_parameters(kt: float, ke: float, resistance: float, inductance: float, thermal_resistance: float = 0.0,
                       thermal_capacitance: float = 0.0) -> dict[str, float]:
    """MuJoCo ``dcmotor`` values that simulate a motor with Kt != Ke exactly (module doc): the
    equivalent circuit K' = Ke, R' = R*Ke/Kt, L' = L*Ke/Kt, R'_th = R_th*Ke/Kt, C'_th = C_th*Kt/Ke,
    and ``current_scale`` = Ke/Kt, the factor from MuJoCo's current to the winding current."""
    s = ke / kt
    return {"motorconst": ke, "resistance": resistance * s, "inductance": inductance * s,
            "thermal_resistance": thermal_resistance * s, "thermal_capacitance": thermal_capacitance / s,
            "current_scale": s}


def steady_output_torque(omega_output: Any, voltage: float, kt: Sequence[float] | np.ndarray,
                         ke: Sequence[float] | np.ndarray, resistance: Sequence[float] | np.ndarray,
                         current_limit: float, gear_ratio: float) -> Any:
    """Steady output-shaft torque [N*m] of the motors at constant terminal ``voltage`` [V] and output
    speed ``omega_output`` [rad/s]: sum over motors of gear*clip(Kt*(V - Ke*gear*omega)/R, +-Kt*I_limit).
    With identical motors, count*gear*Kt*(V - Ke*gear*omega)/R clipped at count*gear*Kt*I_limit."""
    w = np.asarray(omega_output, dtype=float)
    total = np.zeros_like(w)
    for kt_i, ke_i, r_i in zip(kt, ke, resistance):
        tau = kt_i * (voltage - ke_i * gear_ratio * w) / r_i
        total = total + gear_ratio * np.clip(tau, -kt_i * current_limit, kt_i * current_limit)
    return total

