"""Runs: trace contract, determinism, sensor honesty, divergence handling."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.outputs.files import write_run
from actuator_bench.runs.runner import TRACE_COLUMNS, run_scenario

REQUIRED = ("time theta_ref omega_ref alpha_ref theta_load omega_load theta_reducer omega_reducer theta_motor "
            "delta_theta theta_load_meas theta_motor_meas error u_command u friction_true torque_transmitted").split()


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_traces_have_the_contract_columns_one_sample_per_control_period(tmp_path):
    sc = load_scenario("paper_simulation", ["sim.duration=0.5"])
    res = run_scenario(sc)
    write_run(res, tmp_path)
    with np.load(tmp_path / "traces.npz") as z:
        assert set(REQUIRED) <= set(z.files)
        n = {z[k].shape for k in z.files}
        assert n == {(500,)}
        assert np.allclose(np.diff(z["time"]), 1e-3, rtol=0, atol=1e-12)
        # kinematic identities of eq (3): theta_s = N theta_e + dtheta, motor angle = gear * reducer angle
        assert np.allclose(z["theta_load"], z["theta_reducer"] + z["delta_theta"], atol=1e-12)
        assert np.allclose(z["theta_motor"], 50.0 * z["theta_reducer"], atol=1e-12)
        assert np.allclose(z["error"], z["theta_load"] - z["theta_ref"], atol=1e-12)
    for f in ("scenario.yaml", "metrics.json"):
        assert (tmp_path / f).stat().st_size > 0


def test_same_scenario_and_seed_give_bit_identical_traces(tmp_path):
    sc = load_scenario("paper_experiment", ["sim.duration=1.0", "metrics.settle=0"])
    write_run(run_scenario(sc), tmp_path / "a")
    write_run(run_scenario(sc), tmp_path / "b")
    assert _digest(tmp_path / "a" / "traces.npz") == _digest(tmp_path / "b" / "traces.npz")


def test_a_different_seed_changes_the_noisy_signals():
    a = run_scenario(load_scenario("paper_experiment", ["sim.duration=0.5", "metrics.settle=0"])).traces
    b = run_scenario(load_scenario("paper_experiment", ["sim.duration=0.5", "metrics.settle=0", "sim.seed=1"])).traces
    assert np.array_equal(a["theta_ref"], b["theta_ref"])
    assert not np.array_equal(a["theta_load_meas"], b["theta_load_meas"])


def test_encoder_quantisation_and_noise_are_as_configured():
    sc = load_scenario("paper_experiment", ["sim.duration=2.0", "sensors.load_encoder.noise_std=0.0"])
    tr = run_scenario(sc).traces
    q = 2 * np.pi / 65536
    counts = tr["theta_load_meas"] / q
    assert np.allclose(counts, np.round(counts), atol=1e-6)          # whole counts
    assert np.abs(tr["theta_load_meas"] - tr["theta_load"]).max() <= q / 2 + 1e-12
    sc = load_scenario("paper_simulation", ["sim.duration=2.0", "sensors.load_encoder.noise_std=1e-3"])
    tr = run_scenario(sc).traces
    resid = tr["theta_load_meas"] - tr["theta_load"]
    # 2000 samples: the sample std is within 10 % of 1e-3 with overwhelming probability
    assert np.std(resid) == pytest.approx(1e-3, rel=0.1)


def test_divergence_stops_says_when_and_keeps_what_was_recorded(tmp_path):
    sc = load_scenario("paper_simulation", ["sim.duration=1.0", "controller.kp=1e9", "plant.motors.torque_limit=1e12"])
    res = run_scenario(sc)
    assert res.diverged is not None
    assert 0 < res.diverged.step < 1000
    assert res.traces["time"].size == res.diverged.step
    assert np.all(np.isfinite(res.traces["theta_load"]))
    assert "t=" in str(res.diverged) and "step" in str(res.diverged)
    write_run(res, tmp_path)
    with np.load(tmp_path / "traces.npz") as z:
        assert z["time"].size == res.diverged.step


def test_pd_moves_sticks_at_reversals_and_keeps_headroom_on_paper_simulation():
    sc = load_scenario("paper_simulation")
    res = run_scenario(sc)
    tr = res.traces
    stuck = np.abs(tr["omega_reducer"]) < 1e-6
    assert np.abs(tr["theta_load"]).max() > 1.0          # leaves stiction: moves more than 1 rad
    assert 0.05 < stuck.mean() < 0.6                      # flat spots at the reversals (Fig. 7-left)
    assert res.metrics["u_max"] < 0.5 * sc.plant.torque_limit_output  # torque headroom
    assert TRACE_COLUMNS[0] == "time"


def test_controller_side_modules_import_without_mujoco():
    """observers, controllers, laws and sensors cannot reach the physics: they import with mujoco blocked."""
    import subprocess
    import sys

    code = ("import sys; sys.modules['mujoco'] = None\n"
            "import actuator_bench.control.laws, actuator_bench.control.sensors, actuator_bench.control.observers\n"
            "import actuator_bench.control.registry, actuator_bench.control.base\n"
            "assert 'actuator_bench.plant.stepper' not in sys.modules and 'actuator_bench.plant.builder' not in sys.modules\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
