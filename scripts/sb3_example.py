"""Train a Stable-Baselines3 agent on the normalised environment; judge it beside zero torque and the PD law.

    python scripts/sb3_example.py [--algo sac|ppo] [--timesteps N] [--seed S] [--set KEY=VALUE ...] [--out DIR]

The task is ``paper_simulation`` (the 3 rad, 0.05 Hz sine on the six-motor drive with Tustin friction and
backlash) with a 10 ms control period, for the duration given by ``--set sim.duration=...`` (default 20 s: one
period, 2000 steps per episode), in ``ActuatorEnv(..., normalize=True)``: the action in units of the drive's
torque limit, the observation in units of the reference's peaks, the reward -(e/Theta)^2 per step. The agent
trains ``--timesteps`` steps (seeded), then three policies run one episode each on the scenario's noise seed:
zero torque, the scenario's PD law (built from ``env.unwrapped.context`` and fed ``env.measurement(obs)``, its
torque divided by the limit) and the trained agent (deterministic). Printed: the task, the scales, the training
wall time and, per policy, the return, the mean reward per step, the judge's rms error and verdict, and how
many observations were clipped. ``--out DIR``: the model (``DIR/model.zip``) and the agent's episode as a run
directory (``DIR/agent``); without it nothing is written.

Needs stable-baselines3, not a dependency of actuator-bench (extra ``rl``; torch first, on this machine the
CPU wheel on disk: ``pip install torch==2.13.0``, then ``pip install -c constraints.txt -e '.[rl]'``). The
numbers it printed are in docs/api.md, section 6. Torch runs on one thread (``torch.set_num_threads(1)``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from actuator_bench.cli.argparsing import EXIT_BAD_INPUT, ArgumentParser
from actuator_bench.config.context import make_controller
from actuator_bench.env import ActuatorEnv
from actuator_bench.errors import ScenarioError

SCENARIO = "paper_simulation"
#: the task's overrides (a --set of the same key replaces one): a 10 ms control period (20 physics steps of
#: 0.5 ms), one 20 s period of the sine
TASK = ["sim.control_period=0.01", "sim.duration=20"]


def task(overrides: Sequence[str] = ()) -> list[str]:
    """The task's overrides with ``overrides`` (``KEY=VALUE``) after them, a key given there replacing the task's."""
    given = {o.split("=", 1)[0].strip() for o in overrides}
    return [o for o in TASK if o.split("=", 1)[0] not in given] + list(overrides)


def episode(env: ActuatorEnv, policy: Callable[[np.ndarray], Any], seed: int) -> dict[str, Any]:
    """One episode of ``policy`` (observation -> action in units of the torque limit): its return and judgement."""
    obs, _ = env.reset(seed=seed)
    ret, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        ret += reward
        steps += 1
        if terminated or truncated:
            break
    m = info["metrics"]
    return {"return": ret, "steps": steps, "reward_per_step": ret / steps, "rms_error": m["rms_error"],
            "max_error": m["max_error"], "acceptable": m["acceptable"], "violations": list(m["violations"]),
            "clipped_observations": info["clipped_observations"]}


def example(algo: str = "sac", timesteps: int = 10000, seed: int = 0, overrides: Sequence[str] = (),
            out: Path | None = None, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Train and evaluate (module docstring); returns the task, the scales, the training time and the three rows."""
    import torch
    from stable_baselines3 import PPO, SAC

    torch.set_num_threads(1)
    ov = task(overrides)
    env = ActuatorEnv(SCENARIO, overrides=ov, normalize=True)
    nz = env.normalization
    assert nz is not None
    sc = env.scenario
    log(f"task: {SCENARIO} with {' '.join(ov)}: {env.n_steps} steps of {env.control_period:g} s per episode")
    log(f"scales: torque {nz.torque:.4g} N*m, angle {nz.angle:.4g} rad, velocity {nz.velocity:.4g} rad/s, "
        f"acceleration {nz.acceleration:.4g} rad/s^2, error {nz.error:.4g} rad, bound {nz.bound:g}")
    model: Any = (SAC if algo == "sac" else PPO)("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - t0
    log(f"training: {algo.upper()}, {model.num_timesteps} steps, seed {seed}: {wall:.0f} s wall")

    ev = ActuatorEnv(SCENARIO, overrides=ov, normalize=True)
    pd = make_controller(ev.context)
    limit = nz.torque
    rows = {
        "zero torque": episode(ev, lambda o: np.zeros(1, dtype=np.float32), sc.sim.seed),
        f"PD (kp={sc.controller.kp:g}, kd={sc.controller.kd:g})":
            episode(ev, lambda o: np.array([pd.update(ev.measurement(o)) / limit], dtype=np.float32), sc.sim.seed),
    }
    agent = f"{algo.upper()} ({model.num_timesteps} steps)"
    rows[agent] = episode(ev, lambda o: model.predict(o, deterministic=True)[0], sc.sim.seed)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        model.save(out / "model.zip")
        assert ev.result is not None
        ev.result.write(out / "agent")
    log(f"{'policy':<24} {'return':>10} {'reward/step':>12} {'rms_error [rad]':>16} {'acceptable':>10} {'clipped':>8}")
    for name, r in rows.items():
        log(f"{name:<24} {r['return']:>10.4g} {r['reward_per_step']:>12.4g} {r['rms_error']:>16.4g} "
            f"{'yes' if r['acceptable'] else 'no':>10} {r['clipped_observations']:>8}")
        for v in r["violations"][:1]:
            log(f"    {name}: {v}")
    return {"task": ov, "steps_per_episode": env.n_steps, "scales": nz, "algo": algo,
            "timesteps": model.num_timesteps, "train_wall_s": wall, "rows": rows, "agent": agent}


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="sb3_example.py", description=__doc__.split("\n")[0])
    p.add_argument("--algo", choices=("sac", "ppo"), default="sac", help="the Stable-Baselines3 algorithm (default sac)")
    p.add_argument("--timesteps", type=int, default=10000, help="training steps (default 10000: 5 episodes)")
    p.add_argument("--seed", type=int, default=0, help="the training seed (default 0)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario override after the task's (e.g. sim.duration=5)")
    p.add_argument("--out", type=Path, default=None, help="write the model and the agent's run here")
    a = p.parse_args(argv)
    if a.timesteps < 1:
        p.error(f"--timesteps: expected an integer >= 1, got {a.timesteps}")
    if a.seed < 0:
        p.error(f"--seed: expected an integer >= 0, got {a.seed}")
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        p.error("stable-baselines3 is not installed: pip install torch==2.13.0 (the CPU wheel on this machine), "
                "then pip install -c constraints.txt -e '.[rl]'")
    try:
        ActuatorEnv(SCENARIO, overrides=task(a.overrides), normalize=True)     # the task's bad input, first
    except (ScenarioError, ValueError) as exc:
        sys.stderr.write(f"sb3_example.py: error: {exc}\n")
        return EXIT_BAD_INPUT
    example(a.algo, a.timesteps, a.seed, a.overrides, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
