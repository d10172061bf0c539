"""The judge: each acceptability metric against an independent expectation, and the verdict through the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.judge import metrics as M

DT = 1e-3


def _traces(n: int, **over: np.ndarray) -> dict[str, np.ndarray]:
    t = np.arange(n) * DT
    tr = {k: np.zeros(n) for k in M.METRIC_TRACES}
    tr["time"] = t
    tr.update(over)
    return tr


def test_saturation_is_measured_on_the_applied_torque_not_the_command() -> None:
    n = 1000
    u = np.full(n, 50.0)
    u[100:250] = 180.0          # 15 % at the limit, applied
    ucmd = np.full(n, 500.0)    # the command is always beyond it: irrelevant
    m = M.tracking_metrics(_traces(n, u=u, u_command=ucmd), 0.0, 180.0)
    assert m["saturation_fraction"] == pytest.approx(0.15, abs=1e-12)


@pytest.mark.parametrize("chunk", [M.CHUNK, 7])
def test_contact_reversals_count_flank_to_flank_changes_only(chunk: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(M, "CHUNK", chunk)
    j0 = 0.01
    # a square wave between the flanks (+-1.5 j0), 40 half-periods, with excursions into the play that
    # return to the same flank (no reversal) and noise inside the play
    n = 4000
    k = np.arange(n)
    d = 0.015 * np.sign(np.sin(2 * np.pi * k / 200 + 0.1))
    d[np.arange(50, n, 200)] = 0.0                     # into the play and back to the same flank
    d[np.arange(60, n, 200)] = 0.009
    tr = _traces(n, delta_theta=d, alpha_ref=np.sin(2 * np.pi * k / 2000 + 0.1))
    r = M.reversal_metrics(tr, 0.0, j0)
    want = int(np.count_nonzero(np.diff(np.sign(np.sin(2 * np.pi * k / 200 + 0.1)))))   # zero crossings of the wave
    want_ref = int(np.count_nonzero(np.diff(np.sign(np.sin(2 * np.pi * k / 2000 + 0.1)))))
    assert (want, want_ref) == (40, 4)
    assert r["contact_reversals"] == want and r["reference_reversals"] == want_ref
    assert r["excess_reversal_rate"] == pytest.approx((want - want_ref) / 4.0, rel=1e-12)
    first = int(np.flatnonzero(np.diff(np.sign(np.sin(2 * np.pi * k / 200 + 0.1))))[0]) + 1
    assert r["_first_reversal_time"] == pytest.approx(first * DT, abs=1e-12)


def test_error_growth_of_an_exponential_envelope_and_the_chirp_discount() -> None:
    n = 40000
    t = np.arange(n) * DT
    sigma = 0.05
    e = 1e-2 * np.exp(sigma * t) * np.sin(2 * np.pi * 2.0 * t)
    g, e4, e2, _ = M.error_growth(_traces(n, error=e, omega_ref=np.ones(n)), 0.0)
    # rms of the exponential over the quarters: ratio exp(2*sigma*T/4) to first order (integral of exp(2 sigma t))
    T = n * DT
    def band(a: float, b: float) -> float:
        return math.sqrt((math.exp(2 * sigma * b) - math.exp(2 * sigma * a)) / (2 * sigma * (b - a)) / 2)
    assert g == pytest.approx(band(0.75 * T, T) / band(0.25 * T, 0.5 * T), rel=2e-3)
    # the same error with a reference whose velocity rms doubled between the quarters counts half as much
    w = np.where(t >= 0.75 * T, 2.0, 1.0)
    g2, *_ = M.error_growth(_traces(n, error=e, omega_ref=w), 0.0)
    assert g2 == pytest.approx(g / 2.0, rel=1e-9)


def test_error_growth_is_not_discounted_by_a_constant_amplitude_sine_s_phase() -> None:
    # 12 s of the built-in 0.05 Hz, 3 rad sine: its second quarter (3-6 s) holds the velocity reversal
    # at 5 s, its last (9-12 s) the peak speed at 10 s, so the velocity's rms grows 3x between them
    # while its amplitude does not. An error growing as exp(t/4) is an instability whatever the
    # reference does: the growth must be that of the error alone (closed form), not a third of it.
    n = 12000
    t = np.arange(n) * DT
    w = 3.0 * 2 * np.pi * 0.05 * np.cos(2 * np.pi * 0.05 * t)
    sigma = 0.25
    e = 1e-2 * np.exp(sigma * t) * np.sin(2 * np.pi * 2.0 * t)
    g, *_ = M.error_growth(_traces(n, error=e, omega_ref=w), 0.0)
    T = n * DT

    def band(a: float, b: float) -> float:
        return math.sqrt((math.exp(2 * sigma * b) - math.exp(2 * sigma * a)) / (2 * sigma * (b - a)) / 2)
    want = band(0.75 * T, T) / band(0.25 * T, 0.5 * T)          # exp(1.5) = 4.5
    assert want > 4.0
    assert g == pytest.approx(want, rel=5e-3)
    # a chirp-like reference whose velocity amplitude grows linearly from 1 to 4 rad/s, with an error
    # proportional to it: discounted by the amplitude's growth from the 2nd quarter's end (2.5) to the
    # run's (4), so an error that merely follows the speed is not judged as growing
    env = 1.0 + 3.0 * t / T
    wc = env * np.cos(2 * np.pi * 1.0 * t)
    ec = 1e-2 * env * np.sin(2 * np.pi * 7.0 * t)
    gc, *_ = M.error_growth(_traces(n, error=ec, omega_ref=wc), 0.0)

    def ms(a: float, b: float) -> float:    # mean of env^2 over [a, b], closed form of a linear ramp
        ea, eb = 1.0 + 3.0 * a / T, 1.0 + 3.0 * b / T
        return (eb ** 3 - ea ** 3) / (3 * (eb - ea))
    want_c = math.sqrt(ms(0.75 * T, T) / ms(0.25 * T, 0.5 * T)) / (4.0 / 2.5)
    assert gc == pytest.approx(want_c, rel=5e-3) and gc < 1.2


def test_chatter_is_the_rms_above_the_cutoff() -> None:
    n = 20000
    t = np.arange(n) * DT
    u = 50.0 * np.sin(2 * np.pi * 0.5 * t) + 7.0 * np.sin(2 * np.pi * 150.0 * t)
    ch = M.chatter_rms(u, 0, n, DT, 20.0)
    assert ch == pytest.approx(7.0 / math.sqrt(2.0), rel=0.01)   # 150 Hz passes, 0.5 Hz is stopped by ~1e-9
    # a slow sine alone: the filter passes |H(0.5 Hz)| = 40**-4 = 4e-7 of it, the window's leakage little more
    assert M.chatter_rms(50.0 * np.sin(2 * np.pi * 0.5 * t), 0, n, DT, 20.0) < 0.02
    # at the cutoff a 4th-order Butterworth passes 1/sqrt(2) of the amplitude, an octave below 1/sqrt(257)
    for f, gain in ((20.0, 1.0 / math.sqrt(2.0)), (10.0, 1.0 / math.sqrt(257.0))):
        ch = M.chatter_rms(50.0 * np.sin(2 * np.pi * f * t), 0, n, DT, 20.0)
        assert ch == pytest.approx(50.0 / math.sqrt(2.0) * gain, rel=0.02)


def test_chatter_equals_scipys_butterworth_filter() -> None:
    """Second method: scipy's own 4th-order Butterworth high-pass (second-order sections, started in
    steady state on u[a]) over coloured noise on a slow sine and an offset, at cutoffs from 0.01 Hz to
    near Nyquist; the package computes it without scipy (numpy FFT convolution)."""
    from scipy.signal import butter, lfilter, sosfilt, sosfilt_zi

    rng = np.random.default_rng(7)
    n = 120_000
    t = np.arange(n) * DT
    u = 40.0 * np.sin(2 * np.pi * 0.3 * t) + lfilter([1.0], [1.0, -0.9], rng.normal(size=n)) + 5.0
    for a, b, fc, dt in ((1234, n, 20.0, DT), (1234, 1300, 20.0, DT), (0, n, 0.01, DT), (5, 90_000, 450.0, DT),
                         (0, n, 3.0, 1e-4), (0, 3, 20.0, DT)):
        sos = butter(4, fc, btype="highpass", fs=1.0 / dt, output="sos")
        y, _ = sosfilt(sos, u[a:b], zi=sosfilt_zi(sos) * u[a])
        assert M.chatter_rms(u, a, b, dt, fc) == pytest.approx(math.sqrt(float(np.mean(y * y))), rel=1e-9)
        h = M.butter_highpass_impulse(4, fc, dt, max_taps=4000)
        impulse = np.zeros(h.size)
        impulse[0] = 1.0
        assert np.max(np.abs(h - sosfilt(sos, impulse))) < 1e-10 * np.max(np.abs(h))   # rounding of either recursion


def test_the_judge_does_not_import_scipy() -> None:
    """``scipy.signal`` takes about a second to import: a run's judge must not need it."""
    code = ("import sys, numpy as np; from actuator_bench.judge import metrics as M; "
            "M.chatter_rms(np.arange(5000.0) % 7, 0, 5000, 1e-3, 20.0); print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_error_growth_after_a_fault_is_judged_on_the_faulted_plant() -> None:
    """A fault at t = 10 s of a 20 s run steps a sine error's amplitude 2.5x: without the fault in
    the scenario that is growth 2.5 (> 2), with it the window starts at 10 s and the error is
    steady (growth 1 to round-off); an error growing as exp(0.2 t) after the fault is still flagged
    with the closed-form ratio of the quarter rms of [10, 20] s."""
    n = 20000
    t = np.arange(n) * DT
    s = np.sin(2 * np.pi * 2.0 * t)
    step = 1e-2 * np.where(t >= 10.0, 2.5, 1.0) * s
    # a 0.2 Hz reference: its 5 s period fits the 10 s after the fault (on a window shorter than one
    # period growth is not judged: test_growth_is_not_judged_on_a_window_shorter_than_the_reference_period)
    base = ["sim.duration=20", "reference.frequency=0.2"]
    fault = base + ["plant.faults=[{time: 10, kind: open, motor: 1}]"]
    plain, faulted = load_scenario("paper_simulation", base), load_scenario("paper_simulation", fault)
    tr = _traces(n, error=step, omega_ref=np.ones(n))
    v = M.judge(tr, plain, None)
    assert v["error_growth"] == pytest.approx(2.5, rel=1e-3) and not v["acceptable"]
    assert v["violations"][0].startswith("tracking error grows")
    w = M.judge(tr, faulted, None)
    assert w["error_growth"] == pytest.approx(1.0, rel=1e-3) and w["acceptable"], w["violations"]
    sigma = 0.2
    grow = 1e-2 * np.exp(sigma * np.maximum(t - 10.0, 0.0)) * s
    g = M.judge(_traces(n, error=grow, omega_ref=np.ones(n)), faulted, None)

    def band(a: float, b: float) -> float:   # rms of exp(sigma (t - 10)) * sine over [a, b]
        return math.sqrt((math.exp(2 * sigma * (b - 10)) - math.exp(2 * sigma * (a - 10))) / (2 * sigma * (b - a)) / 2)
    assert g["error_growth"] == pytest.approx(band(17.5, 20.0) / band(12.5, 15.0), rel=5e-3)
    assert not g["acceptable"]


def test_verdict_names_number_bound_and_time() -> None:
    sc = load_scenario("paper_simulation", ["sim.duration=1.0"])
    n = 1000
    C = np.zeros(n)
    C[421] = 3512.0
    out = M.judge(_traces(n, torque_transmitted=C), sc, None)
    assert out["acceptable"] is False
    assert out["violations"] == ["transmitted torque 3512 N*m > gear_peak_torque 360 N*m at t=0.421 s"]
    assert M.judge(_traces(n), sc, None)["acceptable"] is True
    assert M.judge(_traces(n), sc, (0.5, 500, "mjWARN_BADQACC x1"))["acceptable"] is False


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "actuator_bench", *args], capture_output=True, text=True)


