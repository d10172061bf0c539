"""Linear loops of the sampled-data system: L(z) = C(z) P(z), its poles, and its margins checked against L itself
(units SI; frequencies [Hz] where a name says ``_hz``)."""


from __future__ import annotations

import math
import warnings
from typing import Any

import control
import numpy as np

from ...control.base import ControllerContext
from ...control.sensors import SensorsConfig
from .model import LinearController, TwoMass, linear_controller, mechanics

# ---------------------------------------------------------------------------------------------------
# linear loops


def _delay(T: float, periods: int) -> control.TransferFunction:
    return control.tf([1.0], [1.0] + [0.0] * periods, T) if periods > 0 else control.tf([1.0], [1.0], T)


def loop_transfer(m: TwoMass, ctrl: LinearController, mode: str = "contact", compute_delay: int = 0) -> control.TransferFunction:
    """L(z) = C(z) P(z) broken at the plant input, P = ZOH discretisation of u -> theta2 (``mode``:
    contact or rigid), with ``compute_delay`` whole periods of delay [-]."""
    T = ctrl.tf.dt
    plant = mechanics(m, mode)[0, 0]     # u -> theta2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's conditioning note on the polynomial form; poles are checked
        Pd = control.c2d(control.ss2tf(plant), T, method="zoh")
        return control.minreal(ctrl.tf * _delay(T, compute_delay) * Pd, verbose=False)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


#: the margin keys of :func:`loop_summary` (each may be null, with its reason in ``null_reasons``)
MARGIN_KEYS = ("gain_margin_db", "phase_margin_deg", "stability_margin", "crossover_hz", "phase_crossover_hz")
#: a pole of L with | |z| - 1 | below this is on the unit circle (an integrator at z = 1, an undamped mode elsewhere)
UNIT_CIRCLE_TOL = 1e-6
#: python-control's margins are kept only where L itself confirms them at their frequency: |L(wc)| = 1,
#: 1/|L(wpc)| = GM, |1 + L(wms)| = SM within this relative tolerance, and the phase within PHASE_CHECK_DEG
MARGIN_CHECK_RTOL = 1e-2
PHASE_CHECK_DEG = 0.5
#: log-spaced frequencies (1e-4 x Nyquist to Nyquist) on which a loop without a gain crossover is checked for one
CROSSOVER_GRID = 400


def unit_circle_poles(L: control.TransferFunction) -> list[float]:
    """Frequencies [Hz] (>= 0, ascending) of the open-loop poles of the discrete L on the unit circle
    (| |z| - 1 | < :data:`UNIT_CIRCLE_TOL`): 0 for an integrator (z within 1e-4 of 1: a repeated root
    there splits by about the square root of the rounding error), the frequency of an undamped mode
    otherwise (both poles of the pair)."""
    p = np.asarray(L.poles(), dtype=complex)
    on = p[np.abs(np.abs(p) - 1.0) < UNIT_CIRCLE_TOL]
    f = np.where(np.abs(on - 1.0) < 1e-4, 0.0, np.abs(np.angle(on)) / (2.0 * math.pi * L.dt))
    return sorted(float(x) for x in f)


def _poles_note(L: control.TransferFunction) -> str:
    f = unit_circle_poles(L)
    if not f:
        return ""
    at1 = sum(1 for x in f if x == 0.0)
    parts = [f"{at1} at z = 1 ({'an integrator' if at1 == 1 else 'a double integrator' if at1 == 2 else 'integrators'})"] \
        if at1 else []
    modes = sorted({float(f"{x:.6g}") for x in f if x > 0.0})
    if modes:
        parts.append(("an undamped mode at " if len(modes) == 1 else "undamped modes at ")
                     + ", ".join(f"{x:.4g}" for x in modes) + " Hz (|L| infinite there)")
    return f"; L has {len(f)} pole{'s' if len(f) != 1 else ''} on the unit circle: " + ", ".join(parts)


def _response(L: control.TransferFunction, w: float) -> complex:
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return complex(L(np.exp(1j * w * L.dt)))


