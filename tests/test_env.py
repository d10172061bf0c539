"""The Gymnasium environment: Gymnasium's own checker, the PD law stepped through it reproduces
``actuator-bench run`` (the independent expectation: the CLI's metrics.json), its reward and
episode semantics, its seeding, and that it hands out measurements only."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from actuator_bench.cli import main  # noqa: E402
from actuator_bench.config.context import make_controller  # noqa: E402
from actuator_bench.config.scenario import load_scenario  # noqa: E402
from actuator_bench.env import ENV_ID, NORMALIZED_ENV_ID, ActuatorEnv  # noqa: E402
from actuator_bench.judge.metrics import DETERMINISTIC_METRICS  # noqa: E402
from actuator_bench.runs.recorder import BLOCK_ROWS  # noqa: E402
from actuator_bench.runs.runner import run_scenario  # noqa: E402

SHORT = {"paper_simulation": ["sim.duration=0.6"], "paper_experiment": ["sim.duration=1.5"]}   # settle 1 s there
MEASUREMENT_FIELDS = {"time", "theta_ref", "omega_ref", "alpha_ref", "theta_load", "theta_motor", "omega_load",
                      "omega_motor"}


def episode(env: ActuatorEnv, policy, seed: int | None) -> tuple[list[np.ndarray], list[float], dict, bool, bool]:
    obs, info = env.reset(seed=seed)
    assert info == {}
    observations, rewards = [obs], []
    terminated = truncated = False
    while not (terminated or truncated):
        obs, r, terminated, truncated, info = env.step(np.array([policy(obs)]))
        observations.append(obs)
        rewards.append(r)
        if not (terminated or truncated):
            assert info == {} and env.result is None      # no truth during the episode
    return observations, rewards, info, terminated, truncated


@pytest.mark.parametrize("name", list(SHORT))
def test_gymnasium_check_env_passes_with_only_the_action_scale_recommendation(name):
    env = ActuatorEnv(name, overrides=SHORT[name][:0] + ["sim.duration=0.05", "metrics.settle=0"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    other = [str(w.message) for w in caught if "normalized space" not in str(w.message)]
    assert other == []      # the action is a torque in N*m by design (normalize=True for [-1, 1]: tests below)
    made = gymnasium.make(ENV_ID, scenario=name, overrides=["sim.duration=0.02", "metrics.settle=0"])
    check_env(made.unwrapped)
    assert made.unwrapped.observation_names == ActuatorEnv.observation_names


@pytest.mark.parametrize("name", list(SHORT))
def test_the_pd_law_stepped_through_the_env_reproduces_actuator_bench_run(name, tmp_path):
    out = tmp_path / "run"
    assert main(["run", name, *sum((["--set", o] for o in SHORT[name]), []), "--out", str(out)]) == 0
    ref = json.loads((out / "metrics.json").read_text())
    env = ActuatorEnv(name, overrides=SHORT[name])
    sc = env.scenario
    pd = make_controller(env.context)        # a PD controller instance (the scenario's kind is pd)
    assert type(pd).__name__ == "PD"
    observations, rewards, info, terminated, truncated = episode(env, lambda o: pd.update(env.measurement(o)),
                                                                 sc.sim.seed)
    assert truncated and not terminated and len(rewards) == sc.sim.n_control
    m = info["metrics"]
    for key in DETERMINISTIC_METRICS:
        a, b = m[key], ref[key]
        if isinstance(b, float) and math.isfinite(b):
            assert a == pytest.approx(b, rel=1e-9, abs=1e-12), key
        else:
            assert (a == b) or (b is None and not math.isfinite(a)), key
    assert m["acceptable"] == ref["acceptable"] and m["violations"] == ref["violations"]
    with np.load(out / "traces.npz") as z:
        tr = env.result.traces
        assert np.array_equal(tr["u_command"], z["u_command"]) and np.array_equal(tr["theta_load"], z["theta_load"])
        # the observations were the run's measurements
        obs = np.array(observations[:-1])
        names = env.observation_names
        assert np.array_equal(obs[:, names.index("theta_load")], z["theta_load_meas"])
        assert np.array_equal(obs[:, names.index("theta_motor")], z["theta_motor_meas"])
        assert np.array_equal(obs[:, names.index("omega_load")], z["omega_load_est"])
        assert np.array_equal(obs[:, names.index("time")], z["time"])
        # reward: -e_meas(t_{k+1})^2 * T, the return -T * sum_{k=1..n} e_meas(t_k)^2
        last = observations[-1]
        e_last = last[names.index("theta_load")] - last[names.index("theta_ref")]
        expected = -sc.sim.control_period * (np.sum(z["error_meas"][1:] ** 2) + e_last ** 2)
        assert sum(rewards) == pytest.approx(expected, rel=1e-12)
        assert last[names.index("time")] == pytest.approx(sc.sim.n_control * sc.sim.control_period)
    # the judged run writes like any run
    written = env.result.write(tmp_path / "env_run")
    assert json.loads((written / "metrics.json").read_text())["rms_error"] == m["rms_error"]


@pytest.mark.parametrize("blocks", [2, 1.5])
def test_with_noisy_encoders_the_observations_are_the_runs_readings_and_the_last_one_the_next_reading(blocks):
    # the noise is drawn a block of BLOCK_ROWS control steps at a time; n a multiple of it puts the
    # environment's extra sample at t_n alone in a block of its own, n = 1.5 blocks inside the last one
    T = 1e-3
    n = int(blocks * BLOCK_ROWS)
    noisy = ["sensors.load_encoder.noise_std=1e-4", "sensors.motor_encoder.noise_std=1e-4", "metrics.settle=0"]
    env = ActuatorEnv("paper_experiment", overrides=[f"sim.duration={n * T!r}", *noisy])
    assert env.n_steps == n and env.control_period == T
    pd = make_controller(env.context)
    observations, _, _, terminated, truncated = episode(env, lambda o: pd.update(env.measurement(o)), env.scenario.sim.seed)
    assert truncated and not terminated
    names = env.observation_names
    obs = np.array(observations)
    # the independent expectation of each reading: `run` of the same scenario, and of one more step
    # (its reading at t_n is the sample the environment adds; its first n steps are the run)
    run = run_scenario(load_scenario("paper_experiment", [f"sim.duration={n * T!r}", *noisy])).traces
    longer = run_scenario(load_scenario("paper_experiment", [f"sim.duration={(n + 1) * T!r}", *noisy])).traces
    assert longer["time"].size == n + 1 and np.array_equal(longer["u_command"][:n], run["u_command"])
    assert np.array_equal(env.result.traces["u_command"], run["u_command"])
    for field, trace in (("theta_load", "theta_load_meas"), ("theta_motor", "theta_motor_meas"),
                         ("omega_load", "omega_load_est"), ("time", "time"), ("theta_ref", "theta_ref")):
        col = obs[:, names.index(field)]
        assert np.array_equal(col[:n], run[trace]), field
        assert np.array_equal(col, longer[trace]), field
    noise = run["theta_load_meas"] - run["theta_load"]
    assert np.std(noise) == pytest.approx(1e-4, rel=0.1)      # the noise is there (16-bit counts: ~1e-4 rad)


def test_reset_seed_reseeds_the_sensor_noise_and_only_that():
    # noise of ~10 counts of the 16-bit load encoder, so that every reading shows it
    env = ActuatorEnv("paper_experiment", overrides=["sim.duration=0.05", "metrics.settle=0",
                                                     "sensors.load_encoder.noise_std=1e-3"])
    a = [env.reset(seed=3)[0]] + [env.step([5.0])[0] for _ in range(10)]
    b = [env.reset(seed=3)[0]] + [env.step([5.0])[0] for _ in range(10)]
    c = [env.reset(seed=4)[0]] + [env.step([5.0])[0] for _ in range(10)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))
    i = env.observation_names.index("theta_load")
    d = env.reset()[0]
    e = env.reset()[0]
    assert d[i] != e[i]                       # unseeded resets draw new noise
    ideal = ActuatorEnv("paper_simulation", overrides=["sim.duration=0.05"])   # ideal encoders: no noise to reseed
    assert np.array_equal(ideal.reset(seed=1)[0], ideal.reset(seed=2)[0])


def test_a_divergence_terminates_and_the_metrics_say_so():
    env = ActuatorEnv("paper_simulation", overrides=["sim.duration=1", "plant.motors.torque_limit=1e12"])
    obs, rewards, info, terminated, truncated = episode(env, lambda o: 1.0e13, 0)
    assert terminated and not truncated and len(rewards) < env.n_steps
    m = info["metrics"]
    assert m["status"] == "diverged" and m["acceptable"] is False and m["control_steps"] == len(rewards) - 1
    assert np.array_equal(obs[-1], obs[-2])    # the last valid observation, returned again
    with pytest.raises(RuntimeError, match="reset"):
        env.step([0.0])


def test_a_non_finite_action_is_refused_before_the_plant_and_the_episode_goes_on():
    # NaN used to reach MuJoCo ("Nan, Inf or huge value in CTRL"), end the episode as terminated and the run
    # judged "diverged": a physics claim about an agent's bad number. Refused instead, nothing stepped: the
    # episode continues exactly as one that never saw it
    env = ActuatorEnv("paper_experiment", overrides=["sim.duration=0.05", "metrics.settle=0"])
    ref = [env.reset(seed=2)[0]] + [env.step([3.0])[0] for _ in range(5)]
    got = [env.reset(seed=2)[0]]
    for k in range(5):
        if k == 2:
            for bad in (np.nan, np.inf, -np.inf):
                with pytest.raises(ValueError, match="finite"):
                    env.step([bad])
        got.append(env.step([3.0])[0])
    assert all(np.array_equal(x, y) for x, y in zip(ref, got))


def test_the_env_hands_out_measurements_only():
    env = ActuatorEnv("paper_experiment", overrides=["sim.duration=0.02", "metrics.settle=0"])
    assert set(env.observation_names) == MEASUREMENT_FIELDS
    assert env.observation_space.shape == (len(MEASUREMENT_FIELDS),)
    assert env.action_space.high[0] == env.scenario.plant.torque_limit_output == pytest.approx(180.0, rel=1e-15)
    assert env.action_space.low[0] == -env.action_space.high[0]
    ctx = env.context
    assert not hasattr(ctx, "plant")
    with pytest.raises(RuntimeError, match="reset"):
        env.step([0.0])
    with pytest.raises(ValueError, match="render_mode"):
        ActuatorEnv("paper_simulation", render_mode="human")
    sc = load_scenario("paper_simulation", ["sim.duration=0.01"])
    assert ActuatorEnv(sc).scenario is sc


def test_a_plugin_from_a_file_runs_in_the_env_as_in_run(tmp_path):
    import actuator_bench as ab
    from actuator_bench.control.plugins import resolve

    p = tmp_path / "mine.py"
    p.write_text("class Bang:\n    def __init__(self, ctx):\n        self.level = float(ctx.params.get('level', 30.0))\n"
                 "    def update(self, m):\n        return -self.level if m.theta_load > m.theta_ref else self.level\n")
    ov = ["sim.duration=0.5", f"controller.kind={p}:Bang", "controller.params.level=40"]
    ref = ab.run("paper_simulation", overrides=ov)
    env = ActuatorEnv("paper_simulation", overrides=ov)
    ctrl = resolve(env.scenario.controller.kind)(env.context)
    _, _, info, _, truncated = episode(env, lambda o: ctrl.update(env.measurement(o)), env.scenario.sim.seed)
    assert truncated and info["metrics"]["rms_error"] == ref.metrics["rms_error"]
    assert info["metrics"]["acceptable"] == ref.acceptable
    assert Path(env.scenario.controller.kind.split(":")[0]) == p


# ---- the normalised mode (normalize=True, NORMALIZED_ENV_ID)

def nameplate_limit(sc) -> float:
    """The drive's total output-shaft torque limit from the nameplate: count x peak torque per motor x gear [N*m]."""
    return sc.plant.motors.count * sc.plant.motors.peak_torque * sc.plant.gear_ratio


