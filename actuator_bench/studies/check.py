"""Time-step accuracy check: does the scenario's physics step resolve what the run reports?

The stability bound of :func:`actuator_bench.config.validation.validate_cross` (gear-contact mode times the
step <= 1.5) keeps a run from blowing up; it says nothing about accuracy. ``actuator-bench check``
re-runs the scenario with ``sim.timestep`` halved and quartered (the control period, the sensors and
the controller unchanged, so only the physics step changes: twice and four times the substeps per
control period). A step h is **converged** when the runs at h/2 *and* h/4 both agree with the run at h
(:func:`verdict`):

``theta_load``
    the load-angle trajectory, sample by sample, through its estimated error at h: for a first-order
    integrator (MuJoCo's Euler/implicitfast; tested) theta_h - theta = C*h + O(h^2), so
    2*max|theta_h - theta_{h/2}| and (4/3)*max|theta_h - theta_{h/4}| both estimate max|theta_h - theta|;
    the larger of the two must be <= :data:`TOL_TRAJECTORY_J0` x j0 (the two steps agree on where
    the load is within the gear play to a tenth of its half-width: which flank is in contact, hence
    the transmitted torque, the dead-zone and w estimates). Comparing with h/4 too catches what a
    single halving hides: an event (a stick, a flank change) that flips between h/2 and h/4;
``stick_onsets``
    the counts at h/2 and at h/4 each within the onset tolerance of the count at h;
``rms_error``, ``max_error``, ``stuck_fraction``
    each within its tolerance of h's against both h/2 and h/4.

The differences between consecutive steps (``comparisons``: (h, h/2), (h/2, h/4), ...) are what the
verdicts are built from; each pair says which tolerance its *difference* meets. A pair whose
load-angle difference is within 0.1 j0 can still leave an error of 0.2 j0 at its coarser step (the
difference of a first-order method is half the error) - which is why the verdict does not rest on a
pair alone. The criteria, per pair:

``rms_error``, ``max_error``
    the run's tracking metrics (``metrics.settle`` applies), relative difference
    <= :data:`TOL_ERROR_REL` (or absolute <= :data:`TOL_ERROR_ABS` for a near-perfect tracker);
``stuck_fraction``
    fraction of the scored control samples with the reducer at rest (below), absolute difference
    <= :data:`TOL_STUCK_ABS`;
``stick_onsets``
    number of samples where the reducer comes to rest after moving (a moving -> stuck transition;
    the initial rest is not an onset), difference <= max(:data:`TOL_ONSETS_ABS`,
    :data:`TOL_ONSETS_REL` x the larger count);
``theta_load``
    the load-angle trajectory itself, sample by sample: max |theta_load(h) - theta_load(h/2)| <=
    :data:`TOL_TRAJECTORY_J0` x j0, i.e. the two steps agree on where the load is within the gear
    play to a tenth of its half-width (which flank is in contact, hence the transmitted torque, the
    dead-zone and w estimates).

**At rest.** A sample is stuck when |omega_reducer| < ``rest_velocity`` = :data:`REST_FACTOR` x
F_b (1 - d0) h / I_red: the residual slip velocity of a shaft held by MuJoCo's soft frictionloss
constraint (F_b = breakaway [N*m], d0 = :data:`actuator_bench.plant.builder.FRICTION_IMPEDANCE`, the
constraint's time constant 2h, I_red the reducer-side inertia [kg*m^2]) at the scenario's step h,
with a factor 100 of margin; ``noslip_iterations`` removes most of that slip (a held shaft then
moves ~1e-17 rad/s), so the threshold is conservative both with and without noslip. The same
threshold is used at every step size compared. A moving shaft crosses it only on the one sample
where it stops or reverses. (Tested against the friction row's solver state and constant-torque
holds in ``tests/test_check.py``.)

``converged`` is the verdict on h (from the runs at h, h/2, h/4). When it is False,
``converged_timestep`` is the first step h/2^k (k >= 1) whose verdict is (its runs at h/2^(k+1) and
h/2^(k+2) found by further halvings, down to ``h / 2**max_halvings``: verdicts down to
``h / 2**(max_halvings - 2)``); None when none is within the cap (then the trajectory is sensitive to
the step at every size tried - e.g. chaotic stick-slip or rattling in the play - and
``extrapolated_timestep`` gives, where the estimated errors shrink with the step, the step a
first-order extrapolation predicts). Why these tolerances, and the verdicts measured on the built-in
scenarios: docs/scenarios.md, "The accuracy rule".

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> res = check_timestep(load_scenario("paper_simulation", ["sim.duration=1"]))
>>> res["converged"], [s["substeps"] for s in res["steps"]]
(True, [2, 4, 8])
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..config.scenario import Scenario
from ..plant.builder import FRICTION_IMPEDANCE
from ..runs.runner import run_scenario

#: rms/max tracking error: relative difference allowed between consecutive steps [-]
TOL_ERROR_REL = 0.01
#: ... or absolute [rad] (a tracker this good is converged whatever the ratio)
TOL_ERROR_ABS = 1e-6
#: stuck fraction: absolute difference allowed [-] (one per cent of the scored samples)
TOL_STUCK_ABS = 0.01
#: stick onsets: difference allowed, the larger of this count ...
TOL_ONSETS_ABS = 1
#: ... and this fraction of the larger count
TOL_ONSETS_REL = 0.05
#: load-angle trajectory: max sample-by-sample difference allowed, in units of j0 [-]
TOL_TRAJECTORY_J0 = 0.1
#: margin of the rest threshold over the frictionloss constraint's residual slip velocity [-]
REST_FACTOR = 100.0
#: default number of halvings of the scenario's step tried in all (h/2, h/4 always, then up to h/2**this:
#: verdicts down to h/2**(this - 2))
MAX_HALVINGS = 6
#: the first-order error estimates of the load angle at h from its differences with h/2 and with h/4:
#: theta_h - theta_{h/2} = C h/2 and theta_h - theta_{h/4} = 3 C h/4 when theta_h - theta = C h
ERROR_FROM_HALF = 2.0
ERROR_FROM_QUARTER = 4.0 / 3.0

CRITERIA = ("rms_error", "max_error", "stuck_fraction", "stick_onsets", "theta_load")


def rest_velocity(sc: Scenario) -> float:
    """|omega_reducer| [rad/s] below which the reducer counts as at rest (module doc)."""
    f_b = sc.plant.friction.breakaway
    return REST_FACTOR * f_b * (1.0 - FRICTION_IMPEDANCE) * sc.sim.timestep / sc.plant.reducer_side_inertia


def stick_statistics(omega_reducer: np.ndarray, threshold: float) -> tuple[float, int]:
    """(fraction of samples at rest, number of moving -> stuck transitions) of a velocity trace [rad/s].

    >>> stick_statistics(np.array([0.0, 0.0, 1.0, 0.0, 2.0, 2.0, 0.0, 0.0]), 1e-3)
    (0.625, 2)
    """
    stuck = np.abs(omega_reducer) < threshold
    if stuck.size == 0:
        return float("nan"), 0
    return float(np.mean(stuck)), int(np.count_nonzero(stuck[1:] & ~stuck[:-1]))


def with_timestep(sc: Scenario, timestep: float) -> Scenario:
    """``sc`` with ``sim.timestep`` replaced (the control period unchanged: more substeps)."""
    return dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, timestep=timestep))


def _run(sc: Scenario, threshold: float, progress: Callable[[int, int], None] | None = None
         ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    res = run_scenario(sc, progress=progress)
    tr = res.traces
    sel = tr["time"] >= sc.metrics.settle - 1e-12
    frac, onsets = stick_statistics(tr["omega_reducer"][sel], threshold)
    m = res.metrics
    row = {"timestep": sc.sim.timestep, "substeps": sc.sim.substeps,
           "rms_error": m.get("rms_error", float("nan")), "max_error": m.get("max_error", float("nan")),
           "stuck_fraction": frac, "stick_onsets": onsets, "control_steps": m.get("control_steps", 0),
           "wall_time_s": m.get("wall_time_s", float("nan")),
           "status": "ok" if res.diverged is None else "diverged"}
    if res.diverged is not None:
        row["diverged"] = str(res.diverged)
    return row, {"theta_load": np.array(tr["theta_load"][sel])}


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b) if b != 0 else (0.0 if a == b else math.inf)


def compare_pair(a: dict[str, Any], b: dict[str, Any], ta: dict[str, np.ndarray], tb: dict[str, np.ndarray],
                 half_width: float) -> dict[str, Any]:
    """Differences between the runs at step h (``a``) and h/2 (``b``) and which tolerances they meet."""
    n = min(ta["theta_load"].size, tb["theta_load"].size)
    dth = float(np.max(np.abs(ta["theta_load"][:n] - tb["theta_load"][:n]))) if n else math.inf
    d_on = abs(a["stick_onsets"] - b["stick_onsets"])
    out: dict[str, Any] = {
        "timesteps": [a["timestep"], b["timestep"]],
        "rms_error_rel_diff": _rel(a["rms_error"], b["rms_error"]),
        "max_error_rel_diff": _rel(a["max_error"], b["max_error"]),
        "stuck_fraction_diff": abs(a["stuck_fraction"] - b["stuck_fraction"]),
        "stick_onsets_diff": d_on,
        "theta_load_max_diff": dth,
        "theta_load_max_diff_over_j0": dth / half_width,
    }
    ok = a["status"] == "ok" and b["status"] == "ok"
    within = {
        "rms_error": ok and (out["rms_error_rel_diff"] <= TOL_ERROR_REL or abs(a["rms_error"] - b["rms_error"]) <= TOL_ERROR_ABS),
        "max_error": ok and (out["max_error_rel_diff"] <= TOL_ERROR_REL or abs(a["max_error"] - b["max_error"]) <= TOL_ERROR_ABS),
        "stuck_fraction": ok and out["stuck_fraction_diff"] <= TOL_STUCK_ABS,
        "stick_onsets": ok and d_on <= max(TOL_ONSETS_ABS, TOL_ONSETS_REL * max(a["stick_onsets"], b["stick_onsets"])),
        "theta_load": ok and dth <= TOL_TRAJECTORY_J0 * half_width,
    }
    out["within_tolerance"] = within
    out["converged"] = all(within.values())
    return out


def _onsets_within(a: int, b: int) -> bool:
    return abs(a - b) <= max(TOL_ONSETS_ABS, TOL_ONSETS_REL * max(a, b))


def verdict(rows: list[dict[str, Any]], traces: list[dict[str, np.ndarray]], half_width: float) -> dict[str, Any]:
    """The verdict on the step of ``rows[0]`` from the runs at h, h/2, h/4 (``rows``, ``traces``: those
    three, as :func:`check_timestep` makes them; ``half_width`` j0 [rad]): every criterion of the
    module doc against both finer runs, the load angle through its first-order error estimate.

    >>> th = np.linspace(0.0, 1.0, 5)
    >>> rows = [{"timestep": h, "status": "ok", "rms_error": 0.1, "max_error": 0.2, "stuck_fraction": 0.5,
    ...          "stick_onsets": 3} for h in (1e-3, 5e-4, 2.5e-4)]
    >>> v = verdict(rows, [{"theta_load": th + e} for e in (4e-4, 2e-4, 1e-4)], 0.01)   # error C*h: 0.04 j0 at h
    >>> round(v["theta_load_error_over_j0"], 12), v["converged"]
    (0.04, True)
    """
    a, b, c = rows
    thetas = [t["theta_load"] for t in traces]
    n = min(x.size for x in thetas)

    def diff(x: np.ndarray) -> float:
        return float(np.max(np.abs(thetas[0][:n] - x[:n]))) if n else math.inf

    d_half, d_quarter = diff(thetas[1]), diff(thetas[2])
    err = max(ERROR_FROM_HALF * d_half, ERROR_FROM_QUARTER * d_quarter)
    ok = all(r["status"] == "ok" for r in rows)

    def error_within(key: str) -> bool:
        return all(_rel(a[key], r[key]) <= TOL_ERROR_REL or abs(a[key] - r[key]) <= TOL_ERROR_ABS for r in (b, c))

    out: dict[str, Any] = {
        "timestep": a["timestep"],
        "against": [b["timestep"], c["timestep"]],
        "theta_load_error": err,
        "theta_load_error_over_j0": err / half_width,
        "theta_load_max_diff_over_j0": [d_half / half_width, d_quarter / half_width],
        "stick_onsets": [a["stick_onsets"], b["stick_onsets"], c["stick_onsets"]],
        "stick_onsets_diff": [abs(a["stick_onsets"] - r["stick_onsets"]) for r in (b, c)],
        "rms_error_rel_diff": max(_rel(a["rms_error"], r["rms_error"]) for r in (b, c)),
        "max_error_rel_diff": max(_rel(a["max_error"], r["max_error"]) for r in (b, c)),
        "stuck_fraction_diff": max(abs(a["stuck_fraction"] - r["stuck_fraction"]) for r in (b, c)),
    }
    within = {
        "rms_error": ok and error_within("rms_error"),
        "max_error": ok and error_within("max_error"),
        "stuck_fraction": ok and out["stuck_fraction_diff"] <= TOL_STUCK_ABS,
        "stick_onsets": ok and all(_onsets_within(a["stick_onsets"], r["stick_onsets"]) for r in (b, c)),
        "theta_load": ok and err <= TOL_TRAJECTORY_J0 * half_width,
    }
    out["within_tolerance"] = within
    out["converged"] = all(within.values())
    return out


def _extrapolate(pairs: list[dict[str, Any]], half_width: float, theta_key: str = "theta_load_max_diff"
                 ) -> float | None:
    """Step that a first-order extrapolation predicts meets every tolerance, or None.

    ``pairs``: entries for successive halvings with ``timesteps`` (the step and finer ones), the
    relative/absolute differences and ``theta_key`` [rad] (the verdicts' ``theta_load_error``, or a
    pair's difference). Only where convergence is observed: every figure still outside its
    tolerance in the last entry must have shrunk by at least 1.5x at every halving so far (first
    order gives 2x); the last ratio then extrapolates it. Onset counts (integers) are not extrapolated.
    """
    if len(pairs) < 2 or not pairs[-1]["within_tolerance"]["stick_onsets"]:
        return None
    h = pairs[-1]["timesteps"][1]
    need = 0
    checks = (("rms_error_rel_diff", TOL_ERROR_REL), ("max_error_rel_diff", TOL_ERROR_REL),
              ("stuck_fraction_diff", TOL_STUCK_ABS), (theta_key, TOL_TRAJECTORY_J0 * half_width))
    for key, tol in checks:
        d = [p[key] for p in pairs]
        if d[-1] <= tol:
            continue
        if not all(math.isfinite(x) and x > 0 for x in d) or any(a / b < 1.5 for a, b in zip(d[:-1], d[1:])):
            return None
        ratio = d[-2] / d[-1]
        need = max(need, math.ceil(math.log(d[-1] / tol) / math.log(ratio)))
    return h / 2 ** (need - 1) if need else None


def check_timestep(sc: Scenario, max_halvings: int = MAX_HALVINGS,
                   progress: Callable[[float, float], None] | None = None) -> dict[str, Any]:
    """Run ``sc`` at h, h/2, h/4 (and, if h is not converged, further halvings up to
    ``h / 2**max_halvings``); per-step figures, pairwise comparisons and the verdict (module doc).

    Everything returned is JSON-able. ``converged`` is None if a run diverged. ``progress(done,
    total)`` is told the physics steps of the runs made and planned (a run at h/2**k costs 2**k
    times the control steps; a further halving, once needed, adds to the total).
    """
    if max_halvings < 2:
        raise ValueError(f"max_halvings: expected >= 2, got {max_halvings}")
    h = sc.sim.timestep
    threshold = rest_velocity(sc)
    j0 = sc.plant.backlash.half_width
    steps: list[dict[str, Any]] = []
    pairs: list[dict[str, Any]] = []
    verdicts: list[dict[str, Any]] = []
    traces: list[dict[str, np.ndarray]] = []
    converged_at: float | None = None
    n = sc.sim.n_control
    for k in range(max_halvings + 1):
        # the work in control steps at h: h/2**k costs 2**k of them per step; h, h/2, h/4 are planned
        total = n * (2 ** (max(2, k) + 1) - 1)

        def part(done: int, _n: int, base: int = n * (2 ** k - 1), scale: int = 2 ** k, total: int = total) -> None:
            if progress is not None:
                progress(base + scale * done, total)

        row, tr = _run(with_timestep(sc, h / 2 ** k), threshold, part)
        steps.append(row)
        traces = traces[-2:] + [tr]          # the last three runs: a verdict's
        if k >= 1:
            pairs.append(compare_pair(steps[-2], row, traces[-2], tr, j0))
        if row["status"] != "ok":
            break
        if k >= 2:
            verdicts.append(verdict(steps[-3:], traces, j0))
            if verdicts[-1]["converged"]:
                converged_at = verdicts[-1]["timestep"]
                break
    diverged = any(s["status"] != "ok" for s in steps)
    converged = None if diverged else bool(verdicts[0]["converged"])
    out: dict[str, Any] = {
        "scenario": sc.name,
        "timestep": h,
        "control_period": sc.sim.control_period,
        "duration": sc.sim.duration,
        "rest_velocity": threshold,
        "steps": steps,
        "comparisons": pairs,
        "verdicts": verdicts,
        "converged": converged,
        "converged_timestep": h if converged else converged_at,
        "extrapolated_timestep": None,
        "tolerance": {"rms_error_rel": TOL_ERROR_REL, "max_error_rel": TOL_ERROR_REL, "error_abs": TOL_ERROR_ABS,
                      "stuck_fraction_abs": TOL_STUCK_ABS, "stick_onsets_abs": TOL_ONSETS_ABS,
                      "stick_onsets_rel": TOL_ONSETS_REL, "theta_load_error_over_j0": TOL_TRAJECTORY_J0,
                      "theta_load_error_estimate": f"max({ERROR_FROM_HALF:g}*max|d theta_load| vs h/2, "
                                                   f"{ERROR_FROM_QUARTER:.4g}*max|d theta_load| vs h/4)"},
    }
    if converged is False and converged_at is None:
        ext = [{**v, "timesteps": [v["timestep"], *v["against"]]} for v in verdicts]
        out["extrapolated_timestep"] = _extrapolate(ext, j0, "theta_load_error")
    return out


def jsonable(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None (strict JSON has no NaN/inf)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _g(x: float) -> str:
    return f"{x:.4g}" if isinstance(x, (int, float)) and math.isfinite(x) else str(x)


def format_check(res: dict[str, Any]) -> str:
    """The human-readable report of :func:`check_timestep`."""
    lines = [f"{res['scenario']}: time-step check, control period {_g(res['control_period'])} s, "
             f"duration {_g(res['duration'])} s; at rest: |omega_reducer| < {res['rest_velocity']:.3g} rad/s"]
    head = f"{'timestep [s]':>13} {'substeps':>8} {'rms_error':>11} {'max_error':>11} {'stuck_frac':>10} {'onsets':>7}  status"
    lines += [head, "-" * len(head)]
    for s in res["steps"]:
        lines.append(f"{s['timestep']:>13.4g} {s['substeps']:>8d} {s['rms_error']:>11.5g} {s['max_error']:>11.5g} "
                     f"{s['stuck_fraction']:>10.4f} {s['stick_onsets']:>7d}  {s['status']}")
    for p in res["comparisons"]:
        bad = [c for c in CRITERIA if not p["within_tolerance"][c]]
        lines.append(f"h = {_g(p['timesteps'][0])} vs {_g(p['timesteps'][1])}: d rms {p['rms_error_rel_diff']:.2%}, "
                     f"d max {p['max_error_rel_diff']:.2%}, d stuck {p['stuck_fraction_diff']:.4f}, "
                     f"d onsets {p['stick_onsets_diff']}, max |d theta_load| {p['theta_load_max_diff_over_j0']:.3g} j0 -> "
                     + ("differences within tolerance" if not bad else "outside: " + ", ".join(bad)))
    for v in res.get("verdicts", []):
        bad = [c for c in CRITERIA if not v["within_tolerance"][c]]
        d2, d4 = v["theta_load_max_diff_over_j0"]
        lines.append(f"verdict on h = {_g(v['timestep'])} (against {_g(v['against'][0])} and {_g(v['against'][1])}): "
                     f"load-angle error ~ {v['theta_load_error_over_j0']:.3g} j0 (2 x {d2:.3g}, 4/3 x {d4:.3g}; bar "
                     f"{_g(res['tolerance']['theta_load_error_over_j0'])}), onsets "
                     f"{'/'.join(str(x) for x in v['stick_onsets'])} -> "
                     + ("converged" if not bad else "not converged: " + ", ".join(bad)))
    if res["converged"] is None:
        lines.append("converged: unknown (a run diverged)")
    elif res["converged"]:
        lines.append(f"converged: true at sim.timestep = {_g(res['timestep'])} s")
    elif res["converged_timestep"] is not None:
        lines.append(f"converged: false; the first step that converges: sim.timestep = {_g(res['converged_timestep'])} s")
    else:
        ext = res["extrapolated_timestep"]
        tried = res["comparisons"][-1]["timesteps"][1]
        lines.append(f"converged: false; no step down to {_g(tried)} s converges"
                     + (f" (a first-order extrapolation predicts sim.timestep = {_g(ext)} s)" if ext else
                        ": the differences do not shrink with the step (sensitive dynamics; trust statistics, "
                        "not the trajectory)"))
    return "\n".join(lines)