def _bisect(L: control.TransferFunction, a: float, b: float, g: Any) -> float | None:
    """A root [Hz] of g(L(e^{j 2 pi f T})) between a and b (g changes sign there), by bisection; None
    where L is not finite (a pole)."""
    ga = g(_response(L, 2.0 * math.pi * a))
    for _ in range(60):
        m = 0.5 * (a + b)
        r = _response(L, 2.0 * math.pi * m)
        if not math.isfinite(abs(r)):
            return None
        if (g(r) > 0) == (ga > 0):
            a, ga = m, g(r)
        else:
            b = m
    return 0.5 * (a + b)


def grid_crossings(L: control.TransferFunction, f: np.ndarray, resp: np.ndarray) -> tuple[list[float], list[float]]:
    """The gain crossovers (|L| = 1) and phase crossovers (phase -180 deg: Im L = 0 with Re L < 0) [Hz]
    of L between neighbours of the frequency grid ``f`` [Hz] (``resp``: L there), refined by bisection.
    A sign change of Im L through a pole (through infinity, not zero) is not a crossing."""
    fin = np.isfinite(resp[:-1]) & np.isfinite(resp[1:])
    mag = np.abs(resp)
    gain = []
    for i in np.nonzero(fin & ((mag[:-1] > 1.0) != (mag[1:] > 1.0)))[0]:
        x = _bisect(L, float(f[i]), float(f[i + 1]), lambda r: abs(r) - 1.0)
        if x is not None:
            gain.append(x)
    phase = []
    for i in np.nonzero(fin & (np.sign(resp[:-1].imag) * np.sign(resp[1:].imag) < 0)
                        & ((resp[:-1].real < 0) | (resp[1:].real < 0)))[0]:
        x = _bisect(L, float(f[i]), float(f[i + 1]), lambda r: r.imag)
        r = _response(L, 2.0 * math.pi * x) if x is not None else complex(math.nan)
        if x is not None and math.isfinite(abs(r)) and r.real < 0 and abs(r.imag) <= 1e-6 * abs(r):
            phase.append(x)
    return gain, phase


