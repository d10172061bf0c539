"""A second, fresh held-out set (written after BacklashServo v2 was frozen; never used for tuning).

Same form as :mod:`tasks`. ``plant.*`` alone = a model error; :func:`heldout._known` = a different plant
the designer knows. Units SI.
"""

from __future__ import annotations

from heldout import _known
from tasks import EXP, SIM, Task

VERSION = "0.1"


def _step(amplitude: float) -> tuple[str, ...]:
    return ("reference.kind=step", f"reference.amplitude={amplitude}", "reference.time=0.5")


def _ramp(slope: float) -> tuple[str, ...]:
    return ("reference.kind=ramp", f"reference.slope={slope}", "reference.start=0.5")


TASKS: tuple[Task, ...] = (
    Task("h2_inertia5_step", "inertia", SIM, ("sim.duration=10",) + _step(0.3) + _known("load_inertia", 5.0),
         "a 5 kg*m^2 load (known), 0.3 rad step"),
    Task("h2_inertia25_chirp", "inertia", EXP, ("sim.duration=10", "reference.kind=chirp", "reference.amplitude=0.05",
                                                "reference.f0=0.1", "reference.f1=1.5", "reference.sweep_time=9")
         + _known("load_inertia", 25.0),
         "a 25 kg*m^2 load (known), bench encoders, 0.05 rad chirp 0.1 -> 1.5 Hz"),
    Task("h2_inertia_plus30_bench", "mismatch", EXP, ("plant.load_inertia=14",),
         "the bench sine, load 30 % heavier than the nominal"),
    Task("h2_play20_sine", "play", SIM, ("sim.duration=20",) + _known("backlash.half_width", 0.02),
         "a 20 mrad half-play (known), the paper's sine"),
    Task("h2_play_plus30_ramp", "mismatch", SIM, ("sim.duration=10",) + _ramp(0.05) + ("plant.backlash.half_width=0.013",),
         "a 0.05 rad/s ramp, play 30 % wider than the nominal"),
    Task("h2_play_minus30_bench", "mismatch", EXP, ("plant.backlash.half_width=0.007",),
         "the bench sine, play 30 % narrower than the nominal"),
    Task("h2_stribeck_known_slow", "stribeck", SIM, ("sim.duration=20", "reference.amplitude=0.3")
         + _known("friction.stiction", 4.0) + _known("friction.stribeck", 20.0),
         "a Stribeck dip (known, slope -64 N*m*s/rad at rest), the slow sine"),
    Task("h2_stribeck_unknown_step", "mismatch", SIM, ("sim.duration=10",) + _step(0.2)
         + ("plant.friction.stiction=5", "plant.friction.stribeck=30"),
         "a 0.2 rad step on an unknown Stribeck dip (breakaway 13 N*m, nominal 9.5)"),
    Task("h2_coulomb_plus30_ramp", "mismatch", SIM, ("sim.duration=10",) + _ramp(0.02) + ("plant.friction.coulomb=10.4",),
         "the stick-slip ramp with the Coulomb level 30 % above the nominal"),
    Task("h2_viscous_unknown_sine", "mismatch", SIM, ("sim.duration=20", "plant.friction.viscous=4"),
         "the sine with a quarter of the nominal viscous friction"),
    Task("h2_mesh_damping_step", "mesh", SIM, ("sim.duration=10",) + _step(0.5) + ("plant.backlash.damping=20",),
         "the step with contact damping 20 N*m*s/rad the nominal model does not have"),
    Task("h2_mesh_soft_unknown_bench", "mismatch", EXP, ("plant.backlash.stiffness=7000",),
         "the bench sine, mesh 30 % softer than the nominal"),
    Task("h2_encoder_10bit_step", "encoders", SIM, ("sim.duration=10",) + _step(0.5) + (
        "sensors.load_encoder.counts_per_rev=1024", "sensors.motor_encoder.counts_per_rev=2000",
        "sensors.velocity_filter_hz=50"),
         "the step with a 10-bit load encoder (6.1 mrad counts, 0.6 j0)"),
    Task("h2_noise_x5_bench", "encoders", EXP, ("sensors.load_encoder.noise_std=1e-4",),
         "the bench sine with 5x the load-encoder noise (0.1 mrad)"),
    Task("h2_voltage_step", "drive", SIM, ("sim.duration=10", "plant.motors.drive=voltage") + _step(0.5),
         "the 0.5 rad step with a voltage drive (back-EMF)"),
    Task("h2_lugre_ramp", "lugre", SIM, ("sim.duration=10", "plant.friction.model=lugre") + _ramp(0.02),
         "the stick-slip ramp on a LuGre plant"),
    Task("h2_offset_sine", "kick", SIM, ("sim.duration=20",
                                         "plant.faults=[{time: 8, kind: offset, sensor: load, value: 0.005}]"),
         "the sine, a 5 mrad load-encoder offset at 8 s (while the reference decelerates)"),
    Task("h2_open_ramp", "motors", SIM, ("sim.duration=10",) + _ramp(0.3)
         + ("plant.faults=[{time: 3, kind: open, motor: 1}, {time: 3, kind: weak, motor: 2, value: 0.5}]",),
         "a 0.3 rad/s ramp, motor 1 open and motor 2 at half strength from 3 s"),
    Task("h2_combined_bench", "combined", EXP, ("plant.load_inertia=8", "plant.backlash.half_width=0.012",
                                                "plant.friction.coulomb=6"),
         "the bench sine, load 8 (nominal 10.77), play 12 mrad (nominal 10), Coulomb 6 (nominal 8)"),
)
