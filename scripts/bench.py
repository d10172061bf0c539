#!/usr/bin/env python3
"""Speed of a run against bare MuJoCo, measured in one process (ratios: machines are noisy).

single_vs_bare   wall time of the paper scenario run (``run_scenario``: build excluded, loop with
                 sensors, controller, recorder) / a bare ``mj_step`` loop over the same compiled
                 model and number of physics steps. Best of ``--repeat`` for each.
paper_run_wall_s wall time of the whole paper run including the model build.

Usage: python scripts/bench.py [--json] [--repeat 3] [--kind pd]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import mujoco

from actuator_bench.model import build_model
from actuator_bench.runner import run_scenario
from actuator_bench.scenario import load_scenario


def bare_steps(model: mujoco.MjModel, nstep: int) -> float:
    data = mujoco.MjData(model)
    t0 = time.perf_counter()
    for _ in range(nstep):
        mujoco.mj_step(model, data)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--kind", default=None, help="controller.kind (default: the scenario's)")
    args = ap.parse_args()
    overrides = [f"controller.kind={args.kind}"] if args.kind else []
    sc = load_scenario("paper_simulation", overrides)
    nstep = sc.sim.n_control * sc.sim.substeps
    model = build_model(sc).model
    bare, loop, whole = [], [], []
    for _ in range(args.repeat):
        bare.append(bare_steps(model, nstep))
        t0 = time.perf_counter()
        res = run_scenario(sc)
        whole.append(time.perf_counter() - t0)
        loop.append(res.metrics["wall_time_s"])
    out = {
        "scenario": sc.name,
        "controller": sc.controller.kind,
        "physics_steps": nstep,
        "bare_wall_s": min(bare),
        "run_loop_wall_s": min(loop),
        "paper_run_wall_s": min(whole),
        "single_vs_bare": min(loop) / min(bare),
        "single_sim_s_per_wall_s": sc.sim.duration / min(loop),
        "bare_sim_s_per_wall_s": sc.sim.duration / min(bare),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, mujoco {mujoco.__version__}",
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:>26}: {v:.4g}" if isinstance(v, float) else f"{k:>26}: {v}")


if __name__ == "__main__":
    main()