def margins_of(L: control.TransferFunction) -> tuple[dict[str, float | None], dict[str, str]]:
    """The margins of the discrete loop L (``control.stability_margins``) and why any of them is null.

    Returns ``(values, null_reasons)``: ``values`` has :data:`MARGIN_KEYS` (``gain_margin_db`` [dB],
    ``phase_margin_deg`` [deg], ``stability_margin`` (min |1 + L|), ``crossover_hz`` (|L| = 1) and
    ``phase_crossover_hz`` (phase -180 deg) [Hz]); ``null_reasons`` maps each null one to a reason:
    ``infinite: ...`` (the phase never reaches -180 deg: no gain limit), ``no gain crossover: ...``
    (|L| = 1 found nowhere below the Nyquist frequency), or ``not computed: ...`` when python-control
    fails on the loop (e.g. its frequency-response fallback on a double integrator, which it cannot
    evaluate near z = 1), when its value is not confirmed by L at its own frequency (e.g. a "phase
    crossover" at an undamped mode, where |L| is infinite and no margin is defined), or when L,
    evaluated on :data:`CROSSOVER_GRID` log-spaced frequencies from 1e-4 x Nyquist up to Nyquist
    (:func:`grid_crossings`), has a crossing python-control missed that would decide the margin (a
    gain crossover of smaller |PM| by more than :data:`PHASE_CHECK_DEG`, a phase crossover of GM
    nearer 0 dB by more than 0.1 dB, or any where it reports none). Never raises on a valid loop.
    """
    T = L.dt
    nyq = 0.5 / T
    vals: dict[str, float | None] = dict.fromkeys(MARGIN_KEYS)
    why: dict[str, str] = {}

    def hz(w: float) -> float | None:
        return _finite(w / (2.0 * math.pi)) if w is not None and math.isfinite(w) and w > 0 else None

    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # python-control falls back to its frequency-response method: noted, fine
            gm, pm, sm, wpc, wgc, wms = (float(x) for x in control.stability_margins(L))
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        reason = (f"not computed: python-control's stability_margins failed on this loop ({type(exc).__name__}"
                  f"{': ' + msg if msg else ''}){_poles_note(L)}")
        return vals, dict.fromkeys(MARGIN_KEYS, reason)
    f = np.geomspace(1e-4 * nyq, nyq * (1.0 - 1e-6), CROSSOVER_GRID)   # [Hz]: the crossings python-control may miss
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = np.asarray(L(np.exp(2j * math.pi * f * T)), dtype=complex).reshape(-1)
    grid_gain, grid_phase = grid_crossings(L, f, resp)
    grid = f"{CROSSOVER_GRID} frequencies from {f[0]:.3g} Hz to the Nyquist frequency {nyq:.4g} Hz"
    note = _poles_note(L)
    fpc, fgc = hz(wpc), hz(wgc)
    # gain margin and its phase crossover
    if not math.isfinite(gm):
        why["gain_margin_db"] = why["phase_crossover_hz"] = (
            f"infinite: the phase of L crosses -180 deg at none of {grid}; python-control finds no crossing either"
            if not grid_phase else
            f"not computed: python-control finds no phase crossover, but the phase of L crosses -180 deg at "
            f"{grid_phase[0]:.4g} Hz{note}")
    elif gm > 0 and fpc is not None:
        r = _response(L, wpc)
        other = [(x, 20.0 * math.log10(1.0 / abs(_response(L, 2.0 * math.pi * x)))) for x in grid_phase
                 if abs(x / fpc - 1.0) > 1e-3]
        gm_db = 20.0 * math.log10(gm)
        closer = [(x, g) for x, g in other if abs(g) < abs(gm_db) - 0.1]
        if not (math.isfinite(abs(r)) and abs(abs(r) * gm - 1.0) <= MARGIN_CHECK_RTOL
                and abs(abs(math.degrees(np.angle(r))) - 180.0) <= PHASE_CHECK_DEG):
            why["gain_margin_db"] = why["phase_crossover_hz"] = (
                f"not computed: python-control's phase crossover at {wpc / (2 * math.pi):.4g} Hz (GM {gm:.4g}) is "
                f"not confirmed by L there (|L| = {abs(r):.4g}, phase {math.degrees(np.angle(r)):.4g} deg){note}")
        elif closer:
            x, g = min(closer, key=lambda c: abs(c[1]))
            why["gain_margin_db"] = why["phase_crossover_hz"] = (
                f"not computed: python-control's phase crossover at {wpc / (2 * math.pi):.4g} Hz ({gm_db:.4g} dB) is "
                f"not the one nearest 0 dB: L also crosses -180 deg at {x:.4g} Hz ({g:.4g} dB){note}")
        else:
            vals["gain_margin_db"], vals["phase_crossover_hz"] = gm_db, fpc
    else:
        why["gain_margin_db"] = why["phase_crossover_hz"] = \
            f"not computed: python-control gave GM {gm:.4g} at {wpc:.4g} rad/s{note}"
    # phase margin and its gain crossover
    if not math.isfinite(wgc) or not math.isfinite(pm):
        mag = np.abs(resp)
        fin = np.isfinite(mag)
        if grid_gain:
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"not computed: python-control finds no gain crossover, but |L| = 1 at {grid_gain[0]:.4g} Hz{note}")
        else:
            side = (f"|L| < 1 (at most {mag[fin].max():.3g})" if fin.any() and mag[fin].max() < 1.0 else
                    f"|L| > 1 (at least {mag[fin].min():.3g})" if fin.any() else "|L| not finite")
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"no gain crossover: {side} at {grid}; python-control finds none either")
    else:
        r = _response(L, wgc)
        ph = float(np.remainder(math.degrees(np.angle(r)), 360.0) - 180.0)
        other = [(x, float(np.remainder(math.degrees(np.angle(_response(L, 2.0 * math.pi * x))), 360.0) - 180.0))
                 for x in grid_gain if fgc is None or abs(x / fgc - 1.0) > 1e-3]
        closer = [(x, p) for x, p in other if abs(p) < abs(pm) - PHASE_CHECK_DEG]
        if not (math.isfinite(abs(r)) and abs(abs(r) - 1.0) <= MARGIN_CHECK_RTOL and abs(ph - pm) <= PHASE_CHECK_DEG
                and fgc is not None):
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"not computed: python-control's gain crossover at {wgc / (2 * math.pi):.4g} Hz (PM {pm:.4g} deg) is not "
                f"confirmed by L there (|L| = {abs(r):.4g}){note}")
        elif closer:
            x, p = min(closer, key=lambda c: abs(c[1]))
            why["phase_margin_deg"] = why["crossover_hz"] = (
                f"not computed: python-control's gain crossover at {wgc / (2 * math.pi):.4g} Hz (PM {pm:.4g} deg) is not "
                f"the one of smallest |PM|: |L| = 1 also at {x:.4g} Hz (PM {p:.4g} deg){note}")
        else:
            vals["phase_margin_deg"], vals["crossover_hz"] = pm, fgc
    # stability margin: the Nyquist plot's closest approach to -1
    if math.isfinite(sm):
        r = _response(L, wms) if math.isfinite(wms) else complex(math.nan)
        if math.isfinite(wms) and math.isfinite(abs(r)) and abs(abs(1.0 + r) - sm) <= MARGIN_CHECK_RTOL * max(sm, 1e-12):
            vals["stability_margin"] = sm
        else:
            why["stability_margin"] = (f"not computed: python-control's min |1 + L| = {sm:.4g} at {wms / (2 * math.pi):.4g} Hz "
                                       f"is not confirmed by L there{note}")
    else:
        why["stability_margin"] = f"not computed: python-control found no minimum of |1 + L| (it gave {sm}){note}"
    return vals, why