@pytest.mark.slow
def test_a_limit_cycling_run_is_unacceptable_exits_0_and_says_why(tmp_path) -> None:
    # pid at 3.2 Hz on the paper's plant: the load hammers from flank to flank (~8 Hz)
    out = tmp_path / "pid"
    p = _cli("run", "paper_simulation", "--set", "controller.kind=pid", "--set", "controller.pid.bandwidth_hz=3.2",
             "--set", "sim.duration=5", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "UNACCEPTABLE: drive-train limit cycle" in p.stdout
    m = json.loads((out / "metrics.json").read_text())
    assert m["acceptable"] is False and m["violations"][0].startswith("drive-train limit cycle")
    # independent look at the traces: the load changes flank many times per second
    with np.load(out / "traces.npz") as z:
        d, t = z["delta_theta"], z["time"]
    s = np.sign(d[np.abs(d) > 0.01])
    assert np.count_nonzero(np.diff(s)) / (t[-1] - t[0]) > 5.0
    ok = _cli("run", "paper_simulation", "--set", "sim.duration=5", "--out", str(tmp_path / "pd"))
    assert ok.returncode == 0 and "UNACCEPTABLE" not in ok.stdout
    assert json.loads((tmp_path / "pd" / "metrics.json").read_text())["acceptable"] is True


@pytest.mark.slow
def test_compare_ranks_only_acceptable_variants(tmp_path) -> None:
    p = _cli("compare", "paper_simulation", "--variants", "pd,pid,paper_smooth,paper", "--set", "sim.duration=5",
             "--set", "controller.pid.bandwidth_hz=3.2", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    doc = json.loads((tmp_path / "compare.json").read_text())
    v = doc["variants"]
    assert v["pid"]["acceptable"] is False and "pid" not in doc["ranking"]
    assert doc["ranking"] == sorted([n for n in v if v[n]["acceptable"]], key=lambda n: v[n]["rms_error"])
    assert doc["ranking"][0] == "paper_smooth" and v["pid"]["rms_error"] < v["paper_smooth"]["rms_error"]
    assert "UNACCEPTABLE" in [ln for ln in p.stdout.splitlines() if " pid " in ln][0]


@pytest.mark.slow
def test_sweep_summary_per_kind(tmp_path) -> None:
    p = _cli("sweep", "paper_simulation", "--grid", "controller.kind=pd,pid", "--grid", "controller.pid.bandwidth_hz=1,3.2",
             "--set", "sim.duration=3", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["pd"]["count"] == 2 and s["pd"]["acceptable_fraction"] == 1.0
    assert s["pid"]["count"] == 2 and s["pid"]["acceptable_fraction"] == 0.5
    # an unacceptable row is worse than any acceptable one, however small its error
    assert "controller.pid.bandwidth_hz=3.2" in s["pid"]["worst"]["overrides"] and s["pid"]["worst"]["violations"]


@pytest.mark.slow
def test_compare_of_every_kind_reports_verdict_and_loop_margins(tmp_path) -> None:
    from actuator_bench.control.registry import CONTROLLER_KINDS, EXPERIMENT_KINDS, REGISTRY

    p = _cli("compare", "paper_simulation", "--set", "sim.duration=0.3", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    doc = json.loads((tmp_path / "compare.json").read_text())
    # the experiments are not compared (nor a kind bound to one rig: Kind.compared False, the emps loop)
    assert set(doc["variants"]) == set(CONTROLLER_KINDS) - set(EXPERIMENT_KINDS) - {k for k in REGISTRY
                                                                                   if not REGISTRY[k].compared}
    for name, m in doc["variants"].items():
        assert isinstance(m["acceptable"], bool) and isinstance(m["violations"], list), name
        assert {"rigid", "contact"} <= set(m["loop"]) and "stable" in m["loop"]["contact"], name


@pytest.mark.slow
def test_compare_and_analyze_without_viscous_friction_exit_0_with_complete_json(tmp_path) -> None:
    # nominal viscous friction 0 is a valid model (the nominal rigid loop is then a double integrator, on
    # which python-control's stability_margins raises): compare simulated every variant, then crashed
    # before compare.json; analyze crashed for every PD-based kind
    from actuator_bench.control.registry import CONTROLLER_KINDS, EXPERIMENT_KINDS, REGISTRY
    from actuator_bench.judge.analysis import MARGIN_KEYS

    p = _cli("compare", "paper_simulation", "--set", "sim.duration=0.2", "--set", "nominal.friction.viscous=0",
             "--out", str(tmp_path))
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    doc = json.loads((tmp_path / "compare.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert set(doc["variants"]) == set(CONTROLLER_KINDS) - set(EXPERIMENT_KINDS) - {k for k in REGISTRY
                                                                                   if not REGISTRY[k].compared}
    for name, m in doc["variants"].items():
        for loop in ("rigid", "contact"):
            lo = m["loop"][loop]
            assert set(MARGIN_KEYS) <= set(lo) and isinstance(lo["stable"], bool), (name, loop)
            assert {k for k in MARGIN_KEYS if lo[k] is None} == set(lo["null_reasons"]), (name, loop)
    p = _cli("analyze", "paper_simulation", "--set", "nominal.friction.viscous=0", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert isinstance(out["stable"], bool) and out["nominal"]["margins"]["phase_margin_deg"] is not None
    assert "gain_margin_db" in out["nominal"]["margins"]["null_reasons"]   # at the undamped mode: not defined


@pytest.mark.slow
def test_analyze_answers_for_every_kind() -> None:
    from actuator_bench.control.registry import CONTROLLER_KINDS, EXPERIMENT_KINDS

    for kind in CONTROLLER_KINDS:
        p = _cli("analyze", "paper_simulation", "--set", f"controller.kind={kind}", "--json")
        if kind in EXPERIMENT_KINDS:   # no loop: refused in one line
            assert p.returncode == 2 and "controller.kind" in p.stderr and p.stderr.count("\n") == 1, (kind, p.stderr)
            continue
        assert p.returncode == 0, (kind, p.stderr)
        out = json.loads(p.stdout)
        assert isinstance(out["stable"], bool) and "limit_cycle" in out["plant"] and "margins" in out["nominal"], kind


def _band_rms(sigma: float, a: float, b: float) -> float:
    """rms over [a, b] of exp(sigma t) sin(...) (a fast carrier: the mean of sin^2 is 1/2), closed form."""
    return math.sqrt((math.exp(2 * sigma * b) - math.exp(2 * sigma * a)) / (2 * sigma * (b - a)) / 2)


def test_a_2_s_pd_run_of_paper_simulation_is_acceptable_with_growth_not_judged(tmp_path, cli_in_process) -> None:
    """The built-in sine's period is 20 s: over 2 s the PD's lag rises with the speed (error rms of the
    last quarter 2.02x the second's, judged "grows" before), which no window shorter than a period can
    tell from an instability. The run is physically acceptable, growth null and said not judged; the
    20 s run of the same scenario is judged (and acceptable)."""
    r = cli_in_process("run", "paper_simulation", "--set", "sim.duration=2", "--out", tmp_path / "short")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "short" / "metrics.json").read_text())
    assert m["acceptable"] is True and m["violations"] == []
    assert m["error_growth"] is None and m["error_growth_judged"] is False
    assert "shorter than one period of the sine reference (20 s)" in m["error_growth_reason"]
    # the summary line names the verdict as what it is, next to the tracking score, and says growth was not judged
    line = r.stdout.strip().splitlines()[-1]
    assert f"rms_error {m['rms_error']:.6g} rad, physically acceptable (error growth not judged: " in line
    # without the period rule the quarters' ratio is above the bound: the traces, judged by hand
    with np.load(tmp_path / "short" / "traces.npz") as z:
        e, t = z["error"], z["time"]
    q = len(e) // 4
    rms = [math.sqrt(float(np.mean(e[i * q:(i + 1) * q] ** 2))) for i in range(4)]
    assert rms[3] / rms[1] > 2.0 and rms[3] > 1e-3 and t[-1] - t[0] + DT == pytest.approx(2.0)


def test_growth_is_not_judged_on_a_window_shorter_than_the_reference_period() -> None:
    """An error growing as exp(0.1 t) under the built-in 0.05 Hz sine (period 20 s): on 40 s it is
    flagged with the closed-form quarter ratio; cut to 10 s (half a period) growth is not judged."""
    sigma = 0.1
    long_sc = load_scenario("paper_simulation", ["sim.duration=40"])
    n = 40000
    t = np.arange(n) * DT
    e = 1e-2 * np.exp(sigma * t) * np.sin(2 * np.pi * 3.0 * t)
    w = 3.0 * 2 * np.pi * 0.05 * np.cos(2 * np.pi * 0.05 * t)
    v = M.judge(_traces(n, error=e, omega_ref=w), long_sc, None)
    assert v["error_growth_judged"] is True and v["error_growth_reason"] is None
    assert v["error_growth"] == pytest.approx(_band_rms(sigma, 30, 40) / _band_rms(sigma, 10, 20), rel=5e-3)
    assert not v["acceptable"] and v["violations"][0].startswith("tracking error grows")
    short_sc = load_scenario("paper_simulation", ["sim.duration=10"])
    k = 10000
    s = M.judge(_traces(k, error=e[:k], omega_ref=w[:k]), short_sc, None)
    g_raw, *_ = M.error_growth(_traces(k, error=e[:k], omega_ref=w[:k]), 0.0)
    assert g_raw == pytest.approx(_band_rms(sigma, 7.5, 10) / _band_rms(sigma, 2.5, 5), rel=5e-3)
    assert s["error_growth_judged"] is False and math.isnan(s["error_growth"]) and s["acceptable"], s["violations"]
    assert "10 s shorter than one period of the sine reference (20 s)" in s["error_growth_reason"]


def test_reference_period_of_each_kind() -> None:
    from actuator_bench.control.reference import ChirpReference, RampReference, SineReference, StepReference

    assert M.reference_period(SineReference(frequency=0.5), 3.0, 9.0) == 2.0
    # chirp 0.2 -> 2 Hz over 9 s: f(t) = 0.2 + 0.2 t; over [1, 10] s the slowest is f(1) = 0.4 Hz
    c = ChirpReference(f0=0.2, f1=2.0, sweep_time=9.0)
    assert M.reference_period(c, 1.0, 10.0) == pytest.approx(2.5, rel=1e-12)
    down = ChirpReference(f0=2.0, f1=0.5, sweep_time=10.0)   # a downward sweep: the slowest is at the window's end
    assert M.reference_period(down, 0.0, 4.0) == pytest.approx(1 / (2.0 - 0.15 * 4.0), rel=1e-12)
    assert M.reference_period(down, 2.0, 30.0) == pytest.approx(2.0, rel=1e-12)   # f1 after the sweep
    assert M.reference_period(ChirpReference(f0=0.0, f1=1.0), 0.0, 5.0) == math.inf
    assert M.reference_period(StepReference(), 0.0, 1.0) == 0.0 and M.reference_period(RampReference(), 0.0, 1.0) == 0.0


@pytest.mark.parametrize("kind, key", [("step", "time"), ("ramp", "start")])
def test_a_step_or_ramp_after_the_second_quarter_starts_is_not_judged_as_growth(kind: str, key: str) -> None:
    """A step (ramp) at 6 s of a 10 s window: the error is zero before it and settles to a constant
    after it, which the quarter ratio (2.5-5 s against 7.5-10 s) would read as infinite growth. At
    1 s, before the second quarter, the same shape is judged (and a constant error is no growth)."""
    n = 10000
    t = np.arange(n) * DT
    for t_c, judged in ((6.0, False), (1.0, True)):
        sc = load_scenario("paper_simulation", ["sim.duration=10", f"reference.kind={kind}", f"reference.{key}={t_c}"])
        e = np.where(t >= t_c, 0.05, 0.0)
        out = M.judge(_traces(n, error=e), sc, None)
        assert out["error_growth_judged"] is judged, out
        assert out["acceptable"], out["violations"]
        if judged:
            assert out["error_growth"] == pytest.approx(1.0, rel=1e-12)
        else:
            assert f"at t={t_c:g} s is after the start of the compared second quarter (t=2.5 s)" in out["error_growth_reason"]
            g_raw, *_ = M.error_growth(_traces(n, error=e), 0.0)
            assert g_raw == math.inf


def test_the_verdict_reads_physically_acceptable() -> None:
    assert M.verdict_line({"acceptable": True, "violations": [], "error_growth_judged": True}) == "physically acceptable"
    assert M.verdict_line({"acceptable": False, "violations": ["x > y"]}) == "physically UNACCEPTABLE: x > y"
    assert M.verdict_line({"acceptable": True, "violations": [], "error_growth_judged": False,
                           "error_growth_reason": "why"}) == "physically acceptable (error growth not judged: why)"
