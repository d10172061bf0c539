"""Scores of a run and its verdict of physical acceptability, computed from its traces (the judge).

The judge may read the truth (the traces hold it beside the estimates); nothing here feeds back
into a run. Scores use the scored window t >= ``metrics.settle``; the physical limits of the
gear train and motors (peak transmitted torque, motor speed) apply to the whole run, start-up
included.

A run is **physically unacceptable** (``acceptable`` false; the text outputs say "physically
acceptable" / "physically UNACCEPTABLE", :func:`verdict_line`: the verdict is about what the drive
train, the motors and a stable loop can bear, not about how precisely the run tracks) when any of these
holds (thresholds are scenario keys, documented in
:class:`actuator_bench.config.sections.MetricsConfig` and :class:`actuator_bench.config.sections.RatingsConfig`):

* the simulation diverged, or a plug-in controller failed (status ``controller_error``);
* peak |C| (``torque_transmitted``) > ``plant.ratings.gear_peak_torque``;
* peak motor speed gear_ratio * |omega_reducer| > ``plant.ratings.motor_speed``;
* the applied torque ``u`` is at the drive limit more than ``metrics.max_saturation_fraction`` of
  the scored time (measured on what the motors applied, not on the command);
* the error grows: rms error of the last quarter of the scored window > ``metrics.max_error_growth``
  x that of its second quarter (discounted by the growth of the reference velocity's amplitude,
  its running peak, between the same quarters, so a chirp's rising frequency is not counted), judged only when the last
  quarter's rms error exceeds ``metrics.error_growth_floor``; with ``plant.faults`` the window starts
  at the last fault's time (a fault steps the error; what is judged is whether the faulted plant's
  error grows). Growth is **not judged** (``error_growth`` NaN, i.e. null in ``metrics.json``,
  ``error_growth_judged`` false, ``error_growth_reason`` the why: :func:`growth_not_judged`) on a
  window shorter than ``metrics.error_growth_min_window`` or than one period of the reference
  (:func:`reference_period`), or when a step or ramp starts after the second quarter begins;
* a drive-train limit cycle: backlash contact reversals (the load going from one flank of the play
  to the other: |delta_theta| > j0 with the other sign than the last contact) beyond one per sign
  change of the reference acceleration (the load's acceleration sets which flank carries it,
  J_load*theta_dd = -C) at a rate above ``metrics.max_contact_reversal_rate``;
* torque chatter: rms of ``u`` above ``metrics.chatter_cutoff_hz`` (4th-order Butterworth
  high-pass, numpy FFT convolution) > ``metrics.max_chatter_torque`` x the drive's torque limit.

Every violation is one line with the number, its bound and the time. Everything is computed in
chunks of :data:`CHUNK` samples, so the traces may be memory-mapped arrays of any length.

Example
-------
>>> import numpy as np
>>> t = np.arange(4) * 0.5
>>> m = tracking_metrics({"time": t, "error": np.array([9.0, 1.0, -1.0, 1.0]),
...                       "u": np.array([0.0, 2.0, 2.0, 2.0]), "u_command": np.array([0.0, 2.0, 2.0, 2.0])},
...                      settle=0.5, torque_limit=10.0)
>>> m["rms_error"], m["max_error"], m["u_rms"]
(1.0, 1.0, 2.0)
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..config.scenario import Scenario
from ..control.reference import ChirpReference, RampReference, Reference, SineReference, StepReference

#: traces the metrics and the verdict read (a batch stores these per simulation)
METRIC_TRACES: tuple[str, ...] = ("time", "error", "u_command", "u", "friction_true", "torque_transmitted",
                                  "delta_theta", "omega_reducer", "omega_ref", "alpha_ref", "friction_hat", "w_hat",
                                  "w_true")
#: the deterministic metrics (what a sweep reports; wall time is not one)
DETERMINISTIC_METRICS: tuple[str, ...] = (
    "rms_error", "max_error", "u_rms", "u_max", "u_total_variation", "saturation_fraction", "friction_rms_error",
    "w_rms_error", "samples_scored", "peak_transmitted_torque", "peak_motor_speed", "error_growth", "error_growth_judged",
    "contact_reversals", "reference_reversals", "excess_reversal_rate", "chatter_torque_rms", "acceptable", "steps",
    "control_steps", "sim_time_s")
#: samples per chunk
CHUNK = 1 << 16
#: |u| within this relative distance of the limit counts as "at the limit"
AT_LIMIT_REL = 1e-9


def _chunks(n: int, start: int = 0) -> range:
    return range(start, n, CHUNK)


def _first_scored(time: np.ndarray, settle: float) -> int:
    """Index of the first sample with t >= settle (time is sorted), reading one chunk at a time."""
    if settle <= 0:
        return 0
    n = len(time)
    for i in _chunks(n):
        c = np.asarray(time[i:min(i + CHUNK, n)], dtype=float)
        if c.size and c[-1] >= settle - 1e-12:
            return i + int(np.searchsorted(c, settle - 1e-12, side="left"))
    return n


def _sum_sq(x: np.ndarray, a: int, b: int) -> float:
    s = 0.0
    for i in range(a, b, CHUNK):
        c = np.asarray(x[i:min(i + CHUNK, b)], dtype=float)
        s += float(np.dot(c, c))
    return s


def _rms(x: np.ndarray, a: int, b: int) -> float:
    return math.sqrt(_sum_sq(x, a, b) / (b - a)) if b > a else float("nan")


def _max_abs(x: np.ndarray, a: int, b: int) -> tuple[float, int]:
    """max |x[a:b]| and its index."""
    best, where = -1.0, a
    for i in range(a, b, CHUNK):
        c = np.abs(np.asarray(x[i:min(i + CHUNK, b)], dtype=float))
        if c.size:
            k = int(np.argmax(c))
            if c[k] > best:
                best, where = float(c[k]), i + k
    return (best if b > a else float("nan")), where


def tracking_metrics(tr: Mapping[str, np.ndarray], settle: float, torque_limit: float) -> dict[str, Any]:
    """rms/max tracking error [rad], applied torque rms/max [N*m], its total variation [N*m], and the
    share of scored samples with the **applied** torque at the drive limit [-]."""
    n = len(tr["time"])
    a = _first_scored(tr["time"], settle)
    e, u = tr["error"], tr["u"]
    tv, at_limit, prev = 0.0, 0, None
    for i in _chunks(n, a):
        c = np.asarray(u[i:min(i + CHUNK, n)], dtype=float)
        if prev is not None:
            tv += abs(float(c[0]) - prev)
        tv += float(np.sum(np.abs(np.diff(c))))
        at_limit += int(np.count_nonzero(np.abs(c) >= torque_limit * (1.0 - AT_LIMIT_REL)))
        prev = float(c[-1])
    scored = n - a
    return {
        "rms_error": _rms(e, a, n),
        "max_error": _max_abs(e, a, n)[0],
        "u_rms": _rms(u, a, n),
        "u_max": _max_abs(u, a, n)[0],
        "u_total_variation": tv,
        "saturation_fraction": at_limit / scored if scored else float("nan"),
        "samples_scored": scored,
    }


def estimation_metrics(tr: Mapping[str, np.ndarray], settle: float) -> dict[str, float]:
    """rms of the observers' errors [N*m]: F_hat vs friction_true, w_hat vs w_true (NaN where the
    controller has no such estimate)."""
    n = len(tr["time"])
    a = _first_scored(tr["time"], settle)
    out = {}
    for name, est, true in (("friction_rms_error", "friction_hat", "friction_true"), ("w_rms_error", "w_hat", "w_true")):
        if est in tr and true in tr and n > a:
            s = 0.0
            for i in _chunks(n, a):
                j = min(i + CHUNK, n)
                d = np.asarray(tr[est][i:j], dtype=float) - np.asarray(tr[true][i:j], dtype=float)
                s += float(np.dot(d, d))
            out[name] = math.sqrt(s / (n - a))
        else:
            out[name] = float("nan")
    return out


def _sign_changes(x: np.ndarray, a: int, b: int, threshold: float = 0.0) -> tuple[int, int]:
    """Number of alternations of the sign of the samples of x[a:b] with |x| > threshold (the others
    are skipped), and the index of the sample where the first one completes (-1 if none)."""
    count, first, last = 0, -1, 0.0
    for i in range(a, b, CHUNK):
        c = np.asarray(x[i:min(i + CHUNK, b)], dtype=float)
        idx = np.flatnonzero(np.abs(c) > threshold)
        if not idx.size:
            continue
        s = np.sign(c[idx])
        if last != 0.0:   # carry the last sign of the previous chunk: seq[k + 1] is s[k]
            flips = np.flatnonzero(np.diff(np.concatenate(([last], s))) != 0.0)
            at = idx[flips]
        else:             # seq[k + 1] is s[k + 1]
            flips = np.flatnonzero(np.diff(s) != 0.0)
            at = idx[flips + 1]
        if flips.size:
            if first < 0:
                first = i + int(at[0])
            count += int(flips.size)
        last = float(s[-1])
    return count, first


def reversal_metrics(tr: Mapping[str, np.ndarray], settle: float, half_width: float) -> dict[str, Any]:
    """Backlash contact reversals of the scored window, the reference's acceleration sign changes,
    and the rate of the reversals beyond one per reference change [1/s]; ``half_width`` = j0 [rad]."""
    t = tr["time"]
    n = len(t)
    a = _first_scored(t, settle)
    rev, first = _sign_changes(tr["delta_theta"], a, n, half_width)
    ref, _ = _sign_changes(tr["alpha_ref"], a, n)
    span = float(t[n - 1] - t[a]) + (float(t[1] - t[0]) if n > 1 else 0.0) if n > a else 0.0
    return {"contact_reversals": rev, "reference_reversals": ref,
            "excess_reversal_rate": max(rev - ref, 0) / span if span > 0 else 0.0,
            "_first_reversal_time": float(t[first]) if first >= 0 else float("nan")}


def error_growth(tr: Mapping[str, np.ndarray], settle: float) -> tuple[float, float, float, tuple[float, ...]]:
    """(growth, rms of the last quarter [rad], rms of the second quarter [rad], quarter bounds [s]).

    growth = (rms_e(q4) / rms_e(q2)) / max(1, W(q4) / W(q2)): the last quarter's rms error over the
    second's, discounted by the growth of the reference velocity's amplitude W between them, W(qk) =
    max |omega_ref| from the start of the scored window to the end of quarter k (its running peak).
    A chirp's or a starting ramp's rising speed is discounted; a constant-amplitude sine's is not,
    whichever of its phases the quarters happen to cover (an rms over each quarter depends on the
    phase it covers, and that discount hid a real instability: docs/judge.md, "Every run is judged").
    """
    t = tr["time"]
    n = len(t)
    a = _first_scored(t, settle)
    q = (n - a) // 4
    if q < 1:
        return float("nan"), float("nan"), float("nan"), ()
    b1, b2, b3 = a + q, a + 2 * q, a + 3 * q
    e2, e4 = _rms(tr["error"], b1, b2), _rms(tr["error"], b3, n)
    v2 = _max_abs(tr["omega_ref"], a, b2)[0]
    v4 = max(v2, _max_abs(tr["omega_ref"], b2, n)[0])
    ref_growth = v4 / v2 if v2 > 0 else 1.0
    g = (e4 / e2 if e2 > 0 else (math.inf if e4 > 0 else 1.0)) / max(1.0, ref_growth)
    return g, e4, e2, (float(t[b1]), float(t[b2]), float(t[b3]), float(t[n - 1]))


def reference_period(ref: Reference, t0: float, t1: float) -> float:
    """The longest period [s] the reference has over [t0, t1] [s]: what a window must cover before the
    error's growth can be told from the error's own variation over one cycle of the reference.

    * sine: 1/frequency;
    * chirp: 1/f_min, f_min the smallest instantaneous frequency f(t) = f0 + (f1 - f0) min(t, T)/T over
      the window (T = ``sweep_time``; f is linear, so f_min = min(f(t0), f(t1))); infinite when f_min is 0;
    * step, ramp: 0 (no period: after the step or the ramp's start the reference is constant, or moves at
      a constant speed, and the error of a stable loop settles; :func:`growth_not_judged` asks instead
      that the step or start precede the compared quarters).

    >>> from actuator_bench.control.reference import ChirpReference, SineReference, StepReference
    >>> reference_period(SineReference(frequency=0.05), 0.0, 2.0)
    20.0
    >>> reference_period(ChirpReference(f0=0.2, f1=2.0, sweep_time=9.0), 1.0, 10.0)   # f(1 s) = 0.4 Hz
    2.5
    >>> reference_period(StepReference(), 0.0, 2.0)
    0.0
    """
    if isinstance(ref, SineReference):
        return 1.0 / ref.frequency
    if isinstance(ref, ChirpReference):
        def f(t: float) -> float:
            return ref.f0 + (ref.f1 - ref.f0) * min(max(t, 0.0), ref.sweep_time) / ref.sweep_time
        f_min = min(f(t0), f(t1))
        return 1.0 / f_min if f_min > 0 else math.inf
    return 0.0


#: a window this much (relative) shorter than a period still covers it: the sampled window's rounding
_PERIOD_REL_TOL = 1e-9


def growth_not_judged(sc: Scenario, t0: float, window: float, quarters: tuple[float, ...],
                      after_fault: bool = False) -> str | None:
    """Why the error growth of ``sc``'s run is not judged (None: it is): the growth window (from ``t0``
    [s], ``window`` [s] long, quarter bounds ``quarters`` [s] from :func:`error_growth`) is empty,
    shorter than ``metrics.error_growth_min_window``, shorter than one period of the reference
    (:func:`reference_period`: over less than a cycle a lag that follows the reference's phase cannot
    be told from an instability), or, for a step or a ramp, the step or the ramp's start falls after
    the start of the compared second quarter (the comparison would weigh the error before the reference
    moved against the error after it). ``after_fault``: the window starts at the last scheduled fault."""
    m = sc.metrics
    where = "after the last fault" if after_fault else "scored"
    if len(quarters) < 4:
        return "no scored samples to compare"
    if window < m.error_growth_min_window:
        return f"{where} window {window:.4g} s shorter than error_growth_min_window {m.error_growth_min_window:g} s"
    ref = sc.reference
    period = reference_period(ref, t0, t0 + window)
    if window < period * (1.0 - _PERIOD_REL_TOL):
        what = "its slowest in the window: " if isinstance(ref, ChirpReference) else ""
        return (f"{where} window {window:.4g} s shorter than one period of the {ref.kind} reference ({what}{period:.4g} s): "
                "lag cannot be told from growth")
    if isinstance(ref, (StepReference, RampReference)):
        t_c = ref.time if isinstance(ref, StepReference) else ref.start
        if t_c > quarters[0] + _PERIOD_REL_TOL * max(1.0, abs(t_c)):
            what = "step" if isinstance(ref, StepReference) else "ramp's start"
            return (f"the {what} at t={t_c:.4g} s is after the start of the compared second quarter "
                    f"(t={quarters[0]:.4g} s)")
    return None


def butter_highpass_impulse(order: int, cutoff_hz: float, dt: float, max_taps: int, tol: float = 1e-13) -> np.ndarray:
    """Impulse response of the digital Butterworth high-pass of even ``order`` at ``cutoff_hz`` [Hz]
    for the sample time ``dt`` [s] (bilinear transform with the cutoff pre-warped, as
    ``scipy.signal.butter`` designs it), up to where its slowest pole has decayed to ``tol``, at most
    ``max_taps`` samples.

    The analog prototype's poles ``p_k = exp(i*pi*(2k + order - 1) / (2*order))`` become ``w_a / p_k``
    (``w_a = 2/dt * tan(pi*cutoff_hz*dt)``), then ``z_k = (1 + s_k*dt/2) / (1 - s_k*dt/2)``; the zeros
    at s = 0 go to z = 1. As second-order sections (one per conjugate pair ``r*exp(+-i*theta)``): the
    all-pole part's impulse response is ``r^n sin((n+1) theta) / sin(theta)`` in closed form, then
    ``(1 - z^-1)^2``, each section scaled to gain 1 at the Nyquist frequency; the sections convolved.
    """
    k = np.arange(1, order // 2 + 1)   # one pole of each conjugate pair (upper half plane)
    p = np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    sa = (2.0 / dt) * math.tan(math.pi * cutoff_hz * dt) / p
    z = (1.0 + sa * dt / 2.0) / (1.0 - sa * dt / 2.0)
    slowest = float(np.max(np.abs(z)))
    n = order + 1 + math.ceil(math.log(tol) / math.log(slowest)) if slowest < 1.0 else max_taps
    n = max(1, min(n, max_taps))
    m = np.arange(n)
    h = np.zeros(n)
    h[0] = 1.0
    for zk in z:
        r, th = abs(zk), abs(np.angle(zk))
        g = r ** m * (np.sin((m + 1) * th) / math.sin(th) if th > 0 else m + 1.0)
        g = g - 2.0 * np.concatenate([[0.0], g[:-1]]) + np.concatenate([[0.0, 0.0], g[:-2]])[:n]
        g *= (1.0 + 2.0 * zk.real + r * r) / 4.0   # |H_section(z = -1)| = 1
        nfft = 1 << (2 * n - 1).bit_length()
        h = np.fft.irfft(np.fft.rfft(h, nfft) * np.fft.rfft(g, nfft), nfft)[:n]
    return h


@functools.lru_cache(maxsize=16)
def _highpass_spectrum(cutoff_hz: float, dt: float, max_taps: int) -> tuple[int, int, int, np.ndarray]:
    """(taps, block step, FFT size, the filter's spectrum) of :func:`chatter_rms` for a window of
    ``max_taps`` samples: computed once per (cutoff [Hz], dt [s], window), e.g. once for every
    simulation of a sweep (the same values; the spectrum read-only)."""
    h = butter_highpass_impulse(4, cutoff_hz, dt, max_taps=max_taps)
    taps = h.size
    step = max(CHUNK, 4 * taps)
    nfft = 1 << (step + taps - 2).bit_length()
    hf = np.fft.rfft(h, nfft)
    hf.flags.writeable = False
    return taps, step, nfft, hf


def chatter_rms(u: np.ndarray, a: int, b: int, dt: float, cutoff_hz: float) -> float:
    """rms [N*m] of u[a:b] through a 4th-order Butterworth high-pass at ``cutoff_hz`` [Hz], the filter
    started in steady state on u[a] (as if u had been u[a] forever before).

    A high-pass gives 0 on a constant, so that is the zero-state response to ``u - u[a]``: its impulse
    response (:func:`butter_highpass_impulse`, to 1e-13, never longer than the window, whose samples
    no later tap reaches) applied by FFT convolution (overlap-save) in blocks, so u may be a
    memory-mapped array of any length; numpy only.
    """
    if b - a < 2 or cutoff_hz >= 0.5 / dt:
        return 0.0
    taps, step, nfft, hf = _highpass_spectrum(cutoff_hz, dt, b - a)
    u0 = float(u[a])
    s = 0.0
    for i in range(a, b, step):
        j = min(i + step, b)
        lo = i - (taps - 1)
        x = np.concatenate([np.zeros(max(0, a - lo)), np.asarray(u[max(lo, a):j], dtype=float) - u0])
        y = np.fft.irfft(np.fft.rfft(x, nfft) * hf, nfft)[taps - 1:taps - 1 + (j - i)]
        s += float(np.dot(y, y))
    return math.sqrt(s / (b - a))


def judge(tr: Mapping[str, np.ndarray], sc: Scenario, divergence: tuple[float, int, str] | None) -> dict[str, Any]:
    """The acceptability metrics and verdict: ``acceptable`` (bool), ``violations`` (one-line strings)."""
    p, m = sc.plant, sc.metrics
    t = tr["time"]
    n = len(t)
    out: dict[str, Any] = {}
    viol: list[str] = []
    if divergence is not None:
        viol.append(f"simulation diverged at t={divergence[0]:.4f} s: {divergence[2]}")
    if n == 0:
        out.update(acceptable=not viol, violations=viol)
        return out
    dt = float(t[1] - t[0]) if n > 1 else sc.sim.control_period
    a = _first_scored(t, m.settle)
    # gear train and motors: the whole run
    c_max, ic = _max_abs(tr["torque_transmitted"], 0, n)
    out["peak_transmitted_torque"] = c_max
    if c_max > p.gear_peak_torque:
        viol.append(f"transmitted torque {c_max:.4g} N*m > gear_peak_torque {p.gear_peak_torque:.4g} N*m "
                    f"at t={float(t[ic]):.3f} s")
    w_max, iw = _max_abs(tr["omega_reducer"], 0, n)
    speed = w_max * p.gear_ratio
    out["peak_motor_speed"] = speed
    if speed > p.ratings.motor_speed:
        viol.append(f"motor speed {speed:.4g} rad/s > ratings.motor_speed {p.ratings.motor_speed:.4g} rad/s "
                    f"at t={float(t[iw]):.3f} s")
    # the scored window
    lim = p.torque_limit_output
    sat = tracking_metrics(tr, m.settle, lim)["saturation_fraction"] if n > a else 0.0
    if sat > m.max_saturation_fraction:
        first = next((i for i in _chunks(n, a)
                      if np.any(np.abs(np.asarray(tr["u"][i:i + CHUNK])) >= lim * (1 - AT_LIMIT_REL))), a)
        c = np.abs(np.asarray(tr["u"][first:first + CHUNK])) >= lim * (1 - AT_LIMIT_REL)
        t_sat = float(t[first + int(np.argmax(c))])
        viol.append(f"applied torque at the drive limit {lim:.4g} N*m {100 * sat:.1f} % of the scored time > "
                    f"max_saturation_fraction {100 * m.max_saturation_fraction:.1f} % (first at t={t_sat:.3f} s)")
    # a scheduled fault steps the error (a plant the controller does not know from then on): growth
    # is judged on the window after the last one, the stability of the plant as it then is
    g_start = max([m.settle] + [f.time for f in p.faults])
    ag = _first_scored(t, g_start)
    g, e4, e2, qb = error_growth(tr, g_start)
    window = float(t[n - 1] - t[ag]) + dt if n > ag else 0.0
    why = growth_not_judged(sc, float(t[ag]) if n > ag else g_start, window, qb, g_start > m.settle)
    out["error_growth"] = g if why is None else float("nan")
    out["error_growth_judged"] = why is None
    out["error_growth_reason"] = why
    if why is None and math.isfinite(e4) and e4 > m.error_growth_floor and g > m.max_error_growth:
        viol.append(f"tracking error grows: rms {e4:.4g} rad in t={qb[2]:.2f}-{qb[3]:.2f} s is {g:.3g} x the "
                    f"{e2:.4g} rad of t={qb[0]:.2f}-{qb[1]:.2f} s > max_error_growth {m.max_error_growth:g}")
    half_width = p.backlash.half_width
    rv = reversal_metrics(tr, m.settle, half_width)
    first_rev = rv.pop("_first_reversal_time")
    out.update(rv)
    if rv["excess_reversal_rate"] > m.max_contact_reversal_rate:
        span = float(t[n - 1] - t[a]) + dt
        viol.append(f"drive-train limit cycle: {rv['contact_reversals']} backlash contact reversals in {span:.3g} s "
                    f"({rv['excess_reversal_rate']:.3g} /s beyond the reference's {rv['reference_reversals']}) > "
                    f"max_contact_reversal_rate {m.max_contact_reversal_rate:g} /s (first at t={first_rev:.3f} s)")
    ch = chatter_rms(tr["u"], a, n, dt, m.chatter_cutoff_hz)
    out["chatter_torque_rms"] = ch
    if ch > m.max_chatter_torque * lim:
        viol.append(f"torque chatter: {ch:.4g} N*m rms above {m.chatter_cutoff_hz:g} Hz > max_chatter_torque "
                    f"{m.max_chatter_torque:g} x {lim:.4g} N*m = {m.max_chatter_torque * lim:.4g} N*m")
    out["acceptable"] = not viol
    out["violations"] = viol
    return out


def run_metrics(tr: Mapping[str, np.ndarray], sc: Scenario, rows: int,
                divergence: tuple[float, int, str] | None,
                interrupted: tuple[float, int, str] | None = None,
                controller_error: tuple[float, int, str] | None = None) -> dict[str, Any]:
    """The metrics of one run (single or one simulation of a batch): scores of its ``rows`` samples,
    the verdict (:func:`judge`), step counts, simulated time [s] and status; ``divergence`` = (time
    [s], step, reason) or None; ``interrupted`` = (time reached [s], control steps done, signal name)
    or None (status ``interrupted``: the scores are those of the part that ran); ``controller_error``
    = (time [s], step, message) where a plug-in controller failed (the run stopped there:
    unacceptable, status ``controller_error``) or None."""
    out: dict[str, Any] = {}
    # a diverged run's traces may hold values near the double range: their squares overflow to inf
    # (the score says so), which is no reason for a warning line on stderr
    with np.errstate(over="ignore", invalid="ignore"):
        if rows:
            out.update(tracking_metrics(tr, sc.metrics.settle, sc.plant.torque_limit_output))
            out.update(estimation_metrics(tr, sc.metrics.settle))
        out.update(judge(tr, sc, divergence))
    status = "diverged" if divergence is not None else "interrupted" if interrupted is not None else "ok"
    if controller_error is not None:
        status = "controller_error"
        out["violations"] = [f"controller failed at t={controller_error[0]:.4f} s: {controller_error[2]}"] + out["violations"]
        out["acceptable"] = False
        out.update({"controller_error_at_time": controller_error[0], "controller_error_at_step": controller_error[1],
                    "controller_error": controller_error[2]})
    out.update({"steps": rows * sc.sim.substeps, "control_steps": rows, "sim_time_s": rows * sc.sim.control_period,
                "status": status})
    if divergence is not None:
        out.update({"diverged_at_time": divergence[0], "diverged_at_step": divergence[1],
                    "diverged_reason": divergence[2]})
    if interrupted is not None:
        out.update({"interrupted_at_time": interrupted[0], "interrupted_at_step": interrupted[1],
                    "interrupted_by": interrupted[2]})
    return out


#: what the verdict is called in the text outputs: physical acceptability (within the ratings and free of
#: saturation, growth, limit cycles and chatter), which says nothing of how precisely the run tracks
ACCEPTABLE_TEXT = "physically acceptable"
UNACCEPTABLE_TEXT = "physically UNACCEPTABLE"


def verdict_line(metrics: Mapping[str, Any]) -> str:
    """The verdict as the text outputs say it: ``physically acceptable`` or ``physically UNACCEPTABLE:
    <first violation>`` (and how many more); when the error growth was not judged
    (``error_growth_judged`` false), `` (error growth not judged: <reason>)`` follows.

    >>> verdict_line({"acceptable": True, "violations": []})
    'physically acceptable'
    >>> verdict_line({"acceptable": False, "violations": ["a", "b"]})
    'physically UNACCEPTABLE: a (+1 more)'
    """
    v = metrics.get("violations") or []
    if v:
        more = f" (+{len(v) - 1} more)" if len(v) > 1 else ""
        text = f"{UNACCEPTABLE_TEXT}: {v[0]}{more}"
    else:
        text = ACCEPTABLE_TEXT if metrics.get("acceptable", True) else f"{UNACCEPTABLE_TEXT}: {metrics.get('status', '?')}"
    if metrics.get("error_growth_judged") is False:
        text += f" (error growth not judged: {metrics.get('error_growth_reason')})"
    return text
