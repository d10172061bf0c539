"""Reading a run or a compare directory as the figures need it: :class:`RunData` (traces [SI], metrics, the
``scenario.yaml`` as plain YAML), :func:`load_run`, :func:`load_runs` and the pair of a compare (:func:`select_pair`).

A missing, truncated or corrupt input, or a ``traces.npz`` without the :data:`REQUIRED_COLUMNS`, raises
:class:`~actuator_bench.errors.InputFileError` naming the file and what is wrong.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...control.kinds.eq42 import PAPER_FAMILY
from ...control.laws import nonlinear_transmitted_torque
from ...control.registry import DEFAULT_KIND, REGISTRY
from ...errors import InputFileError

#: traces the figures need; every run writes them (a subset of ``runner.TRACE_COLUMNS``)
REQUIRED_COLUMNS: tuple[str, ...] = (
    "time", "theta_ref", "omega_ref", "theta_load", "omega_load", "theta_reducer", "omega_reducer",
    "delta_theta", "omega_load_est", "error", "friction_true", "torque_transmitted",
)
#: the controllers' estimates: each drawn only when recorded and not identically zero
ESTIMATE_COLUMNS: tuple[str, ...] = ("friction_hat", "mu_hat", "j_hat", "w_hat")
#: traces used when present (``w_true`` is re-derived from C, Δθ and the plant's K otherwise)
OPTIONAL_COLUMNS: tuple[str, ...] = ESTIMATE_COLUMNS + ("w_true", "theta_load_meas", "theta_motor_meas")

_TRACES_EXPECTED = "the traces.npz written by `actuator-bench run`"


def _why(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text[:120]}"


@dataclass
class RunData:
    """One run as the figures read it: traces [SI], metrics, and its ``scenario.yaml`` as plain YAML."""

    name: str
    traces: Mapping[str, np.ndarray]
    metrics: Mapping[str, Any]
    scenario: Mapping[str, Any]

    def value(self, *keys: str) -> float | None:
        """A finite number at ``scenario[keys[0]][keys[1]]...``, or None when absent / not a number."""
        node: Any = self.scenario
        for k in keys:
            if not isinstance(node, Mapping) or k not in node:
                return None
            node = node[k]
        if isinstance(node, bool) or not isinstance(node, (int, float)) or not math.isfinite(node):
            return None
        return float(node)

    @property
    def half_width(self) -> float | None:
        """j0 of the plant [rad]."""
        return self.value("plant", "backlash", "half_width")

    @property
    def settle(self) -> float | None:
        """``metrics.settle`` [s]: the metrics ignore t < settle."""
        return self.value("metrics", "settle")

    def plant_friction(self) -> dict[str, float] | None:
        """The plant's eq (2) values (coulomb, stiction [N*m], viscous [N*m*s/rad], stribeck [s/rad])."""
        f = {k: self.value("plant", "friction", k) for k in ("coulomb", "stiction", "viscous", "stribeck")}
        return None if any(v is None for v in f.values()) else {k: float(v) for k, v in f.items() if v is not None}

    def nominal_stiffness(self) -> tuple[float, str] | None:
        """(K [N*m/rad], the scenario key it came from) the controller assumed; the plant's as a last resort."""
        for keys in (("nominal", "backlash", "stiffness"), ("controller", "observer", "stiffness"),
                     ("plant", "backlash", "stiffness")):
            k = self.value(*keys)
            if k is not None:
                return k, ".".join(keys)
        return None

    def estimate(self, key: str) -> np.ndarray | None:
        """The estimate trace ``key``, or None when not recorded or identically zero (a variant without it)."""
        y = self.traces.get(key)
        return None if y is None or not np.any(y) else y

    def w_true(self) -> tuple[np.ndarray, str] | None:
        """w = C − K·Δθ of eq (3) with the plant's K [N*m]: recorded, else derived."""
        if "w_true" in self.traces:
            return self.traces["w_true"], "w true = C − K·Δθ (plant K)"
        k = self.value("plant", "backlash", "stiffness")
        if k is None:
            return None
        return (nonlinear_transmitted_torque(self.traces["torque_transmitted"], self.traces["delta_theta"], k),
                "w true = C − K·Δθ (plant K, from C and Δθ)")


