"""``actuator-bench probe WHAT SCENARIO``: measure friction, pre-sliding, backlash, the motors'
torque-speed line or the gear's efficiency through the physics; WHAT.csv, WHAT_summary.json, WHAT.png, scenario.yaml."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any

from . import options
from .common import load, progress, refuse_sets
from .exits import EXIT_OK

#: what ``probe`` reads of a scenario (every other --set would have no effect on it): the plant, the
#: physics step and solver (control_period too, which the validation ties to the timestep), the name
PROBE_KEYS = ("plant", "sim.timestep", "sim.control_period", "sim.integrator", "sim.noslip_iterations", "name", "description")


def register(sub: Any) -> None:
    sp = options.command(sub, "probe", handle,
                         "measure friction, pre-sliding, backlash, the motors' torque-speed line or the gear's efficiency "
                         "through the physics")
    sp.add_argument("what", choices=("friction", "presliding", "backlash", "motor", "gear"))
    options.scenario(sp)
    options.out(sp, "output directory (default runs/probe_<what>)")
    options.quiet(sp)


def handle(args: argparse.Namespace) -> int:
    from ..studies.drive_probes import probe_gear, probe_motor
    from ..studies.probes import probe_backlash, probe_friction, probe_presliding

    refuse_sets(args, PROBE_KEYS, (), "a key the probes read (plant.*, sim.timestep, sim.control_period, sim.integrator, "
                "sim.noslip_iterations, name, description)")
    sc = load(args)
    from ..outputs.files import output_dir

    out = output_dir(args.out, "probe_", args.what)
    out.mkdir(parents=True, exist_ok=True)
    res: Any   # one of the probes' result classes: each has write_csv and summary
    probes: dict[str, Callable[..., Any]] = {"friction": probe_friction, "presliding": probe_presliding,
                                             "motor": probe_motor, "backlash": probe_backlash, "gear": probe_gear}
    bar = progress(args, f"probe {args.what} {sc.name}")
    try:
        res = probes[args.what](sc, progress=bar)
    finally:
        bar.close()
    if args.what == "friction":
        res.write_csv(out / "friction.csv")
        summary = {"worst_error_rel_breakaway": res.worst_error_rel, "breakaway_measured": res.breakaway_measured,
                   "breakaway_model": res.breakaway_model, "creep_displacement_90": res.creep_displacement_90,
                   "creep_velocity_90": res.creep_velocity_90, "slide_displacement_110": res.slide_displacement_110,
                   "model": res.model, "breakaway_expected": res.breakaway_expected,
                   "breakaway_velocity": res.breakaway_velocity, "ramp_rate": res.ramp_rate}
    elif args.what == "gear":
        res.write_csv(out / "gear.csv")
        summary = res.summary_dict()
    elif args.what == "presliding":
        res.write_csv(out / "presliding.csv")
        summary = res.summary_dict()
    elif args.what == "motor":
        res.write_csv(out / "motor.csv")
        summary = {"worst_error_rel_stall": res.worst_error_rel, "worst_direct_rel_stall": res.worst_direct_rel,
                   "stall_torque": res.stall_torque, "no_load_speed": res.no_load_speed,
                   "supply_voltage": res.supply_voltage, "mujoco_warnings": res.warnings}
    else:
        res.write_csv(out / "backlash.csv")
        summary = {"worst_error_rel_outside": res.worst_error_rel, "worst_inside_rel_Kj0": res.worst_inside_rel,
                   "stiffness": res.stiffness, "half_width": res.half_width}
    (out / f"{args.what}_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "scenario.yaml").write_text(sc.to_yaml())
    from ..outputs.figures import write_probe_plot

    png = write_probe_plot(out / f"{args.what}.csv", args.what)   # the paper's Fig. 1-right / Fig. 3
    print(res.summary())
    print(f"-> {out / (args.what + '.csv')}, {png}")
    return EXIT_OK