def run_actions(env: ActuatorEnv, actions, seed: int = 0) -> tuple[list[np.ndarray], list[float], dict]:
    observations, rewards, info = [env.reset(seed=seed)[0]], [], {}
    for a in actions:
        obs, r, terminated, truncated, info = env.step(np.array([a], dtype=env.action_space.dtype))
        observations.append(obs)
        rewards.append(r)
        if terminated or truncated:
            break
    return observations, rewards, info


@pytest.mark.parametrize("name", list(SHORT))
def test_normalised_check_envs_give_no_warning(name):
    ov = ["sim.duration=0.05", "metrics.settle=0"]
    for env in (ActuatorEnv(name, overrides=ov, normalize=True),
                gymnasium.make(ENV_ID, scenario=name, overrides=ov, normalize=True).unwrapped,
                gymnasium.make(NORMALIZED_ENV_ID, scenario=name, overrides=ov).unwrapped):
        assert env.normalization is not None
        assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)
        assert env.observation_space.dtype == np.float32 and np.all(np.isfinite(env.observation_space.high))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env)
        assert [str(w.message) for w in caught] == []
    with warnings.catch_warnings(record=True) as caught:     # and through gymnasium.make's passive checker
        warnings.simplefilter("always")
        made = gymnasium.make(NORMALIZED_ENV_ID, scenario=name, overrides=ov)
        obs, _ = made.reset(seed=0)
        while True:
            obs, _, terminated, truncated, _ = made.step(made.action_space.sample())
            assert made.observation_space.contains(obs)
            if terminated or truncated:
                break
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("name", list(SHORT))
def test_normalised_env_passes_stable_baselines3_check_env_without_warnings(name):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = ActuatorEnv(name, overrides=["sim.duration=0.05", "metrics.settle=0"], normalize=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []
    # the default mode: SB3's two recommendations are what the normalised mode is for
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(ActuatorEnv(name, overrides=["sim.duration=0.05", "metrics.settle=0"]), warn=True)
    msgs = [str(w.message) for w in caught]
    assert len(msgs) == 2 and any("normalized Box action space" in m for m in msgs) and any("float32" in m for m in msgs)


def test_the_normalised_action_is_that_fraction_of_the_nameplate_torque_limit():
    env = ActuatorEnv("paper_simulation", overrides=["sim.duration=0.01", "metrics.settle=0"], normalize=True)
    L = nameplate_limit(env.scenario)
    assert L == pytest.approx(180.0, rel=1e-15) and env.normalization.torque == L == env.context.torque_limit
    actions = [0.25, -0.5, 1.0, -1.0, 0.0, 0.125, 1.5, -2.0, 0.75, -0.0625]   # exact in float32
    _, _, info = run_actions(env, actions)
    tr = env.result.traces
    assert "metrics" in info and tr["u_command"].size == len(actions)
    assert np.array_equal(tr["u_command"], np.array(actions) * L)         # 0.25 -> 45 N*m, 1 -> 180 N*m, ...
    # beyond +-1 the drive clips (each motor at its limit): applied +-L, as any command beyond the limit
    assert tr["u"][6] == pytest.approx(L, rel=1e-12) and tr["u"][7] == pytest.approx(-L, rel=1e-12)
    assert np.allclose(tr["u"][[0, 1, 2, 3, 5]], np.array([0.25, -0.5, 1.0, -1.0, 0.125]) * L, rtol=1e-12, atol=0)
    # a drive with other motors: the limit follows its nameplate (4 motors of 0.5 N*m on a 30:1 gear: 60 N*m)
    other = ActuatorEnv("paper_simulation", overrides=["sim.duration=0.003", "plant.motors.count=4",
                                                       "plant.motors.torque_limit=0.5", "plant.gear_ratio=30"],
                        normalize=True)
    run_actions(other, [0.5, -1.0, 1.0])
    assert np.array_equal(other.result.traces["u_command"], np.array([30.0, -60.0, 60.0]))
    with pytest.raises(ValueError, match="finite"):
        other.reset(seed=0)
        other.step([np.nan])


def test_the_normalised_mode_changes_nothing_of_the_physics():
    ov = ["sim.duration=0.3", "metrics.settle=0", "sensors.load_encoder.noise_std=1e-4"]
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, 300).astype(np.float32)
    for acts in (np.zeros(300, dtype=np.float32), actions):
        plain = ActuatorEnv("paper_experiment", overrides=ov)
        norm = ActuatorEnv("paper_experiment", overrides=ov, normalize=True)
        L = nameplate_limit(plain.scenario)
        raw, _, info_p = run_actions(plain, [float(a) * L for a in acts], seed=7)
        scaled, _, info_n = run_actions(norm, list(acts), seed=7)
        tp, tn = plain.result.traces, norm.result.traces
        assert set(tp) == set(tn)
        for key in tp:
            assert np.array_equal(tp[key], tn[key], equal_nan=True), key
        for key in DETERMINISTIC_METRICS:
            a, b = info_p["metrics"][key], info_n["metrics"][key]
            assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), key
        assert info_p["metrics"]["violations"] == info_n["metrics"]["violations"]
        # the normalised observation is the measurement over its scale, to float32 precision
        scale = norm.observation_scale
        for r, s in zip(raw, scaled):
            assert s.dtype == np.float32 and np.array_equal(s, (r / scale).astype(np.float32))
            m = norm.measurement(s)
            back = np.array([getattr(m, n) for n in norm.observation_names])
            np.testing.assert_allclose(back, r, rtol=2 ** -23, atol=0)


