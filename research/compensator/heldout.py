"""Held-out variations for the generality check of the compensator candidates (never used for tuning).

Same form as :mod:`tasks` (``Task``: name, category, base, ``--set`` overrides, what it tests). A
``plant.*`` override alone is a model error (the nominal stays the base scenario's); a plant the
designer knows sets the matching ``nominal.*`` key too. Units SI.
"""

from __future__ import annotations

from tasks import EXP, SIM, Task

VERSION = "0.1"


def _known(key: str, value: float | str) -> tuple[str, str]:
    """The plant and the nominal model both changed (a different plant the designer knows)."""
    return (f"plant.{key}={value}", f"nominal.{key}={value}")


_STEP = ("reference.kind=step", "reference.amplitude=0.5", "reference.time=0.5")

TASKS: tuple[Task, ...] = (
    Task("h_inertia2_sine", "inertia", SIM, ("sim.duration=20",) + _known("load_inertia", 2.0),
         "a 2 kg*m^2 load (known): anti-resonance 11 Hz, load/reducer inertia ratio 9"),
    Task("h_inertia40_sine", "inertia", SIM, ("sim.duration=20",) + _known("load_inertia", 40.0),
         "a 40 kg*m^2 load (known): anti-resonance 2.5 Hz, the sine needs 12 N*m of acceleration torque"),
    Task("h_inertia40_step", "inertia", SIM, ("sim.duration=10",) + _STEP + _known("load_inertia", 40.0),
         "the 40 kg*m^2 load on a 0.5 rad step"),
    Task("h_inertia_minus30", "mismatch", SIM, ("sim.duration=20", "plant.load_inertia=7.5"),
         "the sine on a load 30 % lighter than the nominal 10.77"),
    Task("h_wide_play_step", "play", SIM, ("sim.duration=10",) + _STEP + _known("backlash.half_width", 0.03),
         "a 30 mrad half-play (known), 0.5 rad step"),
    Task("h_tight_play_bench", "play", EXP, _known("backlash.half_width", 0.003),
         "a 3 mrad half-play (known) on the bench sine with its encoders"),
    Task("h_play_plus30_slow", "mismatch", SIM, ("sim.duration=20", "reference.amplitude=0.3",
                                                 "plant.backlash.half_width=0.013"),
         "the slow sine, play 30 % wider than the nominal"),
    Task("h_play_minus30_step", "mismatch", SIM, ("sim.duration=10",) + _STEP + ("plant.backlash.half_width=0.007",),
         "the step, play 30 % narrower than the nominal"),
    Task("h_stribeck_dip_ramp", "stribeck", SIM, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.05",
                                                  "reference.start=0.5") + _known("friction.stiction", 5.0)
         + _known("friction.stribeck", 30.0),
         "a deep Stribeck dip (known): breakaway 13 N*m, slope -134 N*m*s/rad at rest; 0.05 rad/s ramp"),
    Task("h_stribeck_dip_unknown", "mismatch", SIM, ("sim.duration=20", "reference.amplitude=0.3",
                                                     "plant.friction.stiction=4", "plant.friction.stribeck=25"),
         "the slow sine on an unknown Stribeck dip (breakaway 12 N*m, nominal 9.5)"),
    Task("h_light_viscous", "friction", SIM, ("sim.duration=20",) + _known("friction.viscous", 2.0),
         "viscous friction 2 N*m*s/rad (known): little damping on the reducer"),
    Task("h_friction_minus30", "mismatch", SIM, ("sim.duration=10", "reference.kind=chirp", "reference.amplitude=0.2",
                                                  "reference.f0=0.1", "reference.f1=1.0", "reference.sweep_time=9",
                                                  "plant.friction.coulomb=5.6", "plant.friction.viscous=11.2"),
         "a 0.2 rad chirp 0.1 -> 1 Hz on a plant with 30 % less friction than the nominal"),
    Task("h_soft_mesh", "mesh", SIM, ("sim.duration=20",) + _known("backlash.stiffness", 3000.0),
         "a soft mesh K = 3e3 N*m/rad (known): anti-resonance 2.7 Hz"),
    Task("h_stiff_mesh_step", "mesh", SIM, ("sim.duration=10",) + _STEP + _known("backlash.stiffness", 1.0e5),
         "a stiff mesh K = 1e5 N*m/rad (known) on the step"),
    Task("h_quantised_step", "encoders", SIM, ("sim.duration=10",) + _STEP + (
        "sensors.load_encoder.counts_per_rev=8192", "sensors.motor_encoder.counts_per_rev=500",
        "sensors.velocity_filter_hz=100"),
         "the step with a 13-bit load encoder (0.77 mrad counts) and a 125-line motor encoder"),
    Task("h_noisy_ramp", "encoders", SIM, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.1",
                                           "reference.start=0.5", "sensors.load_encoder.noise_std=3e-4",
                                           "sensors.motor_encoder.counts_per_rev=4000"),
         "a 0.1 rad/s ramp with 0.3 mrad of Gaussian noise on the load encoder"),
    Task("h_bench_load4", "inertia", EXP, _known("load_inertia", 4.0),
         "the bench sine with a 4 kg*m^2 load (known)"),
    Task("h_combined_ramp", "combined", SIM, ("sim.duration=10", "reference.kind=ramp", "reference.slope=0.2",
                                              "reference.start=0.5", "plant.load_inertia=20",
                                              "plant.backlash.half_width=0.015", "plant.friction.coulomb=10",
                                              "sensors.load_encoder.counts_per_rev=16384"),
         "a 0.2 rad/s ramp, load 20 (nominal 10.77), play 15 mrad (nominal 10), Coulomb 10 (nominal 8), 14-bit load encoder"),
)
