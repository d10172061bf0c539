"""The probes' plots: a probe's CSV (``friction.csv`` -> ``friction.png``, the paper's Fig. 1-right;
``backlash.csv`` -> ``backlash.png``, Fig. 3; the motor line; pre-sliding) with the measured points, the
model and the residual measured - model. A new probe is one entry of :data:`PROBE_PLOTS`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...control.laws import dead_zone_torque, lugre_steady_state
from ...errors import InputFileError
from .common import _RC, _finish, _friction_label, _friction_model_curve, _keep_legends_off_data, _new_figure, _plot, _save
from .reading import RunData, _read_scenario_yaml, _why

#: a dense model curve for a probe: (plain-YAML scenario, measured x) -> ([(x, y) segments], label) or None
ModelCurve = Callable[[RunData, np.ndarray], tuple[list[tuple[np.ndarray, np.ndarray]], str] | None]


def _friction_curve(sc: RunData, x: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]], str] | None:
    nz = np.abs(x[x != 0])
    if nz.size == 0:
        return None
    plant = sc.scenario.get("plant")
    friction = plant.get("friction") if isinstance(plant, Mapping) else None
    if isinstance(friction, Mapping) and friction.get("model") == "lugre":   # its steady state g(w) sign(w) + alpha2 w
        vals = [sc.value("plant", "friction", k) for k in ("coulomb", "stiction", "viscous", "stribeck_velocity")]
        if None in vals:
            return None
        a0, a1, a2, ws = (float(v) for v in vals if v is not None)
        segs = [(w, lugre_steady_state(w, a0, a1, a2, ws))
                for w in (s * np.geomspace(float(nz.min()), e, 400) for s, e in ((-1.0, -float(x.min())), (1.0, float(x.max())))
                          if e > 0)]
        return segs, f"LuGre steady state, plant α0 = {a0:g}, α1 = {a1:g} N·m, α2 = {a2:g} N·m·s/rad, ωs = {ws:g} rad/s"
    fr = sc.plant_friction()
    if fr is None:
        return None
    return _friction_model_curve(fr, x, float(nz.min()), 400), f"eq (2) model, plant {_friction_label(fr)}"


def _backlash_curve(sc: RunData, x: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]], str] | None:
    k, j0 = sc.value("plant", "backlash", "stiffness"), sc.value("plant", "backlash", "half_width")
    if k is None or j0 is None or x.size == 0:
        return None
    lo, hi = float(x.min()), float(x.max())
    grid = np.unique(np.concatenate([np.linspace(lo, hi, 400), [v for v in (-j0, j0) if lo < v < hi]]))
    return ([(grid, dead_zone_torque(grid, k, j0))],
            f"model (section II.C): C = K·(Δθ − j0·sign Δθ) past ±j0, K = {k:g} N·m/rad, j0 = {j0:g} rad")


def _motor_curve(sc: RunData, x: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]], str] | None:
    """The DC motor line at full supply voltage, count*N*Kt*(V - Ke*N*w)/R clipped at count*N*Kt*I_limit
    (identical motors; with a spread the CSV's model column, which uses each motor's drawn constants)."""
    keys = ("count", "torque_constant", "back_emf_constant", "resistance", "supply_voltage", "current_limit")
    vals = [sc.value("plant", "motors", k) for k in keys]
    gear = sc.value("plant", "gear_ratio")
    motors = sc.scenario.get("plant", {}).get("motors", {}) if isinstance(sc.scenario, Mapping) else {}
    spread = motors.get("spread") if isinstance(motors, Mapping) else None
    if gear is None or spread is not None or x.size == 0:
        return None
    n, kt, ke, r, v, i_lim = (float(a) if a is not None else float("nan") for a in vals)
    if not all(math.isfinite(a) for a in (n, kt, ke, r, v, i_lim)):
        return None
    lo, hi = float(x.min()), float(x.max())
    corner = (v - r * i_lim) / (ke * gear)    # where the line leaves the current limit
    grid = np.unique(np.concatenate([np.linspace(lo, hi, 400), [corner] if lo < corner < hi else []]))
    limit = n * gear * kt * i_lim
    return ([(grid, np.clip(n * gear * kt * (v - ke * gear * grid) / r, -limit, limit))],
            f"n·N·Kt·(V − Ke·N·ω)/R, ≤ n·N·Kt·I_lim ({v:g} V, {i_lim:g} A)")


def _gear_curve(sc: RunData, x: np.ndarray) -> tuple[list[tuple[np.ndarray, np.ndarray]], str] | None:
    eta = sc.value("plant", "gear_efficiency")
    back = sc.value("plant", "gear_backdrive_efficiency")
    if eta is None or x.size == 0:
        return None
    eta_b = eta if back is None else back
    if not (eta > 0 and eta_b > 0):
        return None
    grid = np.linspace(min(float(x.min()), 0.0), max(float(x.max()), 0.0), 200)
    return ([(grid, eta * grid), (grid, grid / eta_b)],
            f"η·τ_in driving (η = {eta:g}), τ_in/η_b back-driven (η_b = {eta_b:g})")


@dataclass(frozen=True)
class ProbePlot:
    """How to plot one probe CSV: the columns, axis labels with units, and the model it is checked against.

    ``x``/``measured`` (and ``model``, the model evaluated at each measured x, if the probe has one)
    are CSV column names; ``curve`` draws the model densely from the ``scenario.yaml`` beside the CSV
    (without it, or without that file, the ``model`` column is drawn as a line); ``xscale`` is
    ``"linear"`` or ``"symlog"`` (linear within the smallest nonzero |x| measured).
    """

    title: str
    x: str
    x_label: str
    measured: str
    y_label: str
    model: str | None = None
    model_label: str = "model"
    curve: ModelCurve | None = None
    xscale: str = "linear"


#: one entry per probe CSV (``<name>.csv`` -> ``<name>.png``)
PROBE_PLOTS: dict[str, ProbePlot] = {
    "friction": ProbePlot(
        "Fig. 1 (right) - friction torque against velocity, measured through the physics",
        "omega", "reducer output velocity ω [rad/s] (symmetric log scale)", "torque_measured",
        "friction torque F [N·m]", "torque_model", "eq (2)", _friction_curve, "symlog"),
    "backlash": ProbePlot(
        "Fig. 3 - transmitted torque against the play, measured through the physics",
        "delta_theta", "Δθ = θ − N·θe [rad]", "torque_measured", "transmitted torque C [N·m]",
        "torque_model", "dead zone (section II.C)", _backlash_curve),
    "motor": ProbePlot(
        "The motors' torque against speed at full supply voltage, measured through the physics",
        "omega", "reducer output speed ω [rad/s]", "torque_measured", "motors' output torque [N·m]",
        "torque_model", "DC motor line", _motor_curve),
    "gear": ProbePlot(
        "The gear's output torque against its input, driving and back-driven, measured through the physics",
        "torque_input", "mesh input torque τ_in = N·Σ motor torques [N·m]", "torque_output",
        "output torque received [N·m]", "torque_model", "η·τ_in driving, τ_in/η_b back-driven", _gear_curve),
    "presliding": ProbePlot(
        "Pre-sliding: reducer displacement under a torque loop below breakaway, measured through the physics",
        "torque", "applied output torque [N·m] (0 → +0.8·F_s → −0.8·F_s → 0)", "displacement",
        "reducer displacement [rad]"),
}


def _read_probe_csv(path: Path, cols: Sequence[str]) -> dict[str, np.ndarray]:
    expected = f"a CSV with a header naming {', '.join(cols)} and numeric rows"
    if not path.is_file():
        raise InputFileError(path, "does not exist" if not path.exists() else "is not a file", expected)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputFileError(path, f"cannot be read as CSV ({_why(exc)})", expected) from None
    if not rows:
        raise InputFileError(path, "is empty", expected)
    header = [h.strip() for h in rows[0]]
    missing = [c for c in cols if c not in header]
    if missing:
        raise InputFileError(path, f"has no column{'s' if len(missing) > 1 else ''} {', '.join(missing)}", expected)
    idx = [header.index(c) for c in cols]
    try:
        data = np.array([[float(r[i]) for i in idx] for r in rows[1:] if r], dtype=float).reshape(-1, len(cols))
    except (ValueError, IndexError) as exc:
        raise InputFileError(path, f"has a row that is not {len(header)} numbers ({_why(exc)})", expected) from None
    if data.shape[0] == 0:
        raise InputFileError(path, "has no data rows", expected)
    return {c: data[:, i] for i, c in enumerate(cols)}


def _symlog_x(ax: Any, x: np.ndarray) -> None:
    """Symmetric log x axis, linear (and narrow) inside the smallest nonzero |x|, ticks at ±decades and 0."""
    nz = np.abs(x[x != 0])
    if nz.size == 0:
        return
    lo, hi = float(nz.min()), float(nz.max())
    ax.set_xscale("symlog", linthresh=lo, linscale=0.6)
    decades = 10.0 ** np.arange(round(math.log10(lo)), round(math.log10(hi)) + 1)
    ax.set_xticks(np.concatenate([-decades[::-1], [0.0], decades]))


def make_probe_figure(csv_path: Path | str, kind: str | None = None) -> Any:
    """The plot of a probe CSV as a matplotlib Figure; ``kind`` (default: the file's stem) picks the
    :data:`PROBE_PLOTS` entry. Raises :class:`~actuator_bench.errors.InputFileError` for a bad CSV."""
    import matplotlib

    path = Path(csv_path)
    kind = kind or path.stem
    if kind not in PROBE_PLOTS:
        raise ValueError(f"probe plot: expected one of {', '.join(PROBE_PLOTS)}, got {kind!r}")
    spec = PROBE_PLOTS[kind]
    cols = [spec.x, spec.measured] + ([spec.model] if spec.model else [])
    data = _read_probe_csv(path, cols)
    x, y = data[spec.x], data[spec.measured]
    sc_path = path.with_name("scenario.yaml")
    sc = RunData(kind, {}, {}, _read_scenario_yaml(sc_path) if sc_path.is_file() else {})
    order = np.argsort(x, kind="stable")
    with matplotlib.rc_context(_RC):
        fig = _new_figure(8.0, 6.0 if spec.model else 4.8)
        if spec.model:
            ax, res = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": (3.0, 1.0)})
        else:
            ax, res = fig.subplots(1, 1), None
        _plot(ax, x, y, f"measured ({x.size} points)", "measured", ls="none", marker="o", ms=4.5, mfc="none",
              mec="tab:blue", mew=1.1)
        drawn = spec.curve(sc, x) if spec.curve is not None else None
        if drawn is not None:
            segments, label = drawn
            for i, (cx, cy) in enumerate(segments):
                _plot(ax, cx, cy, label if i == 0 else "_", f"model{i}",
                      color="k", lw=1.0, ls="--", zorder=1)
        elif spec.model:
            _plot(ax, x[order], data[spec.model][order], f"{spec.model_label} model at the measured points", "model0",
                  color="k", lw=1.0, ls="--", zorder=1)
        ax.set_ylabel(spec.y_label)
        if spec.xscale == "symlog":
            _symlog_x(ax, x)
        else:
            ax.set_xscale(spec.xscale)
        _finish(ax, xlabel=None if res is not None else spec.x_label)
        if res is not None and spec.model:
            r = y - data[spec.model]
            _plot(res, x[order], r[order], "measured − model", "residual", color="tab:red", marker="o", ms=3, lw=0.8)
            res.axhline(0.0, color="k", lw=0.5)
            unit = spec.y_label[spec.y_label.rfind("["):] if "[" in spec.y_label else ""
            res.set_ylabel(f"residual {unit}")
            res.set_title(f"measured − model: worst |·| = {float(np.max(np.abs(r))):.3g} {unit.strip('[]')}", fontsize=8)
            _finish(res, xlabel=spec.x_label)
        fig.suptitle(spec.title)
        _keep_legends_off_data(fig)
    return fig


def write_probe_plot(csv_path: Path | str, kind: str | None = None) -> Path:
    """Write the plot of a probe CSV beside it (``friction.csv`` -> ``friction.png``); return its path."""
    path = Path(csv_path)
    return _save(make_probe_figure(path, kind), path.with_suffix(".png"))