def test_the_observation_scales_are_the_references_peaks_and_the_nameplate():
    # paper_experiment: a 0.5 rad, 0.5 Hz sine, gear 50, 1.5 s
    env = ActuatorEnv("paper_experiment", overrides=["sim.duration=1.5"], normalize=True)
    N, A, w = 50.0, 0.5, 2 * math.pi * 0.5
    assert env.scenario.plant.gear_ratio == N
    expected = np.array([1.5, A, A * w, A * w * w, A, N * A, A * w, N * A * w])
    np.testing.assert_allclose(env.observation_scale, expected, rtol=1e-15)
    assert env.normalization.error == A
    # a known state gives the known vector: t = 0.75 s, theta_ref = 0.5 sin(w t) ..., readings chosen
    from actuator_bench.control.sensors import Measurement

    m = Measurement()
    t = 0.75
    vals = dict(time=t, theta_ref=A * math.sin(w * t), omega_ref=A * w * math.cos(w * t),
                alpha_ref=-A * w * w * math.sin(w * t), theta_load=0.25, theta_motor=12.0, omega_load=-0.5,
                omega_motor=30.0)
    for k, v in vals.items():
        setattr(m, k, v)
    got = env._observe(m)
    want = np.array([0.5, math.sin(w * t), math.cos(w * t), -math.sin(w * t), 0.25 / A, 12.0 / (N * A),
                     -0.5 / (A * w), 30.0 / (N * A * w)], dtype=np.float32)
    np.testing.assert_allclose(got, want, rtol=2 ** -23, atol=1e-7)
    # the time entry runs from 0 to exactly 1; the reference entries stay in [-1, 1] and reach it
    obs, _, _ = run_actions(env, [0.0] * env.n_steps)
    o = np.array(obs)
    assert o[0, 0] == 0.0 and o[-1, 0] == 1.0 and np.all(np.diff(o[:, 0]) > 0)
    ref = o[:, 1:4]
    assert np.all(np.abs(ref) <= 1.0) and np.all(np.abs(ref).max(axis=0) > 0.999)


