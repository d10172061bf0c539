"""A fixed, versioned task suite for compensators of the actuator-bench plant (issue 21, item 1: a prototype).

Each task is a built-in base scenario (``paper_simulation``: the paper's section IV.A plant, weak PD
Kp = 10 N*m/rad, Kd = 5 N*m*s/rad, ideal encoders; ``paper_experiment``: the same plant, section V
bench gains Kp = 2500 N*m/rad, Kd = 250 N*m*s/rad on the output, quantised noisy encoders) plus a list
of ``--set`` overrides (``actuator-bench run BASE --set ...`` reproduces a task for any kind:
``--set controller.kind=K``). No task sets a ``controller.*`` key, so every kind runs every task
with its own defaults. Nominal model = the base scenario's as written (``nominal.*`` is never
overridden by a ``plant.*`` override): a ``plant.*`` override is a plant the controller does not know.

Units SI: angles [rad], speeds [rad/s], times [s], torques [N*m] (output shaft), inertias [kg*m^2].

Limitation: the bench has no key for an external load torque; the ``torque_loss_ramp`` task
emulates an input-torque disturbance step by opening 3 of the 6 motors during a constant-speed ramp
(the drive then delivers half the command, a step of -u/2 in the torque balance; its limit halves
to 90 N*m).
"""

from __future__ import annotations

from dataclasses import dataclass

#: bump when a task is added, removed or changed (results of different versions are not comparable)
VERSION = "0.1"


@dataclass(frozen=True)
class Task:
    """One task: ``name``, ``category``, ``base`` scenario, ``sets`` (``KEY=VALUE`` overrides), ``tests`` (one line)."""

    name: str
    category: str
    base: str
    sets: tuple[str, ...]
    tests: str


SIM, EXP = "paper_simulation", "paper_experiment"

#: coarse, noisy encoders (a 12-bit load encoder with 0.1 mrad noise, a 250-line motor encoder, 50 Hz velocity filter)
_COARSE = ("sensors.load_encoder.counts_per_rev=4096", "sensors.load_encoder.noise_std=1.0e-4",
           "sensors.motor_encoder.counts_per_rev=1000", "sensors.velocity_filter_hz=50")