def _read_traces(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise InputFileError(path, "does not exist" if not path.exists() else "is not a file", _TRACES_EXPECTED)
    try:
        with path.open("rb") as fh:
            head = fh.read(6)
    except OSError as exc:
        raise InputFileError(path, f"cannot be read ({_why(exc)})", _TRACES_EXPECTED) from None
    if not head:
        raise InputFileError(path, "is empty", _TRACES_EXPECTED)
    if head.startswith(b"\x93NUMPY"):
        raise InputFileError(path, "holds a single .npy array, not an .npz archive of named traces", _TRACES_EXPECTED)
    if not head.startswith(b"PK"):
        raise InputFileError(path, "is not an .npz archive (no zip signature): corrupt or another format",
                             _TRACES_EXPECTED)
    try:
        with np.load(path, allow_pickle=False) as z:
            traces = {k: np.asarray(z[k]) for k in z.files}
    except Exception as exc:  # noqa: BLE001 - whatever fails while decoding this file means the file is bad
        raise InputFileError(path, f"is a truncated or corrupt .npz archive ({_why(exc)})", _TRACES_EXPECTED) from None
    missing = [c for c in REQUIRED_COLUMNS if c not in traces]
    if missing:
        raise InputFileError(path, f"has no column{'s' if len(missing) > 1 else ''} {', '.join(missing)}",
                             f"the traces {', '.join(REQUIRED_COLUMNS)} (as `actuator-bench run` writes them)")
    t = traces["time"]
    n = t.shape[0] if t.ndim == 1 else -1
    for c in REQUIRED_COLUMNS + OPTIONAL_COLUMNS:
        v = traces.get(c)
        if v is not None and (v.ndim != 1 or v.shape[0] != n or v.dtype.kind not in "fiu"):
            raise InputFileError(path, f"column {c} has shape {v.shape} and dtype {v.dtype}",
                                 "1-D numeric traces, all as long as time" + (f" ({n} samples)" if n >= 0 else ""))
    if n == 0:
        raise InputFileError(path, "holds no samples", "at least one recorded control period")
    if not (np.isfinite(t).all() and (np.diff(t) > 0).all()):
        raise InputFileError(path, "column time is not finite and increasing (corrupt)",
                             "the sample times [s] of `actuator-bench run`, one per recorded control period")
    return {c: v.astype(float, copy=False) for c, v in traces.items() if c in REQUIRED_COLUMNS + OPTIONAL_COLUMNS}


def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InputFileError(path, "is not UTF-8 text (binary or corrupt)", what) from None
    except json.JSONDecodeError as exc:
        raise InputFileError(path, f"is not valid JSON, truncated or corrupt ({exc.msg}: line {exc.lineno} "
                                   f"column {exc.colno})", what) from None
    except (OSError, RecursionError) as exc:
        raise InputFileError(path, f"cannot be read ({_why(exc)})", what) from None


def _read_scenario_yaml(path: Path) -> dict[str, Any]:
    import yaml

    from ...config.yamlio import yaml_load

    expected = "the scenario.yaml written by `actuator-bench run` (a YAML mapping)"
    try:
        raw = yaml_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InputFileError(path, "is not UTF-8 text (binary or corrupt)", expected) from None
    except OSError as exc:
        raise InputFileError(path, f"cannot be read ({_why(exc)})", expected) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or ""
        raise InputFileError(path, f"is not valid YAML ({type(exc).__name__}{': ' + problem if problem else ''}{where})",
                             expected) from None
    except ValueError as exc:   # a ScenarioError of the loader (e.g. a duplicate key)
        raise InputFileError(path, f"is not a valid scenario YAML ({exc})", expected) from None
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise InputFileError(path, f"holds a {type(raw).__name__}, not a mapping", expected)
    return raw


def load_run(d: Path | str, name: str | None = None) -> RunData:
    """Read a run directory: ``traces.npz`` (required), ``metrics.json`` and ``scenario.yaml`` (optional).

    ``name`` defaults to the scenario's ``controller.kind``, else the directory name. Raises
    :class:`~actuator_bench.errors.InputFileError` for a missing/corrupt file or missing columns.
    """
    d = Path(d)
    traces = _read_traces(d / "traces.npz")
    metrics: dict[str, Any] = {}
    if (d / "metrics.json").is_file():
        m = _read_json(d / "metrics.json", "the metrics.json written by `actuator-bench run` (a JSON object)")
        if not isinstance(m, dict):
            raise InputFileError(d / "metrics.json", f"holds a {type(m).__name__}, not an object",
                                 "the metrics.json written by `actuator-bench run` (a JSON object)")
        metrics = m
    scenario = _read_scenario_yaml(d / "scenario.yaml") if (d / "scenario.yaml").is_file() else {}
    ctrl = scenario.get("controller")
    kind = ctrl.get("kind") if isinstance(ctrl, Mapping) else None
    return RunData(name or (str(kind) if kind else d.name), traces, metrics, scenario)


def _read_compare(path: Path) -> dict[str, Mapping[str, Any]]:
    expected = 'the compare.json written by `actuator-bench compare` ({"scenario": ..., "variants": {NAME: METRICS}})'
    doc = _read_json(path, expected)
    variants = doc.get("variants") if isinstance(doc, dict) else None
    if not isinstance(variants, dict):
        raise InputFileError(path, 'has no "variants" object', expected)
    for name, m in variants.items():
        if not isinstance(m, dict):
            raise InputFileError(path, f"variant {name!r} holds a {type(m).__name__}, not a metrics object", expected)
        if name in ("", ".", "..") or "/" in name or "\\" in name:
            raise InputFileError(path, f"variant name {name!r} is not a directory name", expected)
    return variants


def select_pair(variants: Mapping[str, Mapping[str, Any]], baseline: str = DEFAULT_KIND) -> list[str]:
    """The columns of a compare figure: [baseline, best compensated variant] (one name if alone).

    "With compensation" in the paper means its observers, so the best variant of a kind of the paper's
    family (``eq42``: ``paper``, ``paper_smooth``, ``paper_smooth_w``; by rms_error) is preferred; without
    one, the best other variant. The baseline is the default kind (``pd``). A variant the judge found
    physically unacceptable (``acceptable: false``) or cut short (``status: interrupted``: its metrics
    are those of the part that ran) ranks after every finished acceptable one.

    >>> select_pair({"pd": {"rms_error": 0.1}, "paper": {"rms_error": 0.05}, "coulomb_ff": {"rms_error": 0.02}})
    ['pd', 'paper']
    >>> select_pair({"pd": {"rms_error": 0.1}, "coulomb_ff": {"rms_error": 0.02}, "pid": {"rms_error": 0.01}})
    ['pd', 'pid']
    >>> select_pair({"pd": {"rms_error": 0.1}, "paper_smooth_w": {"rms_error": 0.05, "acceptable": False},
    ...              "paper_smooth": {"rms_error": 0.06, "acceptable": True}})
    ['pd', 'paper_smooth']
    >>> select_pair({"pd": {"rms_error": 0.1}, "paper_smooth": {"rms_error": 0.01, "status": "interrupted"},
    ...              "paper": {"rms_error": 0.05, "status": "ok"}})
    ['pd', 'paper']
    """
    def rms(n: str) -> tuple[bool, float]:
        v = variants[n].get("rms_error")
        bad = variants[n].get("acceptable") is False or variants[n].get("status") == "interrupted"
        return bad, (float(v) if isinstance(v, (int, float)) and math.isfinite(v) else math.inf)

    names = list(variants)
    if not names:
        return []
    if baseline in variants:
        others = sorted((n for n in names if n != baseline), key=rms)
        paper = [n for n in others if n in REGISTRY and REGISTRY[n].family == PAPER_FAMILY]
        return [baseline] + (paper[:1] or others[:1])
    ranked = sorted(names, key=rms)
    return ranked[:2]


def load_runs(run_or_compare_dir: Path | str, columns: str = "pair") -> list[RunData]:
    """The runs the figures of DIR show (see :func:`write_figures`); raises :class:`InputFileError`."""
    if columns not in ("pair", "all"):
        raise ValueError(f"columns: expected 'pair' or 'all', got {columns!r}")
    d = Path(run_or_compare_dir)
    expected = "a run directory (traces.npz) or a compare directory (compare.json)"
    if not d.exists():
        raise InputFileError(d, "does not exist", expected)
    if not d.is_dir():
        raise InputFileError(d, "is not a directory", expected)
    if (d / "compare.json").exists():
        variants = _read_compare(d / "compare.json")
        available = {n: m for n, m in variants.items() if (d / n / "traces.npz").exists()}
        if not available:
            raise InputFileError(d / "compare.json", f"names {len(variants)} variant(s) but none has DIR/NAME/traces.npz",
                                 "one run directory per variant beside compare.json")
        names = list(available) if columns == "all" else select_pair(available)
        runs = [load_run(d / n, n) for n in names]
        for r in runs:
            r.metrics = {**available[r.name], **r.metrics}
        return runs
    if (d / "traces.npz").exists():
        return [load_run(d)]
    raise InputFileError(d, "holds neither traces.npz nor compare.json", expected)