@pytest.mark.parametrize("ref", [
    ["reference.kind=chirp", "reference.amplitude=0.4", "reference.f0=0.5", "reference.f1=3", "reference.sweep_time=1",
     "reference.offset=0.1"],
    ["reference.kind=ramp", "reference.slope=-0.8", "reference.start=0.2", "reference.offset=0.3"],
    ["reference.kind=step", "reference.amplitude=-0.6", "reference.time=0.3", "reference.offset=0.2"],
])
def test_every_reference_kind_stays_within_its_scales(ref):
    env = ActuatorEnv("paper_simulation", overrides=["sim.duration=1.5", "metrics.settle=0", *ref], normalize=True)
    obs, _, _ = run_actions(env, [0.0] * env.n_steps)
    o = np.array(obs)
    assert np.all(np.abs(o[:, 1:4]) <= 1.0)
    assert np.abs(o[:, 1]).max() == pytest.approx(1.0, abs=1e-6)    # the peak angle is reached (sine, ramp, step)
    nz = env.normalization
    kind = env.scenario.reference.kind
    if kind == "ramp":
        # angle: the larger of |offset| and |offset + slope*(D - start)|; speed |slope|; no acceleration: Omega^2/Theta
        assert nz.angle == pytest.approx(abs(0.3 - 0.8 * 1.3)) and nz.velocity == pytest.approx(0.8)
        assert nz.acceleration == pytest.approx(0.8 ** 2 / nz.angle)
    if kind == "step":
        # no reference speed: the peak speed of a rest-to-rest move over Theta at the full torque on the nominal
        # inertia (load + reducer + 6 rotors x gear^2), sqrt(Theta * L / J)
        J = 10.77 + 0.01 + 6 * 1.42e-5 * 50 ** 2
        assert nz.angle == pytest.approx(0.4)
        assert nz.velocity == pytest.approx(math.sqrt(0.4 * 180.0 / J), rel=1e-12)
        assert nz.acceleration == pytest.approx(180.0 / J, rel=1e-12)


