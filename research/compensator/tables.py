"""Render suite.py's JSON results as the markdown tables of NOTES.md.

    python research/compensator/tables.py results/builtin_v0.1.json [--kinds a,b] [--labels a=A,b=B] [--rms]

Prints the score table (geo-mean rms/pd over the acceptable tasks | unacceptable count | which) and the
per-task matrix of rms/pd (x = unacceptable, with the first violation's kind: sat, growth, cycle, chatter,
torque, speed).
"""

from __future__ import annotations

import argparse
import json
import math


def _why(v: list[str]) -> str:
    if not v:
        return ""
    s = v[0]
    for key, tag in (("drive limit", "sat"), ("grows", "growth"), ("limit cycle", "cycle"), ("chatter", "chatter"),
                     ("transmitted torque", "torque"), ("motor speed", "speed"), ("diverged", "diverged"),
                     ("controller failed", "error")):
        if key in s:
            return tag
    return "?"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--kinds", default=None, help="labels to show, in this order (default: all)")
    ap.add_argument("--labels", default="", help="label=>short name,... for the tables")
    ap.add_argument("--rms", action="store_true", help="print rms_error [mrad] instead of rms/pd")
    a = ap.parse_args()
    results: dict = {}
    tasks: list[str] = []
    for f in a.files:
        d = json.load(open(f))
        for k, per in d["results"].items():
            results.setdefault(k, {}).update(per)
        for t in d["tasks"]:
            if t["name"] not in tasks:
                tasks.append(t["name"])
    kinds = [k.strip() for k in a.kinds.split(",")] if a.kinds else list(results)
    short = dict(x.split("=>", 1) for x in a.labels.split(",") if "=>" in x)
    name = lambda k: short.get(k, k)  # noqa: E731
    print("| kind | geo-mean rms/pd (acceptable tasks) | unacceptable | where |")
    print("|---|---|---|---|")
    rows = []
    for k in kinds:
        ok = [results[k][t]["rms_vs_pd"] for t in tasks if results[k][t]["acceptable"]]
        bad = [t for t in tasks if not results[k][t]["acceptable"]]
        gm = math.exp(sum(math.log(x) for x in ok) / len(ok)) if ok else math.nan
        rows.append((len(bad), gm, k, bad))
    for nb, gm, k, bad in sorted(rows, key=lambda r: (r[0], r[1])):
        print(f"| `{name(k)}` | {gm:.3g} | {nb} of {len(tasks)} | {', '.join(bad)} |")
    print()
    print("| task | " + " | ".join(f"`{name(k)}`" for k in kinds) + " |")
    print("|---|" + "---|" * len(kinds))
    for t in tasks:
        cells = []
        for k in kinds:
            r = results[k][t]
            v = r["rms_error"] * 1e3 if a.rms else r["rms_vs_pd"]
            cells.append(f"{v:.3g}" + ("" if r["acceptable"] else f" ✗{_why(r['violations'])}"))
        print(f"| {t} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
