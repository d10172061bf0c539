"""The paper's figures 7-11 and 14 regenerated from a run (or a compare) as PNG, with matplotlib (Agg).

:func:`write_figures` reads a run directory (``scenario.yaml``, ``traces.npz``, ``metrics.json``)
or a compare directory (``compare.json`` and one run directory per variant, ``DIR/NAME/``) and
writes ``DIR/figures/``:

=============================  ==================================================================
``fig07_tracking.png``         θd and θ against time (Fig. 7)
``fig08_reducer_io.png``       reducer input N·θe (solid) and output θ (dotted) (Fig. 8)
``fig09_velocity.png``         load velocity from the encoder, true, and reference (Fig. 9)
``fig10_transmitted_torque``   transmitted torque C (and ŵ) against time (Fig. 10)
``fig11_deadzone_friction``    left: ĵ against time; right: true and estimated friction (Fig. 11)
``fig14_friction_velocity``    friction force against velocity (Fig. 14)
=============================  ==================================================================

For a compare, figures 7-10 and 14 put the pair side by side as the paper does: left the
uncompensated ``pd`` run, right the best other variant by ``rms_error`` (a compare without ``pd``:
its two best variants); ``columns="all"`` gives each variant its own column instead. Fig. 11 is
drawn for the compensated (rightmost) variant. Traces a run does not have are left out of the plot
(and said so in the panel) rather than failing.

Example
-------
>>> import tempfile, pathlib
>>> from actuator_bench.scenario import load_scenario
>>> from actuator_bench.runner import run_scenario, write_run
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> write_run(run_scenario(load_scenario("paper_simulation", ["sim.duration=0.5"])), d)
>>> [p.name for p in write_figures(d)][:2]
['fig07_tracking.png', 'fig08_reducer_io.png']
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

FIGURE_FILES: tuple[str, ...] = (
    "fig07_tracking.png", "fig08_reducer_io.png", "fig09_velocity.png",
    "fig10_transmitted_torque.png", "fig11_deadzone_friction.png", "fig14_friction_velocity.png",
)


@dataclass
class _Run:
    name: str
    traces: Mapping[str, np.ndarray]
    metrics: Mapping[str, Any]
    half_width: float | None


def _load_run(d: Path, name: str | None = None) -> _Run:
    with np.load(d / "traces.npz") as z:
        traces = {k: np.asarray(z[k]) for k in z.files}
    metrics: dict[str, Any] = {}
    if (d / "metrics.json").is_file():
        metrics = json.loads((d / "metrics.json").read_text())
    half_width = None
    if (d / "scenario.yaml").is_file():
        try:
            from ..scenario import yaml_load
            raw = yaml_load((d / "scenario.yaml").read_text()) or {}
            half_width = float(raw["plant"]["backlash"]["half_width"])
            name = name or str(raw.get("controller", {}).get("kind", "")) or None
        except Exception:  # noqa: BLE001 - the figures do not need it
            pass
    return _Run(name or d.name, traces, metrics, half_width)


def select_pair(variants: Mapping[str, Mapping[str, Any]], baseline: str = "pd") -> list[str]:
    """The columns of a compare figure: [baseline, best compensated variant] (one name if alone).

    "With compensation" in the paper means its observers, so the best variant named ``paper*``
    (by rms_error) is preferred; without one, the best other variant.

    >>> select_pair({"pd": {"rms_error": 0.1}, "paper": {"rms_error": 0.05}, "coulomb_ff": {"rms_error": 0.02}})
    ['pd', 'paper']
    >>> select_pair({"pd": {"rms_error": 0.1}, "coulomb_ff": {"rms_error": 0.02}, "pid": {"rms_error": 0.01}})
    ['pd', 'pid']
    """
    def rms(n: str) -> float:
        v = variants[n].get("rms_error")
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else math.inf

    names = list(variants)
    if not names:
        return []
    if baseline in variants:
        others = sorted((n for n in names if n != baseline), key=rms)
        paper = [n for n in others if n.startswith("paper")]
        return [baseline] + (paper[:1] or others[:1])
    ranked = sorted(names, key=rms)
    return ranked[:2]


# --------------------------------------------------------------------------------------------------
# panels: each draws one run on one axes


def _missing(ax: Any, names: Sequence[str]) -> None:
    ax.text(0.5, 0.5, "not recorded: " + ", ".join(names), transform=ax.transAxes, ha="center", va="center",
            fontsize=9, color="0.4")


def _lines(ax: Any, run: _Run, series: Sequence[tuple[str, str, dict[str, Any]]], *, nonzero: bool = False) -> None:
    tr = run.traces
    t = tr.get("time")
    absent = []
    for key, label, style in series:
        y = tr.get(key)
        if y is None or t is None or y.size == 0:
            absent.append(key)
            continue
        if nonzero and not np.any(y):
            continue
        ax.plot(t, y, label=label, **style)
    if absent and len(absent) == len(series):
        _missing(ax, absent)
    ax.set_xlabel("time t [s]")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8)


def _fig7(ax: Any, run: _Run) -> None:
    _lines(ax, run, [("theta_ref", "θd reference", dict(color="k", lw=1.0, ls="--")),
                     ("theta_load", "θ output (load)", dict(color="tab:blue", lw=1.2))])
    ax.set_ylabel("position [rad]")


def _fig8(ax: Any, run: _Run) -> None:
    _lines(ax, run, [("theta_reducer", "input N·θe (reducer output gear)", dict(color="tab:orange", lw=1.2)),
                     ("theta_load", "output θ (load)", dict(color="tab:blue", lw=1.2, ls=":"))])
    ax.set_ylabel("position [rad]")


def _fig9(ax: Any, run: _Run) -> None:
    _lines(ax, run, [("omega_load_est", "θ̇ from the encoder", dict(color="tab:green", lw=0.8)),
                     ("omega_load", "θ̇ true", dict(color="tab:blue", lw=1.0)),
                     ("omega_ref", "θ̇d reference", dict(color="k", lw=1.0, ls="--"))])
    ax.set_ylabel("velocity [rad/s]")


def _fig10(ax: Any, run: _Run) -> None:
    _lines(ax, run, [("torque_transmitted", "C transmitted (true)", dict(color="tab:blue", lw=1.0)),
                     ("w_hat", "ŵ estimate", dict(color="tab:orange", lw=1.0, alpha=0.8))], nonzero=True)
    ax.set_ylabel("transmitted torque [N·m]")


def _fig11_left(ax: Any, run: _Run) -> None:
    _lines(ax, run, [("j_hat", "ĵ estimate", dict(color="tab:orange", lw=1.2)),
                     ("delta_theta", "δθ = θ − N·θe", dict(color="tab:blue", lw=0.8, alpha=0.6))])
    if run.half_width is not None:
        ax.axhline(run.half_width, color="k", ls="--", lw=0.8, label="j0 (true)")
        ax.axhline(-run.half_width, color="k", ls="--", lw=0.8)
        ax.legend(loc="best", fontsize=8)
    ax.set_ylabel("dead zone [rad]")


def _fig11_right(ax: Any, run: _Run) -> None:
    _lines(ax, run, [("friction_true", "F reference (eq. 2, applied)", dict(color="tab:blue", lw=1.0)),
                     ("friction_hat", "F̂ estimate", dict(color="tab:orange", lw=1.0, alpha=0.85))])
    ax.set_ylabel("friction torque [N·m]")


def _fig14(ax: Any, run: _Run) -> None:
    tr = run.traces
    w = tr.get("omega_load")
    drawn = False
    for key, label, color in (("friction_true", "F (applied)", "tab:blue"), ("friction_hat", "F̂ (estimated)", "tab:orange")):
        f = tr.get(key)
        if w is None or f is None or (key == "friction_hat" and not np.any(f)):
            continue
        ax.plot(w, f, ".", ms=1.5, color=color, label=label, alpha=0.6)
        drawn = True
    if not drawn:
        _missing(ax, ["omega_load", "friction_true"])
    ax.set_xlabel("load velocity θ̇ [rad/s]")
    ax.set_ylabel("friction torque [N·m]")
    ax.grid(True, alpha=0.3)
    if drawn:
        ax.legend(loc="best", fontsize=8, markerscale=6)


Panel = Callable[[Any, _Run], None]

_PAIRED: tuple[tuple[str, str, Panel], ...] = (
    ("fig07_tracking.png", "Fig. 7 - tracking of θd by θ", _fig7),
    ("fig08_reducer_io.png", "Fig. 8 - reducer input / output positions", _fig8),
    ("fig09_velocity.png", "Fig. 9 - output velocity", _fig9),
    ("fig10_transmitted_torque.png", "Fig. 10 - transmitted torque", _fig10),
    ("fig14_friction_velocity.png", "Fig. 14 - friction force against velocity", _fig14),
)


def _label(run: _Run, side: str | None) -> str:
    rms = run.metrics.get("rms_error")
    r = f", rms e = {rms:.3g} rad" if isinstance(rms, (int, float)) and math.isfinite(rms) else ""
    return f"{side + ': ' if side else ''}{run.name}{r}"


def _draw(runs: Sequence[_Run], out_dir: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    n = len(runs)
    sides: list[str | None] = [None] if n == 1 else (["without compensation", "with compensation"] if n == 2 else [None] * n)
    if n == 2 and runs[0].name != "pd":
        sides = [None, None]
    width = 8.0 if n == 1 else 6.5 * n
    written: list[Path] = []
    with plt.rc_context({"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9}):
        for fname, title, panel in _PAIRED:
            fig, axes = plt.subplots(1, n, figsize=(width, 4.8), squeeze=False, sharey=True)
            for ax, run, side in zip(axes[0], runs, sides):
                panel(ax, run)
                ax.set_title(_label(run, side), fontsize=9)
            fig.suptitle(title)
            fig.tight_layout()
            path = out_dir / fname
            fig.savefig(path)
            plt.close(fig)
            written.append(path)
        # Fig. 11 for the compensated run (right column of a pair; the run itself otherwise)
        run = runs[-1]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(13.0, 4.8))
        _fig11_left(a1, run)
        a1.set_title("left: dead-zone magnitude estimate ĵ", fontsize=9)
        _fig11_right(a2, run)
        a2.set_title("right: reference and estimated friction force", fontsize=9)
        fig.suptitle(f"Fig. 11 - {_label(run, None)}")
        fig.tight_layout()
        path = out_dir / "fig11_deadzone_friction.png"
        fig.savefig(path)
        plt.close(fig)
        written.insert(4, path)
    return written


def write_figures(run_or_compare_dir: Path | str, columns: str = "pair") -> list[Path]:
    """Write the figures of a run or compare directory into ``DIR/figures/``; return their paths.

    ``columns``: ``"pair"`` (compare: ``pd`` beside the best other variant) or ``"all"`` (compare:
    one column per variant). Raises ``FileNotFoundError`` when DIR is neither a run nor a compare.
    """
    d = Path(run_or_compare_dir)
    if (d / "compare.json").is_file():
        doc = json.loads((d / "compare.json").read_text())
        variants: Mapping[str, Mapping[str, Any]] = doc.get("variants", {})
        available = {n: m for n, m in variants.items() if (d / n / "traces.npz").is_file()}
        if not available:
            raise FileNotFoundError(f"{d}: compare.json names no variant with a DIR/NAME/traces.npz")
        names = list(available) if columns == "all" else select_pair(available)
        runs = [_load_run(d / n, n) for n in names]
        for r in runs:
            r.metrics = {**available[r.name], **r.metrics}
    elif (d / "traces.npz").is_file():
        runs = [_load_run(d)]
    else:
        raise FileNotFoundError(f"{d}: not a run directory (traces.npz) nor a compare directory (compare.json)")
    return _draw(runs, d / "figures")