def test_the_scales_read_no_plant_truth():
    # poison the plant's truth (inertias, friction, play): the scales stay; the nominal inertia moves the one
    # scale that uses it (a step's speed), the nameplate's limit the torque
    base = ["sim.duration=0.5", "reference.kind=step", "reference.amplitude=1"]
    ref = ActuatorEnv("paper_simulation", overrides=base, normalize=True).normalization
    poisoned = ActuatorEnv("paper_simulation", overrides=[*base, "plant.load_inertia=40", "plant.friction.coulomb=30",
                                                          "plant.backlash.half_width=0.05", "plant.reducer_inertia=1",
                                                          "plant.motors.rotor_inertia=1e-4"], normalize=True)
    assert poisoned.normalization == ref
    nominal = ActuatorEnv("paper_simulation", overrides=[*base, "nominal.load_inertia=40"], normalize=True).normalization
    J = 40 + 0.01 + 6 * 1.42e-5 * 50 ** 2
    assert nominal.velocity == pytest.approx(math.sqrt(1.0 * 180.0 / J), rel=1e-12) != ref.velocity
    assert ActuatorEnv("paper_simulation", overrides=[*base, "plant.motors.torque_limit=0.3"],
                       normalize=True).normalization.torque == pytest.approx(90.0, rel=1e-15)
    assert set(ActuatorEnv.observation_names) == MEASUREMENT_FIELDS


