"""IDIM from recordings (actuator_bench.studies.idim): the EMPS benchmark's IDIM-LS to the published digits,
the asymmetric model, the identified.json / nominal.yaml contract, and both estimators against simulated
EMPS loops of known truth (actuator_bench.studies.synthetic, itself checked against closed forms and an
ODE solver here)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, signal

from actuator_bench.config.overrides import nominal_overrides
from actuator_bench.config.scenario import load_scenario
from actuator_bench.errors import InputFileError, ScenarioError
from actuator_bench.studies import idim
from actuator_bench.studies.idim import decimate, identify, identify_from_recording, newey_west
from actuator_bench.studies.recording import Recording, load_recording
from actuator_bench.studies.synthetic import advance, ar1_disturbance, emps_command, simulate_axis

ROOT = Path(__file__).resolve().parents[1]
EMPS = ROOT / "data" / "emps" / "DATA_EMPS.mat"
#: the EMPS report's IDIM-LS (data/emps/README.md, the benchmark's README): value, relative sd [%]
PUBLISHED = {"inertia": (95.1089, 0.11), "viscous": (203.5034, 0.56), "coulomb": (20.3935, 0.50),
             "offset": (-3.1648, 1.40)}
PUBLISHED_ASYMMETRIC = {"inertia": (95.15, 2), "viscous_positive": (166.7, 1), "coulomb_positive": (20.14, 2),
                        "viscous_negative": (240.4, 1), "coulomb_negative": (20.63, 2)}   # value, printed decimals
#: the simulated axis (prismatic, SI)
TRUTH = {"inertia": 95.0, "viscous": 200.0, "coulomb": 20.0, "offset": -3.0}


@pytest.fixture(scope="module")
def emps() -> Recording:
    return load_recording(EMPS)


@pytest.fixture(scope="module")
def symmetric_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("emps_sym") / "out"
    return identify_from_recording(EMPS, "symmetric", out), out


@pytest.fixture(scope="module")
def asymmetric_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("emps_asym") / "out"
    return identify_from_recording(EMPS, "asymmetric", out), out


def _simulated(emps: Recording, *, delay: int = 0, seed: int | None = None) -> Recording:
    """The known axis in the EMPS loop (the recording's reference, gains and drive gain), 5e-8 m encoder,
    with an AR(1) force disturbance of 1.5 N rms and 0.2 s correlation when ``seed`` is given."""
    assert emps.reference is not None and emps.kp is not None and emps.kv is not None
    dist = None if seed is None else ar1_disturbance(emps.samples, emps.sample_period, 0.2, 1.5, seed)
    sim = simulate_axis(emps.reference, emps.sample_period, inertia=TRUTH["inertia"], viscous=TRUTH["viscous"],
                        coulomb=TRUTH["coulomb"], offset=TRUTH["offset"], kp=emps.kp, kv=emps.kv,
                        gain=emps.command_gain, delay=delay, quantum=5e-8, disturbance=dist)
    return Recording(path="simulated", layout="npz", units="m", time=sim["time"], position=sim["position"],
                     command=sim["command"], command_gain=emps.command_gain)


def _error_percent(f: idim.Fit) -> dict[str, float]:
    return {k: 100 * (f.value(k) - v) / abs(v) for k, v in TRUTH.items()}


# ---------------------------------------------------------------------------------------------------
# the benchmark's IDIM-LS on the real recording


def test_idim_ls_gives_the_published_emps_estimates_to_their_printed_digits(emps):
    f = identify(emps, "symmetric", "idim_ls")
    for name, (value, sd_percent) in PUBLISHED.items():
        assert round(f.value(name), 4) == value, name
        i = f.names.index(name)
        assert round(100 * f.sd_ls[i] / abs(f.beta[i]), 2) == sd_percent, name
    assert round(f.condition_number, 2) == 25.99
    assert round(f.relative_error_percent, 2) == 4.08
    assert f.lag == 0.0 and f.samples == (emps.samples - 49 + 9) // 10


def test_the_asymmetric_model_gives_the_published_values(emps):
    f = identify(emps, "asymmetric", "idim_ls")
    for name, (value, decimals) in PUBLISHED_ASYMMETRIC.items():
        assert round(f.value(name), decimals) == value, name


def test_scipy_decimate_does_not_reproduce_the_published_digits(emps, monkeypatch):
    # the negative control of the digit test: scipy's decimate pads 3 samples more and keeps the first sample
    # instead of the last; that alone moves Fv off the published 203.5034
    monkeypatch.setattr(idim, "decimate", lambda x, r, chain=None: signal.decimate(x, r, ftype="iir", zero_phase=True))
    f = identify(emps, "symmetric", "idim_ls")
    assert round(f.value("viscous"), 4) != 203.5034
    assert abs(f.value("viscous") - 203.5034) > 0.01


def test_decimate_keeps_every_tenth_sample_ending_on_the_last():
    n = 24792
    t = np.arange(n) * 1e-3
    x = np.sin(2 * np.pi * 0.5 * t)   # far inside the pass band (the edge is at 40 Hz)
    y = decimate(x, 10)
    assert y.size == math.ceil(n / 10)
    start = 10 - (10 * y.size - n)   # MATLAB's first kept sample (1-based)
    # an even-order Chebyshev type I low-pass has the gain -ripple at 0 Hz: -0.1 dB after both passes
    dc = 10 ** (-2 * 0.05 / 20)
    # away from the ends' padding transients; one sample off would differ by up to 3e-3
    np.testing.assert_allclose(y[10:-10], dc * x[start - 1::10][10:-10], atol=2e-4)
    assert start - 1 + 10 * (y.size - 1) == n - 1


def test_newey_west_gives_the_long_run_variance_of_a_correlated_mean():
    # the mean of an AR(1) series: var = sigma^2 (1 + rho)/(1 - rho)/m, nine times the white value at rho = 0.8
    m, rho = 40000, 0.8
    e = ar1_disturbance(m, 1.0, -1.0 / math.log(rho), 1.0, seed=3)
    X = np.ones((m, 1))
    white = float(newey_west(X, e - e.mean(), 0)[0, 0])
    hac = float(newey_west(X, e - e.mean(), 200)[0, 0])
    assert white == pytest.approx(1.0 / m, rel=0.05)
    assert hac / white == pytest.approx((1 + rho) / (1 - rho), rel=0.1)


# ---------------------------------------------------------------------------------------------------
# identify_from_recording: the acceptance of issue 19 and the files' contract


def test_identify_from_recording_on_emps_meets_the_acceptance(symmetric_run):
    doc, _ = symmetric_run
    assert doc["answer"]["estimator"] == "idim_ls" and doc["friction"] == "symmetric"
    assert doc["answer"]["why"].endswith("each estimator's values lie inside the other's intervals")
    for name, tol in (("inertia", 0.01), ("viscous", 0.01), ("coulomb", 0.01), ("offset", 0.05)):
        e, published = doc[name], PUBLISHED[name][0]
        assert abs(e["value"] - published) <= tol * abs(published), name
        assert e["ci95"][0] <= published <= e["ci95"][1], name
        assert e["ci95"][0] < e["value"] < e["ci95"][1]
    assert doc["units"] == {"position": "m", "force": "N", "inertia": "kg", "viscous": "N*s/m", "coulomb": "N",
                            "offset": "N"}
    assert doc["inertia"]["unit"] == "kg" and doc["viscous"]["unit"] == "N*s/m"
    assert round(doc["diagnostics"]["condition_number"], 2) == 25.99
    assert round(doc["diagnostics"]["relative_force_error_percent"], 2) == 4.08
    assert "viscous_positive" not in doc
    # both estimators reported, each with the benchmark's and the Newey-West deviations
    for est in ("idim_ls", "idim_lag"):
        p = doc["estimators"][est]["symmetric"]["parameters"]["viscous"]
        assert p["sd_hac"] > p["sd_ls"] > 0
    assert doc["estimators"]["idim_ls"]["symmetric"]["parameters"]["viscous"]["ci95"] == doc["viscous"]["ci95"]


def test_a_single_encoder_recording_reports_play_stiffness_and_load_inertia_not_determined(symmetric_run):
    doc, _ = symmetric_run
    for name in ("play", "stiffness", "load_inertia", "stiction"):
        assert doc[name]["value"] is None and doc[name]["determined"] is False and doc[name]["reason"], name
    assert "one encoder" in doc["play"]["reason"]


def test_the_asymmetric_identification_meets_the_acceptance(asymmetric_run):
    doc, _ = asymmetric_run
    assert doc["friction"] == "asymmetric" and "offset" in doc
    for name, (value, _) in PUBLISHED_ASYMMETRIC.items():
        assert abs(doc[name]["value"] - value) <= 0.02 * value, name
        assert doc[name]["friction"] == "asymmetric"
    for name in ("viscous", "coulomb", "offset"):   # the symmetric fit beside the asymmetric one
        assert doc[name]["friction"] == "symmetric"
        assert round(doc[name]["value"], 4) == PUBLISHED[name][0]


def test_the_written_files_are_the_document_and_a_nominal_the_bench_loads(symmetric_run):
    doc, out = symmetric_run
    assert sorted(p.name for p in out.iterdir()) == ["identified.json", "nominal.yaml"]
    assert json.loads((out / "identified.json").read_text()) == json.loads(json.dumps(doc))
    text = (out / "nominal.yaml").read_text()
    assert "prismatic" in text and "unit radius" in text and "[kg]" in text and "[N*s/m]" in text
    overrides = nominal_overrides(out / "nominal.yaml")
    assert sorted(k.split("=")[0] for k in overrides) == ["nominal.friction.coulomb", "nominal.friction.viscous",
                                                          "nominal.load_inertia"]
    sc = load_scenario("paper_simulation", overrides)
    assert sc.nominal.load_inertia == doc["inertia"]["value"]
    assert sc.nominal.friction.coulomb == doc["coulomb"]["value"]
    assert sc.nominal.friction.viscous == doc["viscous"]["value"]


def test_the_asymmetric_nominal_holds_the_symmetric_fit_and_says_so(asymmetric_run, symmetric_run):
    (doc, out), (sym, _) = asymmetric_run, symmetric_run
    sc = load_scenario("paper_simulation", nominal_overrides(out / "nominal.yaml"))
    assert sc.nominal.load_inertia == sym["inertia"]["value"] != doc["inertia"]["value"]
    assert "has no nominal keys: the symmetric fit is written" in (out / "nominal.yaml").read_text()


def test_refused_arguments_and_recordings_write_nothing(tmp_path, emps):
    out = tmp_path / "out"
    with pytest.raises(ScenarioError, match=r"--friction: expected symmetric or asymmetric, got 'both'"):
        identify_from_recording(EMPS, "both", out)
    with pytest.raises(ScenarioError, match="--estimator"):
        identify_from_recording(EMPS, "symmetric", out, estimator="idim_iv")
    bad = tmp_path / "bad.npz"
    np.savez(bad, time=emps.time, position=emps.position, command=emps.command, command_gain=35.0, units="inch")
    with pytest.raises(InputFileError, match="units is 'inch'"):
        identify_from_recording(bad, "symmetric", out)
    assert not out.exists()


def _npz(path: Path, rec: Recording, **changes) -> Path:
    cols = {"time": rec.time, "position": rec.position, "command": rec.command, **changes}
    np.savez(path, **cols, command_gain=rec.command_gain, units=rec.units)
    return path


def test_recordings_that_cannot_determine_the_model_are_refused_in_one_line(tmp_path, emps):
    cases = [
        (emps.window(0, 400), "has 400 samples"),
        # only the first plateau's outward motion: one direction
        (emps.window(0, 2000), "moves one way only"),
    ]
    for rec, fragment in cases:
        with pytest.raises(InputFileError, match=fragment) as info:
            identify(rec)
        assert "\n" not in str(info.value)
    slow = Recording(path="slow.npz", layout="npz", units="m", time=emps.time[::10] * 1.0,
                     position=emps.position[::10], command=emps.command[::10], command_gain=emps.command_gain)
    with pytest.raises(InputFileError, match=r"is sampled at 100 Hz"):
        identify(slow)


# ---------------------------------------------------------------------------------------------------
# the simulated truth: checked against closed forms and an ODE solver


def test_the_axis_simulation_matches_the_closed_form_and_sticks_below_breakaway():
    M, Fv, Fc, off = 95.0, 200.0, 20.0, -3.0
    f = 60.0
    q, v = 0.0, 0.0
    for _ in range(100):   # 100 ms from rest in 1 ms pieces
        q, v = advance(q, v, f, 1e-3, M, Fv, Fc, off)
    v_inf, tau = (f - off - Fc) / Fv, M / Fv
    assert v == pytest.approx(v_inf * (1 - math.exp(-0.1 / tau)), rel=1e-12)
    assert q == pytest.approx(v_inf * (0.1 - tau * (1 - math.exp(-0.1 / tau))), rel=1e-12)
    assert advance(0.0, 0.0, Fc + off - 1e-9, 1.0, M, Fv, Fc, off) == (0.0, 0.0)   # |f - offset| <= Fc: stays


def test_the_axis_simulation_through_a_reversal_matches_an_ode_solver():
    M, Fv, Fc, off = 95.0, 200.0, 20.0, -3.0
    f = -80.0   # decelerates from +0.05 m/s, crosses zero, moves backwards

    def rhs(_t, y, s):
        return [y[1], (f - off - Fv * y[1] - Fc * s) / M]

    hit = lambda _t, y, _s: y[1]   # noqa: E731
    hit.terminal = True
    a = integrate.solve_ivp(rhs, (0, 1), [0.0, 0.05], args=(1.0,), events=hit, rtol=1e-12, atol=1e-14)
    t0, y0 = float(a.t[-1]), a.y[:, -1]
    b = integrate.solve_ivp(rhs, (t0, 1), [y0[0], 0.0], args=(-1.0,), rtol=1e-12, atol=1e-14)
    q, v = advance(0.0, 0.05, f, 1.0, M, Fv, Fc, off)
    assert q == pytest.approx(float(b.y[0, -1]), abs=1e-10)
    assert v == pytest.approx(float(b.y[1, -1]), abs=1e-10)


def test_the_simulated_controller_is_the_emps_law_on_the_readings(emps):
    sim = simulate_axis(emps.reference[:3000], 1e-3, inertia=95.0, viscous=200.0, coulomb=20.0, offset=-3.0,
                        kp=160.18, kv=243.45, gain=35.15, quantum=5e-8)
    qm = sim["position"]
    qm_1, qm_2 = np.r_[qm[0], qm[:-1]], np.r_[qm[0], qm[0], qm[:-2]]
    qf, qf_1 = 0.5 * (qm + qm_1), 0.5 * (qm_1 + qm_2)   # README: qf(k) = (qm(k) + qm(k-1))/2
    law = np.clip(243.45 * (160.18 * (emps.reference[:3000] - qm) - (qf - qf_1) / 1e-3), -10, 10)
    np.testing.assert_allclose(sim["command"], law, atol=1e-9)
    assert np.all(np.abs(np.round(qm / 5e-8) * 5e-8 - qm) < 1e-15)   # quantised readings
    assert emps_command(1.0, 1.0, 0.0, -100.0, -100.0, 1e-3, 10.0) == 10.0   # saturation
    # the real recording's command is that law on its own readings (to the file's single-precision rounding)
    assert emps.reference is not None and emps.kp is not None and emps.kv is not None
    m2 = np.r_[emps.position[:2], emps.position[:-2]]
    real = emps.kv * (emps.kp * (emps.reference - emps.position) - (emps.position - m2) / (2e-3))
    assert np.max(np.abs(real - emps.command)[2:]) < 0.02


# ---------------------------------------------------------------------------------------------------
# both estimators against the simulated truth


@pytest.mark.parametrize("delay, expected_lag", [(0, 0.5), (1, 1.5)])
def test_idim_lag_finds_the_drive_timing_and_removes_the_bias_of_idim_ls(emps, delay, expected_lag):
    # noise-free loop: a zero-order hold acts half a sample after the command's sample, a one-sample delay 1.5
    rec = _simulated(emps, delay=delay)
    ls, lag = identify(rec, "symmetric", "idim_ls"), identify(rec, "symmetric", "idim_lag")
    assert lag.lag == pytest.approx(expected_lag, abs=0.15)
    e_ls, e_lag = _error_percent(ls), _error_percent(lag)
    assert e_ls["viscous"] < -1.5 and e_ls["coulomb"] > 1.0   # the zero alignment's bias
    for name in TRUTH:
        assert abs(e_lag[name]) < 0.5, (name, e_lag)


@pytest.mark.slow
def test_the_intervals_cover_the_truth_of_simulated_recordings(emps):
    # 12 seeds of a coloured force disturbance: idim_lag's Newey-West 95 % intervals cover each parameter in at
    # least 9 of them (a 95 % interval misses more than 3 of 12 with probability 0.2 %), and are as wide as the
    # seeds' actual scatter; the benchmark's white-residual intervals are far too narrow and miss
    seeds = range(12)
    fits = [identify(_simulated(emps, seed=s), "symmetric", "idim_lag") for s in seeds]
    for name, true in TRUTH.items():
        inside = sum(f.ci95(name)[0] <= true <= f.ci95(name)[1] for f in fits)
        assert inside >= 9, (name, inside)
        values = np.array([f.value(name) for f in fits])
        half = np.array([0.5 * (f.ci95(name)[1] - f.ci95(name)[0]) for f in fits])
        ratio = float(np.mean(half) / (1.96 * np.std(values - true, ddof=0)))
        assert 0.5 < ratio < 2.0, (name, ratio)
        limit = {"inertia": 0.01, "viscous": 0.08, "coulomb": 0.08, "offset": 0.25}[name]
        assert np.all(half < limit * abs(true)), (name, half)
    ls_inside = {n: sum(f.ci95_ls(n)[0] <= t <= f.ci95_ls(n)[1] for f in fits) for n, t in TRUTH.items()}
    assert ls_inside["viscous"] < 9 and ls_inside["coulomb"] < 9 and ls_inside["offset"] < 9, ls_inside


def test_a_simulated_npz_recording_identifies_end_to_end(tmp_path, emps):
    rec = _simulated(emps, seed=100)
    path = _npz(tmp_path / "sim.npz", rec)
    doc = identify_from_recording(path, "symmetric", tmp_path / "out", estimator="idim_lag")
    direct = identify(load_recording(path), "symmetric", "idim_lag")
    assert doc["answer"]["estimator"] == "idim_lag"
    for name in TRUTH:
        assert doc[name]["value"] == direct.value(name) and doc[name]["estimator"] == "idim_lag"
    assert doc["recording"]["layout"] == "npz" and doc["recording"]["samples"] == emps.samples


def test_a_rotary_recording_is_reported_in_rotary_units_without_the_prismatic_warning(emps):
    rec = _simulated(emps, seed=101)
    rotary = Recording(path="rotary", layout="npz", units="rad", time=rec.time, position=rec.position,
                       command=rec.command, command_gain=rec.command_gain)
    doc = idim.identification_document(rotary, "symmetric", cross_validate=False)
    assert doc["units"]["inertia"] == "kg*m^2" and doc["viscous"]["unit"] == "N*m*s/rad" and doc["offset"]["unit"] == "N*m"
    assert doc["recording"]["sha256"] is None and doc["recording"]["axis"] == "rotary"
    text = idim.nominal_yaml(doc)
    assert "prismatic" not in text and "[kg*m^2]" in text and "made in memory" in text
