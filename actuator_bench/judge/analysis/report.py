"""The verdict of ``analyze``: the predicted cycle and stability on the plant and the nominal model, the
summary lines, and what a run's traces show (the judge of the prediction). Units SI."""


from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from ...config.context import context_of
from ...config.scenario import Scenario
from .describing import limit_cycles
from .loops import loop_summary, loop_transfer
from .model import LinearController, TwoMass, linear_controller, two_mass_of

# ---------------------------------------------------------------------------------------------------
# the verdict


def predicted_cycle(m: TwoMass, ctrl: LinearController, cases: Sequence[tuple[float, float]], rate_bound: float,
                    compute_delay: int = 0) -> dict[str, Any]:
    """The limit-cycle verdict: harmonic balance for each (mean reducer speed [rad/s], bias torque [N*m])
    in ``cases`` (:func:`reference_cases`: the reference's peak speed with the largest torque its
    acceleration demands of the backlash, J2*max|theta_dd_d|; and rest, where the reference rests).

    A solution counts as a predicted limit cycle when it is stable (Loeb), survives the bias (the
    dual-input describing function, :func:`biased_dead_zone_df`: a load pressed on one flank by its
    acceleration demand must be pulled off it by the cycle) and its flank-to-flank contact reversals,
    two per cycle, exceed ``rate_bound`` [1/s] (``metrics.max_contact_reversal_rate``, the bound the
    run's judge applies). The reported cycle is that of the first case that predicts one;
    ``cases`` holds all, with every solution found.
    """
    out = []
    for v, bias in cases:
        r = limit_cycles(m, ctrl, compute_delay, mean_velocity=float(v), bias_torque=float(bias))
        rel = [s for s in r["solutions"] if s["stable"] and 2.0 * s["frequency_hz"] > rate_bound]
        best = min(rel, key=lambda s: s["amplitude_rad"]) if rel else None
        out.append({"mean_velocity": float(v), "bias_torque": float(bias), "predicted": best is not None,
                    "amplitude_rad": best["amplitude_rad"] if best else None,
                    "frequency_hz": best["frequency_hz"] if best else None, "cycle": best,
                    "solutions": r["solutions"]})
    hit = [c for c in out if c["predicted"]]
    first = hit[0] if hit else None
    cyc = first["cycle"] if first else None
    return {"predicted": first is not None,
            "amplitude_rad": first["amplitude_rad"] if first else None,
            "frequency_hz": first["frequency_hz"] if first else None,
            "reversal_rate": 2.0 * first["frequency_hz"] if first else None,
            "mean_velocity": first["mean_velocity"] if first else None,
            "bias_torque": first["bias_torque"] if first else None,
            "command_amplitude": cyc["command_amplitude"] if cyc else None,
            "transmitted_amplitude": cyc["transmitted_amplitude"] if cyc else None,
            "saturated": cyc["saturated"] if cyc else None,
            "mechanism": ("backlash dead zone" + (" + torque limit" if cyc["saturated"] else "")) if cyc else None,
            "rate_bound": rate_bound, "cases": out}


def analyze_model(m: TwoMass, ctrl: LinearController, cases: Sequence[tuple[float, float]] = ((0.0, 0.0),),
                  rate_bound: float = 1.0, compute_delay: int = 0) -> dict[str, Any]:
    """Linear loops (contact, rigid), describing-function limit cycles (:func:`predicted_cycle`) and the
    verdict for one model: ``stable`` is True only when every check in ``checks`` passes."""
    contact = loop_summary(loop_transfer(m, ctrl, "contact", compute_delay))
    rigid = loop_summary(loop_transfer(m, ctrl, "rigid", compute_delay))
    lc = predicted_cycle(m, ctrl, cases, rate_bound, compute_delay)
    unstable = [name for name, lo in (("contact", contact), ("rigid", rigid)) if not lo["stable"]]
    if lc["predicted"]:
        lc_detail = (f"predicted: dtheta amplitude {lc['amplitude_rad']:.4g} rad at {lc['frequency_hz']:.4g} Hz "
                     f"({lc['mechanism']}; reducer speed {lc['mean_velocity']:.3g} rad/s, bias {lc['bias_torque']:.3g} N*m)")
    elif unstable:
        lo = contact if not contact["stable"] else rigid
        lc_detail = (f"none found; the {' and '.join(unstable)} loop grows at {lo['dominant_pole_hz']:.3g} Hz "
                     f"({lo['dominant_pole_rate']:.3g} 1/s) until the torque limit and friction bound it")
    else:
        lc_detail = "none"
    checks = [
        {"name": "contact loop (backlash closed, K)", "ok": contact["stable"],
         "detail": f"largest closed-loop |z| = {contact['max_pole_abs']:.6f}"},
        {"name": "rigid loop", "ok": rigid["stable"], "detail": f"largest closed-loop |z| = {rigid['max_pole_abs']:.6f}"},
        {"name": "limit cycle (describing functions)", "ok": not lc["predicted"] and not unstable, "detail": lc_detail},
        {"name": "linear model covers the controller", "ok": ctrl.covered,
         "detail": "yes" if ctrl.covered else "no: " + "; ".join(ctrl.left_out)},
    ]
    stable = all(c["ok"] for c in checks)
    keys = ("gain_margin_db", "phase_margin_deg", "crossover_hz")
    margins = {**{k: contact[k] for k in keys},
               "null_reasons": {k: v for k, v in contact["null_reasons"].items() if k in keys}}
    return {"stable": stable, "limit_cycle": lc, "margins": margins, "contact": contact, "rigid": rigid,
            "checks": checks, "two_mass": {**asdict(m), "resonance_hz": m.resonance / (2 * math.pi),
                                           "antiresonance_hz": m.antiresonance / (2 * math.pi)}}


