"""A fair comparison: every tracking kind tuned with the same budget on the nominal model, then scored.

Each built-in kind that tracks the reference and declares tunable keys is tuned by ``actuator-bench tune`` (the
same study, :mod:`actuator_bench.studies.tune`) on the scenario's nominal model with the same budget (``--trials``
trials, ``--seed``); its defaults and its tuned values are then scored on

* the scenario as given (its own plant; for ``paper_simulation`` the plant *is* the nominal model, so this is
  the in-sample score), and
* held-out plants the tuner never saw: ``--n`` draws of +-30 % load inertia, +-30 % Coulomb friction and play
  from half to twice the nominal (the same draws for every kind; the controller's nominal model unchanged).

It prints a Markdown table (docs/tune.md holds the one last measured) and writes ``fair.json`` and each kind's
tune outputs into ``--out``.

Usage::

    python scripts/fair_tune.py --scenario paper_simulation --trials 24 --seed 0 --n 16 --out runs/fair_tune
    python scripts/fair_tune.py --score runs/tune_robust/tuned.yaml --n 16     # one scenario on the held-out plants
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from actuator_bench.api import sweep
from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.registry import REGISTRY, compared_kinds
from actuator_bench.studies.tune import plan_tune, run_tune, write_tune

#: the held-out plants: +-30 % inertia and Coulomb level, the play from half to twice the nominal
HELD_OUT = ["plant.load_inertia=uniform(7.54, 14.0)", "plant.friction.coulomb=uniform(5.6, 10.4)",
            "plant.backlash.half_width=uniform(0.005, 0.02)"]


def _held_out(scenario: object, n: int, seed: int, overrides: list[str] | None = None) -> dict[str, object]:
    res = sweep(scenario, random=HELD_OUT, n=n, seed=seed, overrides=overrides or [])  # type: ignore[arg-type]
    rows = [r for r in res.rows if r.get("status") != "interrupted"]
    ok = [r for r in rows if r.get("acceptable") is True]
    rms = [float(r["rms_error"]) for r in ok if r.get("rms_error") is not None and math.isfinite(float(r["rms_error"]))]
    return {"acceptable": len(ok), "draws": len(rows),
            "median_rms_acceptable": float(np.median(rms)) if rms else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper_simulation")
    ap.add_argument("--trials", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", type=int, default=16, help="held-out plant draws per kind and setting")
    ap.add_argument("--kinds", default=None, help="comma-separated kinds (default: every tracking kind with tunables)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="a scenario override for every run (e.g. sim.duration=2 for a quick check)")
    ap.add_argument("--out", default="runs/fair_tune")
    ap.add_argument("--score", default=None, metavar="TUNED_YAML",
                    help="only score this scenario (e.g. a robust tune's tuned.yaml) on the held-out plants, print JSON")
    a = ap.parse_args()
    if a.score is not None:
        print(json.dumps(_held_out(Path(a.score), a.n, 100, a.overrides)))
        return
    out = Path(a.out)
    kinds = a.kinds.split(",") if a.kinds else [k for k in compared_kinds() if REGISTRY[k].tunable]
    table: dict[str, dict[str, object]] = {}
    for kind in kinds:
        t0 = time.perf_counter()
        plan = plan_tune(a.scenario, a.overrides, kind, trials=a.trials, seed=a.seed, on="nominal")
        res = run_tune(plan)
        write_tune(out / kind, res)
        d = res.trials[0]
        row: dict[str, object] = {"defaults": {"rms_error": d.rms_error, "acceptable": d.acceptable},
                                  "best": None if res.best is None else {"params": res.best.params,
                                                                         "rms_error": res.best.rms_error,
                                                                         "number": res.best.number},
                                  "acceptable_trials": sum(1 for t in res.trials if t.acceptable),
                                  "tuned_on_scenario": res.tuned}
        base = load_scenario(a.scenario, [*a.overrides, f"controller.kind={kind}"], (kind,))
        row["held_out_defaults"] = _held_out(base, a.n, 100)
        row["held_out_tuned"] = _held_out(out / kind / "tuned.yaml", a.n, 100) if res.best is not None else None
        row["wall_time_s"] = time.perf_counter() - t0
        table[kind] = row
        (out / "fair.json").write_text(json.dumps(table, indent=2) + "\n")
        print(f"{kind}: done in {row['wall_time_s']:.0f} s", flush=True)
    print("\n| kind | defaults rms [mrad] | tuned rms [mrad] | tuned values | held-out acceptable: defaults / tuned "
          "| held-out median rms [mrad]: defaults / tuned |")
    print("|---|---|---|---|---|---|")
    for kind, row in table.items():
        d = row["defaults"]
        b = row["best"]
        ho_d, ho_t = row["held_out_defaults"], row["held_out_tuned"]

        def mrad(x: object) -> str:
            return "-" if x is None else f"{1e3 * float(x):.3g}"   # type: ignore[arg-type]
        dflt = mrad(d["rms_error"]) + ("" if d["acceptable"] else " (unacceptable)")   # type: ignore[index]
        tuned = "none acceptable" if b is None else mrad(b["rms_error"])   # type: ignore[index]
        vals = "-" if b is None else ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                                               for k, v in b["params"].items())   # type: ignore[index]
        acc = f"{ho_d['acceptable']}/{ho_d['draws']} / " + ("-" if ho_t is None else f"{ho_t['acceptable']}/{ho_t['draws']}")   # type: ignore[index]
        med = f"{mrad(ho_d['median_rms_acceptable'])} / " + ("-" if ho_t is None else mrad(ho_t['median_rms_acceptable']))   # type: ignore[index]
        print(f"| `{kind}` | {dflt} | {tuned} | {vals} | {acc} | {med} |")


if __name__ == "__main__":
    main()
