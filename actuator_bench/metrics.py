"""Scalar scores of a run, computed from its traces (t >= settle).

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

from typing import Mapping

import numpy as np


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def tracking_metrics(tr: Mapping[str, np.ndarray], settle: float, torque_limit: float) -> dict[str, float]:
    """rms/max tracking error [rad], control effort [N*m], total variation [N*m], saturation share [-]."""
    sel = tr["time"] >= settle - 1e-12
    e = tr["error"][sel]
    u = tr["u"][sel]
    uc = tr["u_command"][sel]
    return {
        "rms_error": _rms(e),
        "max_error": float(np.max(np.abs(e))) if e.size else float("nan"),
        "u_rms": _rms(u),
        "u_max": float(np.max(np.abs(u))) if u.size else float("nan"),
        "u_total_variation": float(np.sum(np.abs(np.diff(u)))) if u.size > 1 else 0.0,
        "saturation_fraction": float(np.mean(np.abs(uc) > torque_limit * (1 + 1e-12))) if uc.size else float("nan"),
        "samples_scored": int(e.size),
    }


def estimation_metrics(tr: Mapping[str, np.ndarray], settle: float) -> dict[str, float]:
    """rms of the observers' errors [N*m]: F_hat vs friction_true, w_hat vs w_true (NaN without them)."""
    sel = tr["time"] >= settle - 1e-12
    out = {}
    for name, est, true in (("friction_rms_error", "friction_hat", "friction_true"), ("w_rms_error", "w_hat", "w_true")):
        if est in tr and true in tr and sel.any():
            out[name] = _rms(tr[est][sel] - tr[true][sel])
        else:
            out[name] = float("nan")
    return out


def run_metrics(tr: Mapping[str, np.ndarray], settle: float, torque_limit: float, rows: int, substeps: int,
                control_period: float, divergence: tuple[float, int, str] | None) -> dict:
    """The metrics of one run (single or one simulation of a batch): scores of its ``rows`` samples,
    step counts, simulated time [s] and status; ``divergence`` = (time [s], step, reason) or None."""
    out: dict = {}
    if rows:
        out.update(tracking_metrics(tr, settle, torque_limit))
        out.update(estimation_metrics(tr, settle))
    out.update({"steps": rows * substeps, "control_steps": rows, "sim_time_s": rows * control_period,
                "status": "ok" if divergence is None else "diverged"})
    if divergence is not None:
        out.update({"diverged_at_time": divergence[0], "diverged_at_step": divergence[1],
                    "diverged_reason": divergence[2]})
    return out