def test_the_normalised_reward_is_minus_the_squared_error_over_its_scale():
    # zero torque: the plant stays at rest (friction holds it), the ideal encoders read 0, so e = -theta_ref and
    # over one whole period of a sine of amplitude Theta sum_{k=1..n} (theta_ref(t_k)/Theta)^2 = n/2 (n >= 3)
    ov = ["sim.duration=2", "sim.control_period=0.01", "reference.frequency=0.5", "metrics.settle=0"]
    env = ActuatorEnv("paper_simulation", overrides=ov, normalize=True)
    assert env.n_steps == 200 and env.normalization.error == 3.0
    _, rewards, info = run_actions(env, [0.0] * 200)
    assert len(rewards) == 200 and info["clipped_observations"] == 0
    assert sum(rewards) == pytest.approx(-100.0, rel=1e-12)
    assert info["metrics"]["rms_error"] == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)
    scaled = ActuatorEnv("paper_simulation", overrides=ov, normalize=True, error_scale=0.3)
    assert sum(run_actions(scaled, [0.0] * 200)[1]) == pytest.approx(-100.0 * 10 ** 2, rel=1e-12)
    # a moving episode: the return is -sum (e_meas/e_s)^2 over the traces' t_1 .. t_n-1 and the last observation
    env = ActuatorEnv("paper_experiment", overrides=["sim.duration=0.5", "metrics.settle=0"], normalize=True)
    pd = make_controller(env.context)
    L = nameplate_limit(env.scenario)
    obs, rewards = [env.reset(seed=1)[0]], []
    while True:
        o, r, terminated, truncated, info = env.step([pd.update(env.measurement(obs[-1])) / L])
        obs.append(o)
        rewards.append(r)
        if terminated or truncated:
            break
    e_s = env.normalization.error
    tr = env.result.traces
    last = env.measurement(obs[-1])            # the reading at t_n (float32-rounded in the observation)
    e_last_sq = (last.theta_load - last.theta_ref) ** 2
    expected = -(np.sum(tr["error_meas"][1:] ** 2) + e_last_sq) / e_s ** 2
    assert sum(rewards) == pytest.approx(expected, rel=1e-6)
    assert -1.0 < np.mean(rewards) < -1e-6             # a typical step's reward: O(1e-2 .. 1) here (README)