def reference_cases(sc: Scenario, load_inertia: float) -> list[tuple[float, float]]:
    """(mean reducer speed [rad/s], bias torque [N*m]) pairs the limit-cycle check is made at.

    The reference's peak |omega_d| over the run with the largest acceleration demand
    ``load_inertia`` * max|theta_dd_d| (a cycle that survives it is there all along; the windows of
    smaller demand around an acceleration reversal are too short for one to build up - measured, see
    docs/analysis.md), and, where the reference rests for at least 0.5 s (a step after its time, a ramp
    before its start), speed 0 with the demand there (0).
    """
    from ...control.reference import reference_arrays

    T = sc.sim.control_period
    t = np.arange(sc.sim.n_control) * T
    _, om, al = reference_arrays(sc.reference, t)
    out = []
    if om.size and float(np.max(np.abs(om))) > 0:
        out.append((float(np.max(np.abs(om))), load_inertia * float(np.max(np.abs(al)))))
    rest = np.abs(om) < 1e-12
    if not out or np.count_nonzero(rest) * T >= 0.5:
        out.append((0.0, load_inertia * float(np.max(np.abs(al[rest]))) if rest.any() else 0.0))
    return out


def analyze(sc: Scenario, compute_delay: int = 0) -> dict[str, Any]:
    """The prediction for scenario ``sc``: its controller kind's loop on the plant and on the nominal model.

    Top level: ``kind``, ``gains`` (output shaft, SI), ``stable`` (the plant's), ``plant`` and
    ``nominal`` blocks (:func:`analyze_model`: ``stable``, ``limit_cycle``, ``margins`` of the
    contact loop, the ``contact``/``rigid`` loop summaries, the ``checks``), ``linear_controller``
    (terms and what it leaves out). JSON-able.
    """
    ctx = context_of(sc)
    ctrl = linear_controller(ctx, sc.sensors)
    bound = sc.metrics.max_contact_reversal_rate
    mp, mn = two_mass_of(sc, "plant"), two_mass_of(sc, "nominal")
    plant = analyze_model(mp, ctrl, reference_cases(sc, mp.j2), bound, compute_delay)
    nominal = analyze_model(mn, ctrl, reference_cases(sc, mn.j2), bound, compute_delay)
    return {"scenario": sc.name, "kind": ctrl.kind, "gains": ctrl.gains, "stable": plant["stable"],
            "control_period": ctx.control_period, "compute_delay_periods": compute_delay,
            "velocity_filter_hz": sc.sensors.velocity_filter_hz,
            "linear_controller": {"terms": list(ctrl.terms), "left_out": list(ctrl.left_out), "covered": ctrl.covered},
            "plant": plant, "nominal": nominal}


def _margin_text(value: float | None, reason: str | None, fmt: str) -> str:
    """A margin as ``analyze`` prints it: the value, ``inf`` (no phase crossover), ``none`` (no gain
    crossover) or ``n/a`` (not computed; the reason follows on its own line)."""
    if value is not None:
        return fmt.format(value)
    if reason is None:
        return "-"
    if reason.startswith("infinite"):
        return "inf"
    return "none" if reason.startswith("no gain crossover") else "n/a"


