#!/usr/bin/env python3
"""Speed of runs and sweeps against bare MuJoCo, measured in one process (ratios: machines are noisy).

single_vs_bare   wall time of the paper scenario run's loop (``run_scenario``: sensors, controller,
                 recorder, physics) / a bare ``mj_step`` loop over the same compiled model and
                 number of physics steps, writing the run's recorded inputs (motor ctrl and the
                 Stribeck qfrc_applied) before each step: the same trajectory, so the same solver
                 work (``single_vs_bare_at_rest``: a loop from rest with zero inputs, where the
                 solver has almost nothing to do). Best of ``--repeat``.
paper_run_wall_s wall time of the whole paper run, model build included.
sweep_vs_bare    wall time of a ``--sweep-n``-variant sweep of the paper scenario on mujoco.batch
                 (variants: observer alpha0 from 60 % to 140 % of the plant's, controller
                 ``--sweep-kind``), loop only / bare ``Batch.step`` of the same per-variant models
                 for the same number of physics steps with each variant's recorded inputs written
                 before each step (``sweep_vs_bare_at_rest``: from rest, zero inputs).
                 ``sweep_build_s`` (model builds and K calibration) is reported beside it.

Usage: python scripts/bench.py [--json] [--repeat 3] [--kind pd] [--sweep-n 64] [--sweep-kind paper_smooth]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from actuator_bench.batch import run_batch
from actuator_bench.laws import stribeck_passive
from actuator_bench.model import build_model
from actuator_bench.plant import Plant, applied_friction
from actuator_bench.runner import run_scenario
from actuator_bench.scenario import load_scenario


def bare_steps(model: mujoco.MjModel, nstep: int) -> float:
    """mj_step loop from rest with zero controls (the actuator never moves: the cheapest physics)."""
    data = mujoco.MjData(model)
    t0 = time.perf_counter()
    for _ in range(nstep):
        mujoco.mj_step(model, data)
    return time.perf_counter() - t0


class RecordingPlant(Plant):
    """The run's plant, also keeping every physics step's inputs (ctrl, qfrc_applied) for a replay."""

    def __init__(self, built, sc):
        super().__init__(built, sc)
        self.inputs: list[tuple[float, ...]] = []

    def advance(self) -> None:
        ir, d = self.ir, self.d
        for i in range(self.substeps):
            stri = stribeck_passive(d.qvel.item(ir), self.stiction, self.stribeck)
            d.qfrc_applied[ir] = stri
            self.inputs.append((d.ctrl.item(0), stri))
            mujoco.mj_step(self.m, d)
            if i == 0:
                self.friction_true = applied_friction(d.qfrc_constraint.item(ir), d.qfrc_damper.item(ir), stri)
                self.torque_transmitted = -d.qfrc_constraint.item(self.isl)
                self.u_applied = d.qfrc_actuator.item(ir)


def replay_steps(model: mujoco.MjModel, inputs: list[tuple[float, float]], ir: int) -> float:
    """mj_step loop over the same model and number of steps with the run's inputs (ctrl,
    qfrc_applied) written before each step: the same trajectory, none of the bench's Python."""
    data = mujoco.MjData(model)
    ctrl, qfa = data.ctrl, data.qfrc_applied
    t0 = time.perf_counter()
    for c, f in inputs:
        ctrl.fill(c)
        qfa[ir] = f
        mujoco.mj_step(model, data)
    return time.perf_counter() - t0