def test_a_reading_beyond_the_bound_is_clipped_warned_and_counted():
    # full torque for 0.5 s: the load's speed passes 2 velocity scales
    ov = ["sim.duration=0.5", "metrics.settle=0"]
    plain = ActuatorEnv("paper_simulation", overrides=ov)
    raw, _, _ = run_actions(plain, [plain.torque_limit] * plain.n_steps)
    env = ActuatorEnv("paper_simulation", overrides=ov, normalize=True, observation_bound=2.0)
    with pytest.warns(UserWarning, match="beyond the observation bound") as caught:
        scaled, _, info = run_actions(env, [1.0] * env.n_steps)
    assert len(caught) == 1                                       # once per episode
    x = np.array(raw) / env.observation_scale
    beyond = np.any(np.abs(x[:, 1:]) > 2.0, axis=1)
    assert 0 < beyond.sum() < len(raw)                            # the test clips something and not everything
    assert info["clipped_observations"] == env.clipped_observations == int(beyond.sum())
    s = np.array(scaled)
    np.testing.assert_array_equal(s, np.clip(x, -2.0, 2.0).astype(np.float32))
    assert all(env.observation_space.contains(o) for o in scaled)
    env.reset(seed=0)
    assert env.clipped_observations == 0


def test_normalised_mode_bad_input_is_one_line_naming_the_key():
    ov = ["sim.duration=0.01"]
    for kwargs, key in ((dict(normalize=True, angle_scale=-1.0), "angle_scale"),
                        (dict(normalize=True, velocity_scale=math.inf), "velocity_scale"),
                        (dict(normalize=True, observation_bound=0.0), "observation_bound"),
                        (dict(error_scale=0.1), "error_scale"),          # a scale without the normalised mode
                        (dict(normalize="yes"), "normalize")):
        with pytest.raises(ValueError, match=f"^{key}: ") as exc:
            ActuatorEnv("paper_simulation", overrides=ov, **kwargs)
        assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="^angle_scale: .*reference is 0"):
        ActuatorEnv("paper_simulation", overrides=[*ov, "reference.amplitude=0"], normalize=True)
    assert ActuatorEnv("paper_simulation", overrides=[*ov, "reference.amplitude=0"], normalize=True,
                       angle_scale=0.1).normalization.angle == 0.1


