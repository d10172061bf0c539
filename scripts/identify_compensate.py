"""The identify -> compensate loop (docs/identification.md): the nominal-model compensators on a plant that is
not a built-in, with the built-in nominal, the identified one, the perfect one (nominal = plant) and
+-30 % wrong ones (every friction and inertia value, the play's half-width and stiffness scaled).

    python scripts/identify_compensate.py [--base paper_experiment] [--kinds coulomb_ff,paper_smooth,...]

Prints a Markdown table: rms_error [rad] and the judge's verdict (ok / the first violation) per kind.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from actuator_bench.config.overrides import nominal_overrides
from actuator_bench.config.scenario import load_scenario
from actuator_bench.runs.compare import compare
from actuator_bench.studies.identified import write_identified
from actuator_bench.studies.identify import identify

PLANT = ["plant.friction.coulomb=6.5", "plant.friction.viscous=11", "plant.load_inertia=13"]
KINDS = "coulomb_ff,paper_smooth,pid_ff,lugre,friedland_park,dob,backlash_inverse"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="paper_experiment")
    ap.add_argument("--kinds", default=KINDS)
    args = ap.parse_args()
    kinds = args.kinds.split(",")
    base = load_scenario(args.base, PLANT, kinds=("identification",))
    ident, _ = identify(base)
    with tempfile.TemporaryDirectory() as tmp:
        _, py = write_identified(ident, base, Path(tmp))
        identified = nominal_overrides(py)
    p = base.plant
    perfect = {"load_inertia": p.load_inertia, "reducer_inertia": p.reducer_inertia,
               "friction.coulomb": p.friction.coulomb, "friction.stiction": p.friction.stiction,
               "friction.viscous": p.friction.viscous, "friction.stribeck": p.friction.stribeck,
               "backlash.half_width": p.backlash.half_width, "backlash.stiffness": p.backlash.stiffness}
    nominals = {"built-in nominal": [], "identified": identified,
                "perfect (= plant)": [f"nominal.{k}={v!r}" for k, v in perfect.items()],
                "+30 %": [f"nominal.{k}={1.3 * v!r}" for k, v in perfect.items()],
                "-30 %": [f"nominal.{k}={0.7 * v!r}" for k, v in perfect.items()]}
    print(f"{args.base} + {' '.join(PLANT)}")
    print("| nominal | " + " | ".join(kinds) + " |")
    print("|---|" + "---|" * len(kinds))
    for label, ov in nominals.items():
        sc = load_scenario(args.base, PLANT + ov, kinds=tuple(kinds))
        res = compare(sc, kinds)
        cells = []
        for k in kinds:
            m = res[k].metrics
            v = m.get("violations") or []
            verdict = "ok" if m.get("acceptable") else ("**" + (v[0].split(":")[0] if v else m.get("status", "?")) + "**")
            cells.append(f"{m['rms_error']:.3g} {verdict}")
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
