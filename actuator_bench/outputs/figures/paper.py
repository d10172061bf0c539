"""The paper's figures 7-11 and 14 of a run or a compare (the table in :mod:`actuator_bench.outputs.figures`):
one panel function per figure, :func:`build_figures` (the Figure objects), :func:`make_figures` and
:func:`write_figures` (``DIR/figures/*.png``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...control.registry import DEFAULT_KIND
from .common import (
    _RC,
    _finish,
    _friction_label,
    _friction_model_curve,
    _keep_legends_off_data,
    _new_figure,
    _plot,
    _save,
)
from .reading import RunData, load_runs

FIGURE_FILES: tuple[str, ...] = (
    "fig07_tracking.png", "fig08_reducer_io.png", "fig09_velocity.png",
    "fig10_transmitted_torque.png", "fig11_deadzone_friction.png", "fig14_friction_velocity.png",
)

NO_ESTIMATE = "no estimate (variant has none)"
NOT_SCORED = "not scored"
_THETA_DOT, _F_HAT = r"$\dot\theta$", r"$\hat F$"   # combining marks render misplaced


def _settle_window(ax: Any, run: RunData) -> None:
    """Shade t < metrics.settle (what the metrics ignore)."""
    settle = run.settle
    t = run.traces["time"]
    if settle is None or settle <= t[0]:
        return
    end = min(settle, float(t[-1]))
    span = ax.axvspan(float(t[0]), end, color="0.55", alpha=0.18, lw=0,
                      label=f"t < settle = {settle:g} s: {NOT_SCORED}")
    span.set_gid("settle")


def _fig7(axs: Sequence[Any], run: RunData) -> None:
    top, bottom = axs
    tr = run.traces
    t = tr["time"]
    _plot(top, t, tr["theta_ref"], "θd reference", "theta_ref", color="k", lw=1.0, ls="--")
    _plot(top, t, tr["theta_load"], "θ output (load)", "theta_load", color="tab:blue", lw=1.2)
    top.set_ylabel("position [rad]")
    _plot(bottom, t, tr["error"], "e = θ − θd", "error", color="tab:red", lw=0.9)
    bottom.axhline(0.0, color="k", lw=0.5)
    bottom.set_ylabel("tracking error e [rad]")
    for ax in axs:
        _settle_window(ax, run)
    _finish(top, xlabel=None)
    _finish(bottom)


def _j0_lines(ax: Any, run: RunData, notes: list[str]) -> None:
    j0 = run.half_width
    if j0 is None:
        notes.append("j0: no plant.backlash.half_width in scenario.yaml")
        return
    ax.axhline(j0, color="k", ls="--", lw=0.8, label=f"±j0 = ±{j0:g} rad (plant)", gid="j0")
    ax.axhline(-j0, color="k", ls="--", lw=0.8, gid="-j0")


def _fig8(axs: Sequence[Any], run: RunData) -> None:
    top, bottom = axs
    tr = run.traces
    t = tr["time"]
    _plot(top, t, tr["theta_reducer"], "input N·θe (reducer output gear)", "theta_reducer", color="tab:orange", lw=1.2)
    _plot(top, t, tr["theta_load"], "output θ (load)", "theta_load", color="tab:blue", lw=1.2, ls=":")
    top.set_ylabel("position [rad]")
    _finish(top, xlabel=None)
    notes: list[str] = []
    _plot(bottom, t, tr["delta_theta"], "Δθ = θ − N·θe (the play)", "delta_theta", color="tab:purple", lw=0.9)
    _j0_lines(bottom, run, notes)
    bottom.set_ylabel("play Δθ [rad]")
    _finish(bottom, notes)


def _fig9(axs: Sequence[Any], run: RunData) -> None:
    (ax,) = axs
    tr = run.traces
    t = tr["time"]
    _plot(ax, t, tr["omega_load_est"], f"{_THETA_DOT} from the encoder", "omega_load_est", color="tab:green", lw=0.8)
    _plot(ax, t, tr["omega_load"], f"{_THETA_DOT} true", "omega_load", color="tab:blue", lw=1.0)
    _plot(ax, t, tr["omega_ref"], r"$\dot\theta_d$ reference", "omega_ref", color="k", lw=1.0, ls="--")
    ax.set_ylabel("load velocity [rad/s]")
    _finish(ax)


def _measured_delta_theta(run: RunData) -> tuple[np.ndarray, str]:
    """Δθ from the encoders (what ŵ was computed from) when recorded, else the true Δθ [rad]."""
    tr = run.traces
    gear = run.value("plant", "gear_ratio")
    if gear and "theta_load_meas" in tr and "theta_motor_meas" in tr:
        return tr["theta_load_meas"] - tr["theta_motor_meas"] / gear, "Δθ from the encoders"
    return tr["delta_theta"], "Δθ true"


def _fig10(axs: Sequence[Any], run: RunData) -> None:
    top, bottom = axs
    tr = run.traces
    t = tr["time"]
    w_hat = run.estimate("w_hat")
    k_nom = run.nominal_stiffness()
    notes: list[str] = []
    w = run.w_true()
    if w is not None:
        _plot(top, t, w[0], w[1], "w_true", color="tab:blue", lw=1.0)
    else:
        notes.append("w true: no w_true trace and no plant.backlash.stiffness")
    if w_hat is not None:
        _plot(top, t, w_hat, "ŵ estimate", "w_hat", color="tab:orange", lw=0.9, alpha=0.85)
        k_plant = run.value("plant", "backlash", "stiffness")
        if k_nom is not None and k_plant is not None and k_nom[0] != k_plant:
            notes.append(f"nominal K = {k_nom[0]:g} ≠ plant K = {k_plant:g}: ŵ aims at C − K_nom·Δθ")
    else:
        notes.append(f"ŵ: {NO_ESTIMATE}")
    top.set_ylabel("nonlinear part w [N·m]")
    _finish(top, notes, xlabel=None)

    notes = []
    _plot(bottom, t, tr["torque_transmitted"], "C transmitted (true)", "torque_transmitted", color="tab:blue", lw=1.0)
    if w_hat is None:
        notes.append(f"K·Δθ + ŵ: {NO_ESTIMATE}")
    elif k_nom is None:
        notes.append("K·Δθ + ŵ: no backlash stiffness in scenario.yaml")
    else:
        k, source = k_nom
        dth, dth_label = _measured_delta_theta(run)
        plant_note = "; no nominal recorded, plant's" if source.startswith("plant.") else ""
        _plot(bottom, t, k * dth + w_hat, f"K·Δθ + ŵ ({dth_label}; K = {k:g} N·m/rad, {source}{plant_note})",
              "c_hat", color="tab:orange", lw=0.9, alpha=0.85)
    bottom.set_ylabel("transmitted torque C [N·m]")
    _finish(bottom, notes)


def _fig11_left(ax: Any, run: RunData) -> None:
    tr = run.traces
    t = tr["time"]
    notes: list[str] = []
    j_hat = run.estimate("j_hat")
    if j_hat is not None:
        _plot(ax, t, j_hat, "ĵ estimate", "j_hat", color="tab:orange", lw=1.2)
    else:
        notes.append(f"ĵ: {NO_ESTIMATE}")
    _plot(ax, t, tr["delta_theta"], "Δθ = θ − N·θe", "delta_theta", color="tab:blue", lw=0.8, alpha=0.6)
    _j0_lines(ax, run, notes)
    ax.set_ylabel("dead zone ĵ, play Δθ [rad]")
    _finish(ax, notes)


def _fig11_right(ax: Any, run: RunData) -> None:
    tr = run.traces
    t = tr["time"]
    notes: list[str] = []
    _plot(ax, t, tr["friction_true"], "F applied by the physics (eq. 2)", "friction_true", color="tab:blue", lw=1.0)
    f_hat = run.estimate("friction_hat")
    if f_hat is not None:
        _plot(ax, t, f_hat, f"{_F_HAT} estimate", "friction_hat", color="tab:orange", lw=1.0, alpha=0.85)
    else:
        notes.append(f"{_F_HAT}: {NO_ESTIMATE}")
    ax.set_ylabel("friction torque [N·m]")
    _finish(ax, notes)


def _fig14(axs: Sequence[Any], run: RunData) -> None:
    (ax,) = axs
    tr = run.traces
    w = tr["omega_reducer"]
    notes: list[str] = []
    _plot(ax, w, tr["friction_true"], "F applied by the physics", "friction_true", ls="none", marker=".", ms=1.5,
          color="tab:blue", alpha=0.6)
    f_hat = run.estimate("friction_hat")
    if f_hat is not None:
        _plot(ax, w, f_hat, f"{_F_HAT} estimate", "friction_hat", ls="none", marker=".", ms=1.5, color="tab:orange", alpha=0.6)
    else:
        notes.append(f"{_F_HAT}: {NO_ESTIMATE}")
    fr = run.plant_friction()
    if fr is None:
        notes.append("eq (2) model: no plant.friction in scenario.yaml")
    else:
        for i, (x, y) in enumerate(_friction_model_curve(fr, w)):
            _plot(ax, x, y, "_" if i else f"eq (2) model, plant {_friction_label(fr)}", f"model{i}",
                  color="k", lw=0.8, ls="--")
    ax.axvline(0.0, color="k", lw=0.4)
    ax.set_ylabel("friction torque F [N·m]")
    _finish(ax, notes, xlabel=r"reducer output velocity ω = $N\dot\theta_e$ [rad/s] (where the friction acts)")
    leg = ax.get_legend()
    if leg is not None:
        for h in leg.legend_handles:
            if h is not None and hasattr(h, "set_markersize"):
                h.set_markersize(6)


Panel = Callable[[Sequence[Any], RunData], None]


@dataclass(frozen=True)
class _Paired:
    file: str
    title: str
    panel: Panel
    rows: int = 1
    height: float = 4.8
    height_ratios: tuple[float, ...] | None = None


_PAIRED: tuple[_Paired, ...] = (
    _Paired("fig07_tracking.png", "Fig. 7 - tracking of θd by θ, and the tracking error", _fig7, 2, 6.4, (1.4, 1.0)),
    _Paired("fig08_reducer_io.png", "Fig. 8 - reducer input / output positions, and the play between them", _fig8,
            2, 6.4, (1.4, 1.0)),
    _Paired("fig09_velocity.png", "Fig. 9 - output velocity", _fig9),
    _Paired("fig10_transmitted_torque.png", "Fig. 10 - transmitted torque C = K·Δθ + w of eq (3) and its estimate",
            _fig10, 2, 6.8),
    _Paired("fig14_friction_velocity.png", "Fig. 14 - friction force against the reducer velocity", _fig14),
)


def _label(run: RunData, side: str | None) -> str:
    rms = run.metrics.get("rms_error")
    r = f", rms e = {rms:.3g} rad" if isinstance(rms, (int, float)) and math.isfinite(rms) else ""
    return f"{side + ': ' if side else ''}{run.name}{r}"


def build_figures(runs: Sequence[RunData]) -> dict[str, Any]:
    """The figures of ``runs`` (one column each) as ``{file name: matplotlib Figure}``, in FIGURE_FILES order."""
    import matplotlib

    n = len(runs)
    if n == 0:
        raise ValueError("build_figures: no runs")
    sides: list[str | None] = [None] * n
    if n == 2 and runs[0].name == DEFAULT_KIND:
        sides = ["without compensation", "with compensation"]
    width = 8.0 if n == 1 else 6.5 * n
    figs: dict[str, Any] = {}
    with matplotlib.rc_context(_RC):
        for spec in _PAIRED:
            fig = _new_figure(width, spec.height)
            axes = fig.subplots(spec.rows, n, squeeze=False, sharex="col", sharey="row",
                                gridspec_kw={"height_ratios": spec.height_ratios} if spec.height_ratios else None)
            for j, (run, side) in enumerate(zip(runs, sides)):
                spec.panel(list(axes[:, j]), run)
                axes[0, j].set_title(_label(run, side))
            fig.suptitle(spec.title)
            figs[spec.file] = fig
        run = runs[-1]   # Fig. 11 for the compensated (rightmost) run
        fig = _new_figure(13.0, 4.8)
        a1, a2 = fig.subplots(1, 2)
        _fig11_left(a1, run)
        a1.set_title("left: dead-zone magnitude estimate ĵ")
        _fig11_right(a2, run)
        a2.set_title("right: friction force applied and estimated")
        fig.suptitle(f"Fig. 11 - {_label(run, None)}")
        figs["fig11_deadzone_friction.png"] = fig
        for fig in figs.values():
            _keep_legends_off_data(fig)
    return {f: figs[f] for f in FIGURE_FILES}


def make_figures(run_or_compare_dir: Path | str, columns: str = "pair") -> dict[str, Any]:
    """:func:`build_figures` of :func:`load_runs` (the Figure objects, not written)."""
    return build_figures(load_runs(run_or_compare_dir, columns))


def write_figures(run_or_compare_dir: Path | str, columns: str = "pair") -> list[Path]:
    """Write the figures of a run or compare directory into ``DIR/figures/``; return their paths.

    ``columns``: ``"pair"`` (compare: ``pd`` beside the best other variant) or ``"all"`` (compare:
    one column per variant). Raises :class:`~actuator_bench.errors.InputFileError` when DIR is
    missing, is neither a run nor a compare, or a file in it is corrupt or lacks a needed trace.
    """
    d = Path(run_or_compare_dir)
    figs = make_figures(d, columns)
    out = d / "figures"
    out.mkdir(parents=True, exist_ok=True)
    return [_save(fig, out / name) for name, fig in figs.items()]