TASKS: tuple[Task, ...] = (
    # --- tracking
    Task("sine", "tracking", SIM, ("sim.duration=20",),
         "the paper's 3 rad, 0.05 Hz sine: one period, two reversals with sticking, ideal encoders"),
    Task("sine_bench", "tracking", EXP, (),
         "the paper's 0.5 rad, 0.5 Hz bench sine, stiff gains, quantised noisy encoders (settle 1 s)"),
    Task("slow_sine", "tracking", SIM, ("sim.duration=20", "reference.amplitude=0.3", "reference.frequency=0.05"),
         "0.3 rad, 0.05 Hz: peak 0.094 rad/s, below the Stribeck velocity 0.1 rad/s; long passages through zero speed"),
    Task("chirp", "tracking", EXP, ("sim.duration=10", "reference.kind=chirp", "reference.amplitude=0.05",
                                    "reference.f0=0.2", "reference.f1=2.0", "reference.sweep_time=9"),
         "0.05 rad chirp 0.2 -> 2 Hz over 9 s (bench gains, encoders): lag and resonance of the loop"),
    # --- set-point steps
    Task("step", "step", SIM, ("sim.duration=10", "reference.kind=step", "reference.amplitude=0.5",
                               "reference.time=0.5"),
         "0.5 rad step at 0.5 s, weak-gain base: break-away and settling against stiction"),
    Task("step_small_bench", "step", EXP, ("sim.duration=6", "reference.kind=step", "reference.amplitude=0.02",
                                           "reference.time=0.5", "metrics.settle=0"),
         "0.02 rad (= 2 j0) step, bench gains and encoders: positioning inside a few backlash widths"),
    # --- slow ramp: stick-slip
    Task("ramp_slow", "stick_slip", SIM, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.02",
                                          "reference.start=0.5"),
         "0.02 rad/s ramp, a fifth of the Stribeck velocity: the stick-slip regime"),
    Task("ramp_slow_bench", "stick_slip", EXP, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.005",
                                                "reference.start=0.5", "metrics.settle=0"),
         "0.005 rad/s ramp with bench gains and quantised encoders: stick-slip at a few counts per period"),
    # --- disturbance (emulated: no external load-torque key)
    Task("torque_loss_ramp", "disturbance", SIM, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.3",
                                                  "reference.start=0.5",
                                                  "plant.faults=[{time: 5, kind: open, motor: 1}, "
                                                  "{time: 5, kind: open, motor: 2}, {time: 5, kind: open, motor: 3}]"),
         "0.3 rad/s ramp, 3 of 6 motors open at 5 s: a step of -u/2 in the torque balance, limit halved"),
    # --- a kick after settling: latent limit cycles
    Task("kick_offset", "kick", SIM, ("sim.duration=10", "reference.kind=step", "reference.amplitude=0.5",
                                      "reference.time=0.5",
                                      "plant.faults=[{time: 5, kind: offset, sensor: load, value: 0.003}]"),
         "settled after a 0.5 rad step, then a 3 mrad load-encoder offset at 5 s: does a latent limit cycle start?"),
    Task("kick_spike_bench", "kick", EXP, ("sim.duration=8", "reference.kind=step", "reference.amplitude=0.1",
                                           "reference.time=0.5", "metrics.settle=0",
                                           "plant.faults=[{time: 4, kind: spike, sensor: load, value: 0.01}]"),
         "bench gains, settled after a step, a one-sample 10 mrad load-encoder spike at 4 s: a torque impulse"),
    # --- model mismatch (plant != nominal)
    Task("friction_mismatch", "mismatch", SIM, ("sim.duration=20", "plant.friction.coulomb=10.4",
                                                "plant.friction.stiction=2.5", "plant.friction.viscous=12"),
         "the sine on a plant with Coulomb +30 %, stiction +67 %, viscous -25 % of the nominal"),
    Task("inertia_mismatch", "mismatch", SIM, ("sim.duration=20", "plant.load_inertia=14"),
         "the sine on a load 30 % heavier than the nominal 10.77 kg*m^2"),
    # --- other plant structures
    Task("lugre_plant", "lugre", SIM, ("sim.duration=20", "plant.friction.model=lugre", "reference.amplitude=0.3"),
         "the slow sine on a LuGre plant (bristle pre-sliding), which every nominal model calls Tustin"),
    Task("voltage_drive", "drive", SIM, ("sim.duration=20", "plant.motors.drive=voltage"),
         "the sine with a voltage drive: back-EMF (~49 N*m*s/rad on the output) no nominal model holds"),
    Task("motor_spread", "motors", EXP, ("plant.motors.drive=current",
                                         "plant.motors.spread={torque_constant: 0.1, resistance: 0.1, seed: 3}"),
         "the bench sine on a current drive with 10 % spread of the motors' torque constants"),
    Task("motor_short", "motors", SIM, ("sim.duration=20", "plant.motors.drive=current",
                                        "plant.faults=[{time: 10, kind: short, motor: 2}]"),
         "the sine, current drive, motor 2 shorted at 10 s: it brakes by its back-EMF from then on"),
    Task("coarse_encoders", "encoders", SIM, ("sim.duration=20",) + _COARSE,
         "the sine with a 12-bit load encoder (1.5 mrad counts, 0.1 mrad noise) and a 250-line motor encoder"),
)

CATEGORIES: tuple[str, ...] = tuple(dict.fromkeys(t.category for t in TASKS))


def by_name(name: str) -> Task:
    """The task called ``name`` (KeyError naming the known ones otherwise)."""
    for t in TASKS:
        if t.name == name:
            return t
    raise KeyError(f"task {name!r}: expected one of {', '.join(t.name for t in TASKS)}")


def main() -> int:
    """Load every task (each ``--set`` key is validated by the bench, an unknown key refused) and time one
    ``pd`` run of each [s wall]; prints one line per task."""
    import time

    import actuator_bench as ab

    for t in TASKS:
        sc = ab.load_scenario(t.base, list(t.sets))
        t0 = time.perf_counter()
        res = ab.run(sc)
        wall = time.perf_counter() - t0
        print(f"{t.name:18s} {t.category:12s} {t.base:17s} {sc.sim.duration:5.1f} s simulated, pd run {wall:5.2f} s wall, "
              f"acceptable {res.acceptable}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