def loop_summary(L: control.TransferFunction) -> dict[str, Any]:
    """Closed-loop stability (poles of L/(1 + L) inside the unit circle) and the margins of L.

    ``gain_margin_db`` (negative: the loop is unstable, or only a gain *reduction* destabilises
    it), ``phase_margin_deg``, ``crossover_hz`` (where |L| = 1), ``phase_crossover_hz``,
    ``stability_margin`` (min |1 + L|), each null where it is infinite or undefined or python-control
    cannot compute it, with the reason in ``null_reasons`` (:func:`margins_of`); ``max_pole_abs``
    (largest closed-loop |z|), ``dominant_pole_hz`` and ``dominant_pole_rate`` [1/s] (its continuous
    equivalent), ``unit_circle_poles_hz`` (the open-loop poles of L on the unit circle).
    """
    T = L.dt
    cl = control.feedback(L, 1)
    poles = np.asarray(cl.poles(), dtype=complex)
    rmax = float(np.max(np.abs(poles))) if poles.size else 0.0
    vals, why = margins_of(L)
    # the dominant closed-loop pole's continuous equivalent
    dom = poles[np.argmax(np.abs(poles))] if poles.size else 0.0
    s_dom = np.log(dom) / T if abs(dom) > 0 else complex(-np.inf)
    return {"stable": bool(rmax < 1.0), "max_pole_abs": rmax,
            "dominant_pole_hz": abs(float(s_dom.imag)) / (2.0 * math.pi),
            "dominant_pole_rate": float(s_dom.real),
            **vals, "null_reasons": why, "unit_circle_poles_hz": unit_circle_poles(L)}


def loop_margins(ctx: ControllerContext, sensors: SensorsConfig, nominal: TwoMass | None = None) -> dict[str, Any]:
    """For compare: the controller's linear loop on the **nominal** rigid and contact two-mass model.

    ``nominal`` defaults to the nominal two-mass model of the context (its inertias, viscous
    friction, backlash stiffness; no contact damping). Returns ``{"rigid": {...}, "contact": {...}}``
    with the keys of :func:`loop_summary`, and the kind and its gains.
    """
    if nominal is None:
        n = ctx.nominal
        nominal = TwoMass(n.reducer_side_inertia(ctx.gear_ratio, ctx.motor_count), n.load_inertia, n.backlash.stiffness,
                          0.0, n.friction.viscous, n.backlash.half_width, ctx.torque_limit, n.friction.coulomb,
                          n.friction.breakaway)
    lc = linear_controller(ctx, sensors)
    return {"kind": lc.kind, "gains": lc.gains,
            "rigid": loop_summary(loop_transfer(nominal, lc, "rigid")),
            "contact": loop_summary(loop_transfer(nominal, lc, "contact"))}