def test_registration_happens_on_import_and_make_by_module_works_without_it():
    import subprocess
    import sys

    code = ("import gymnasium\n"
            "assert 'actuator_bench/Actuator-v0' not in gymnasium.registry\n"      # no entry point in Gymnasium 1.x
            "env = gymnasium.make('actuator_bench.env:actuator_bench/ActuatorNormalized-v0', scenario='paper_simulation',"
            " overrides=['sim.duration=0.01'])\n"
            "assert env.unwrapped.normalization is not None and env.action_space.dtype.name == 'float32'\n"
            "env2 = gymnasium.make('actuator_bench/Actuator-v0', overrides=['sim.duration=0.01'], normalize=True)\n"
            "assert env2.unwrapped.normalization == env.unwrapped.normalization\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def _sb3_example():
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts" / "sb3_example.py"
    spec = importlib.util.spec_from_file_location("_sb3_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_sb3_example_refuses_bad_input_in_one_line(capsys):
    ex = _sb3_example()
    with pytest.raises(SystemExit) as stop:
        ex.main(["--timesteps", "0"])
    assert stop.value.code == 2 and capsys.readouterr().err.count("\n") == 1
    if importlib_util_find("stable_baselines3"):
        assert ex.main(["--set", "sim.duration=-1"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "sim.duration" in err


def importlib_util_find(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


@pytest.mark.slow
def test_the_sb3_example_trains_and_judges_in_a_tiny_version(tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import SAC

    import actuator_bench as ab

    ex = _sb3_example()
    lines: list[str] = []
    ov = ["sim.duration=1"]                          # 100 steps of 10 ms per episode
    res = ex.example("sac", 300, 0, ov, tmp_path / "out", log=lines.append)
    assert res["timesteps"] >= 300 and res["steps_per_episode"] == 100 and len(lines) >= 7
    rows = res["rows"]
    zero, pd_row, agent = rows["zero torque"], rows["PD (kp=10, kd=5)"], rows[res["agent"]]
    # zero torque: the load stays at rest, the ideal encoder reads 0: the return is -sum_k sin^2(2 pi 0.05 t_k)
    t = np.arange(1, 101) * 0.01
    assert zero["return"] == pytest.approx(-np.sum(np.sin(2 * np.pi * 0.05 * t) ** 2), rel=1e-12)
    # the PD law through the normalised env is the bench's pd run up to float32 rounding (the observations and
    # the action: a relative 6e-8 of each, ~1e-6 N*m of command; measured: 2e-10 of the rms here, 2e-9 over 20 s)
    run = ab.run("paper_simulation", overrides=[*ex.task(ov), "controller.kind=pd"])
    assert pd_row["rms_error"] == pytest.approx(run.metrics["rms_error"], rel=1e-6)
    assert pd_row["acceptable"] == run.acceptable
    # the saved agent, evaluated again, gives the same episode; its run directory holds its metrics
    model = SAC.load(tmp_path / "out" / "model.zip", device="cpu")
    env = ActuatorEnv("paper_simulation", overrides=ex.task(ov), normalize=True)
    again = ex.episode(env, lambda o: model.predict(o, deterministic=True)[0], env.scenario.sim.seed)
    assert again["return"] == agent["return"] and again["rms_error"] == agent["rms_error"]
    written = json.loads((tmp_path / "out" / "agent" / "metrics.json").read_text())
    assert written["rms_error"] == agent["rms_error"]
    assert math.isfinite(agent["return"]) and agent["return"] < 0