def summary_lines(res: Mapping[str, Any]) -> list[str]:
    """The text ``analyze`` prints: a few lines saying what the JSON says."""
    g = ", ".join(f"{k} = {v:.5g}" for k, v in res["gains"].items())
    out = [f"{res['scenario']}: {res['kind']} ({g}; output shaft SI), control period {res['control_period'] * 1e3:g} ms"]
    for which in ("plant", "nominal"):
        b = res[which]
        mg = b["margins"]
        why = mg.get("null_reasons", {})
        gm = _margin_text(mg["gain_margin_db"], why.get("gain_margin_db"), "{:.3g} dB")
        pm = _margin_text(mg["phase_margin_deg"], why.get("phase_margin_deg"), "{:.3g} deg")
        fc = _margin_text(mg["crossover_hz"], why.get("crossover_hz"), "{:.3g} Hz")
        bad = [c for c in b["checks"] if not c["ok"]]
        verdict = "stable" if b["stable"] else "NOT stable: " + "; ".join(f"{c['name']}: {c['detail']}" for c in bad)
        out.append(f"  {which:<7}: contact loop {'stable' if b['contact']['stable'] else 'UNSTABLE'} (GM {gm}, PM {pm}, "
                   f"crossover {fc}), rigid loop {'stable' if b['rigid']['stable'] else 'UNSTABLE'} -> {verdict}")
        for reason in dict.fromkeys(r for r in why.values() if r.startswith("not computed")):   # why n/a, once each
            keys = [k for k, r in why.items() if r == reason]
            out.append(f"           contact loop {', '.join(keys)} n/a: {reason}")
    out.append(f"stable: {res['stable']}" + ("" if res["stable"] else " (plant: see above)"))
    return out


# ---------------------------------------------------------------------------------------------------
# measured: what the traces show (the judge of the prediction)


def measured_oscillation(traces: Mapping[str, np.ndarray], half_width: float, control_period: float,
                         settle: float = 0.0, window: np.ndarray | None = None) -> dict[str, Any]:
    """Limit-cycle indicators of a run's traces over t >= ``settle``.

    ``reversal_rate`` [1/s]: flank-to-flank contact reversals of ``delta_theta`` (beyond +-j0, one
    flank then the other) minus those of the reference (one per reversal of the reference
    acceleration sign would be the minimum a tracking load needs; counted as the sign changes of
    ``alpha_ref``), per second; ``frequency_hz``: dominant frequency of ``delta_theta`` after a
    0.2 s moving-average high-pass (Hann-windowed FFT); ``amplitude_rad``: the 99th percentile of
    |delta_theta| (the flank-to-flank excursion the oscillation reaches; j0 for a load resting on
    one flank).
    """
    t = np.asarray(traces["time"])
    sel = t >= settle - 1e-12
    d = np.asarray(traces["delta_theta"])[sel]
    dur = float(d.size * control_period)
    side = np.where(d > half_width, 1, np.where(d < -half_width, -1, 0))
    s = side[side != 0]
    rev = int(np.count_nonzero(np.diff(s) != 0)) if s.size > 1 else 0
    acc = np.asarray(traces["alpha_ref"])[sel] if "alpha_ref" in traces else np.zeros_like(d)
    sa = np.sign(acc[np.abs(acc) > 1e-9])
    ref_rev = int(np.count_nonzero(np.diff(sa) != 0)) if sa.size > 1 else 0
    n_av = max(3, int(round(0.2 / control_period)) | 1)
    freq = None
    if d.size > 4 * n_av:
        x = d - np.convolve(d, np.ones(n_av) / n_av, mode="same")
        x = x[n_av:-n_av]
        X = np.abs(np.fft.rfft(x * np.hanning(x.size)))
        f = np.fft.rfftfreq(x.size, control_period)
        freq = float(f[1 + int(np.argmax(X[1:]))]) if X.size > 1 else None
    wf = None
    if window is not None:
        dd = np.asarray(traces["delta_theta"])
        n2 = max(3, int(round(0.2 / control_period)) | 1)
        hp = dd - np.convolve(dd, np.ones(n2) / n2, mode="same")
        msk = np.asarray(window, dtype=bool).copy()
        msk[:n2] = False
        msk[-n2:] = False
        both = msk[1:] & msk[:-1]
        zc = int(np.count_nonzero((np.sign(hp[1:]) != np.sign(hp[:-1])) & both))
        span = float(np.count_nonzero(both) * control_period)
        wf = zc / (2.0 * span) if span > 0 and zc > 0 else None
    return {"window_frequency_hz": wf, "reversal_rate": max(rev - ref_rev, 0) / dur if dur > 0 else 0.0, "reversals": rev,
            "reference_reversals": ref_rev, "frequency_hz": freq,
            "amplitude_rad": float(np.percentile(np.abs(d), 99)) if d.size else None}


def jsonable(x: Any) -> Any:
    """``x`` with non-finite floats as None and numpy scalars as Python numbers (recursively)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x