def replay_batch(models: list, inputs: dict, substeps: int) -> float:
    """Batch.step loop with every variant's recorded ctrl and qfrc_applied: the same trajectories."""
    b = mjbatch.Batch(models[0], nsim=len(models))
    b.set_models(models)
    ctrl, qfa = b.bind("ctrl"), b.bind("qfrc_applied")
    t0 = time.perf_counter()
    for c, f in zip(inputs["ctrl"], inputs["qfrc_applied"]):
        ctrl[:, :] = c
        for i in range(substeps):
            qfa[:, :] = f[i]
            b.step()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--kind", default=None, help="controller.kind (default: the scenario's)")
    ap.add_argument("--sweep-n", type=int, default=64, help="variants of the sweep benchmark (0: skip)")
    ap.add_argument("--sweep-kind", default="paper_smooth", help="controller.kind of the sweep variants")
    ap.add_argument("--sweep-duration", type=float, default=5.0, help="simulated seconds per sweep variant")
    args = ap.parse_args()
    overrides = [f"controller.kind={args.kind}"] if args.kind else []
    sc = load_scenario("paper_simulation", overrides)
    nstep = sc.sim.n_control * sc.sim.substeps
    model = build_model(sc).model
    bare, replay, loop, whole = [], [], [], []
    for _ in range(args.repeat):
        bare.append(bare_steps(model, nstep))
        t0 = time.perf_counter()
        res = run_scenario(sc)
        whole.append(time.perf_counter() - t0)
        loop.append(res.metrics["wall_time_s"])
        holder: list[RecordingPlant] = []
        run_scenario(sc, plant_factory=lambda b, s: holder.append(RecordingPlant(b, s)) or holder[-1])
        replay.append(replay_steps(model, holder[0].inputs, holder[0].ir))
    sweep = {}
    if args.sweep_n > 0:
        base = [f"controller.kind={args.sweep_kind}", f"sim.duration={args.sweep_duration}"]
        a0 = sc.plant.friction.coulomb
        scs = [load_scenario("paper_simulation", base + [f"controller.observer.coulomb={float(f * a0)!r}"])
               for f in np.linspace(0.6, 1.4, args.sweep_n)]
        t0 = time.perf_counter()
        models = [build_model(x).model for x in scs]
        build_s = time.perf_counter() - t0
        nsteps = scs[0].sim.n_control * scs[0].sim.substeps
        sb, sr, sl = [], [], []
        for _ in range(args.repeat):
            b = mjbatch.Batch(models[0], nsim=len(models))
            b.set_models(models)
            t0 = time.perf_counter()
            for _ in range(nsteps):
                b.step()
            sb.append(time.perf_counter() - t0)
            timing: dict = {}
            run_batch(scs, timing=timing)
            sl.append(timing["loop_s"])
            inputs: dict = {}
            run_batch(scs, inputs=inputs)
            sr.append(replay_batch(models, inputs, scs[0].sim.substeps))
        sweep = {
            "sweep_variants": len(scs),
            "sweep_controller": args.sweep_kind,
            "sweep_bare_wall_s": min(sr),
            "sweep_bare_at_rest_wall_s": min(sb),
            "sweep_loop_wall_s": min(sl),
            "sweep_build_s": build_s,
            "sweep_vs_bare": min(sl) / min(sr),
            "sweep_vs_bare_at_rest": min(sl) / min(sb),
            "sweep_sim_s_per_wall_s": len(scs) * args.sweep_duration / min(sl),
            "bare_batch_sim_s_per_wall_s": len(scs) * args.sweep_duration / min(sr),
        }
    out = {
        "scenario": sc.name,
        "controller": sc.controller.kind,
        "physics_steps": nstep,
        "bare_wall_s": min(replay),
        "bare_at_rest_wall_s": min(bare),
        "run_loop_wall_s": min(loop),
        "paper_run_wall_s": min(whole),
        "single_vs_bare": min(loop) / min(replay),
        "single_vs_bare_at_rest": min(loop) / min(bare),
        "single_sim_s_per_wall_s": sc.sim.duration / min(loop),
        "bare_sim_s_per_wall_s": sc.sim.duration / min(replay),
        **sweep,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, mujoco {mujoco.__version__}",
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:>26}: {v:.4g}" if isinstance(v, float) else f"{k:>26}: {v}")


if __name__ == "__main__":
    main()
