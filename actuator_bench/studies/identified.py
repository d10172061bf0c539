"""The result of ``actuator-bench identify`` and its documents: :class:`Estimate` (one parameter, its 95 %
interval and whether the data determine it), :class:`Identified` (every estimate, ``identified.json``),
``nominal.yaml`` and the summary lines. The estimator is :mod:`actuator_bench.studies.identify`. SI units,
torques and inertias on the output shaft.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import stats

from ..config.scenario import Scenario
from ..outputs.files import atomic_write_text

#: a parameter is "determined" only if its 95 % interval is narrower than +-this fraction of its value [-]
MAX_RELATIVE_HALF_WIDTH = 0.5


@dataclass
class Estimate:
    """One identified parameter: value, 95 % interval and whether the data determine it (SI)."""

    value: float
    ci95: tuple[float, float]
    determined: bool = True
    reason: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def half_width(self) -> float:
        """Half the interval's width."""
        return 0.5 * (self.ci95[1] - self.ci95[0])

    def check(self, what: str) -> Estimate:
        """Mark the estimate undetermined (with the reason) when its interval is not finite or too wide."""
        if not self.determined:
            return self
        if not (math.isfinite(self.value) and all(math.isfinite(c) for c in self.ci95)):
            self.determined, self.reason = False, f"{what}: the data give no finite interval"
        elif self.half_width > MAX_RELATIVE_HALF_WIDTH * abs(self.value):
            self.determined = False
            self.reason = (f"{what}: 95 % interval +-{self.half_width:.3g} is wider than "
                           f"{MAX_RELATIVE_HALF_WIDTH:.0%} of the value {self.value:.4g}")
        return self

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"value": _num(self.value), "ci95": [_num(self.ci95[0]), _num(self.ci95[1])],
                               "determined": self.determined}
        if self.reason:
            out["reason"] = self.reason
        out.update(self.extra)
        return out


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def t_interval(value: float, sd: float, dof: float) -> tuple[float, float]:
    """The 95 % interval value +- t(0.975, dof)*sd, Student's t with ``dof`` degrees of freedom (at least 1)."""
    q = float(stats.t.ppf(0.975, max(dof, 1.0)))
    return value - q * sd, value + q * sd


@dataclass
class Identified:
    """Everything ``identify`` estimated, with the diagnostics the intervals rest on."""

    coulomb: Estimate
    stiction: Estimate
    viscous: Estimate
    stribeck: Estimate
    half_width: Estimate
    stiffness: Estimate
    load_inertia: Estimate
    reducer_side_inertia: Estimate
    reducer_inertia: Estimate
    diagnostics: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """The ``identified.json`` document."""
        return {"friction": {"coulomb": self.coulomb.to_json(), "stiction": self.stiction.to_json(),
                             "viscous": self.viscous.to_json(), "stribeck": self.stribeck.to_json()},
                "backlash": {"half_width": self.half_width.to_json(), "stiffness": self.stiffness.to_json()},
                "load_inertia": self.load_inertia.to_json(),
                # the keys mean what the scenario's keys of the same names mean (plant./nominal.reducer_inertia:
                # the output gear), as in nominal.yaml; the reducer-side total is what the data see
                "reducer_inertia": self.reducer_inertia.to_json(),
                "reducer_side_inertia": self.reducer_side_inertia.to_json(),
                "units": {"coulomb": "N*m", "stiction": "N*m", "viscous": "N*m*s/rad", "stribeck": "s/rad",
                          "half_width": "rad", "stiffness": "N*m/rad", "inertia": "kg*m^2 (output shaft)"},
                "diagnostics": _jsonable(self.diagnostics)}


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return _num(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


# ---------------------------------------------------------------------------------------------------
# outputs


def nominal_section(ident: Identified, sc: Scenario) -> dict[str, Any]:
    """The ``nominal:`` mapping: each determined estimate, the scenario's nominal value for the others."""
    nom = sc.nominal

    def pick(e: Estimate, default: float) -> float:
        return float(e.value) if e.determined else float(default)

    return {"load_inertia": pick(ident.load_inertia, nom.load_inertia),
            "reducer_inertia": pick(ident.reducer_inertia, nom.reducer_inertia),
            "motors": {"rotor_inertia": float(nom.motors.rotor_inertia)},
            "friction": {"coulomb": pick(ident.coulomb, nom.friction.coulomb),
                         "stiction": pick(ident.stiction, nom.friction.stiction),
                         "viscous": pick(ident.viscous, nom.friction.viscous),
                         "stribeck": pick(ident.stribeck, nom.friction.stribeck)},
            "backlash": {"half_width": pick(ident.half_width, nom.backlash.half_width),
                         "stiffness": pick(ident.stiffness, nom.backlash.stiffness)}}


def nominal_yaml(ident: Identified, sc: Scenario) -> str:
    """``nominal.yaml``: a commented ``nominal:`` section (SI) for a scenario file or ``--nominal``."""
    sec = nominal_section(ident, sc)
    kept = [name for name, e in (("load_inertia", ident.load_inertia), ("reducer_inertia", ident.reducer_inertia),
                                 ("friction.coulomb", ident.coulomb), ("friction.stiction", ident.stiction),
                                 ("friction.viscous", ident.viscous), ("friction.stribeck", ident.stribeck),
                                 ("backlash.half_width", ident.half_width), ("backlash.stiffness", ident.stiffness))
            if not e.determined]
    head = [f"# identified by `actuator-bench identify` on {sc.name} (SI units, output shaft)",
            "# reducer_inertia = identified reducer-side inertia - count*rotor_inertia*gear_ratio^2 "
            "(rotor inertia: the scenario's nominal)",
            "# use: copy into a scenario file, or `actuator-bench run|compare|sweep ... --nominal nominal.yaml`"]
    if kept:
        head.append("# not determined by the data, the scenario's nominal kept: " + ", ".join(kept))
    return "\n".join(head) + "\n" + yaml.safe_dump({"nominal": sec}, sort_keys=False, default_flow_style=False)


def write_identified(ident: Identified, sc: Scenario, out: Path) -> tuple[Path, Path]:
    """Write ``nominal.yaml`` and, last, ``identified.json`` into ``out``, each atomically (a temporary file
    renamed: never truncated)."""
    out.mkdir(parents=True, exist_ok=True)
    pj = out / "identified.json"
    py = out / "nominal.yaml"
    atomic_write_text(py, nominal_yaml(ident, sc))
    atomic_write_text(pj, json.dumps(ident.to_json(), indent=2) + "\n")
    return pj, py


def summary_lines(ident: Identified) -> list[str]:
    """One line per parameter: value, interval, or why it is not determined."""
    rows = [("friction.coulomb", ident.coulomb, "N*m"), ("friction.stiction", ident.stiction, "N*m"),
            ("friction.viscous", ident.viscous, "N*m*s/rad"), ("friction.stribeck", ident.stribeck, "s/rad"),
            ("backlash.half_width", ident.half_width, "rad"), ("backlash.stiffness", ident.stiffness, "N*m/rad"),
            ("load_inertia", ident.load_inertia, "kg*m^2"),
            ("reducer-side inertia", ident.reducer_side_inertia, "kg*m^2"),
            ("reducer_inertia (gear)", ident.reducer_inertia, "kg*m^2")]
    out = []
    for name, e, unit in rows:
        ci = f"[{e.ci95[0]:.5g}, {e.ci95[1]:.5g}]"
        tail = "" if e.determined else f"  NOT DETERMINED: {e.reason}"
        out.append(f"{name:<24} {e.value:>12.6g} {unit:<10} 95% {ci}{tail}")
    return out
