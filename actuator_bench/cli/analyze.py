"""``actuator-bench analyze SCENARIO``: predict the loop (stability, margins, limit cycles) of the
scenario's controller on the plant and on the nominal two-mass model; text or ``--json``."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..errors import ScenarioError
from . import options
from .common import load
from .exits import EXIT_OK


def register(sub: Any) -> None:
    sp = options.command(sub, "analyze", handle,
                         "predict the loop: stability, margins and limit cycles of the scenario's controller "
                         "on the plant and the nominal two-mass model")
    options.scenario(sp)
    options.json_flag(sp)
    sp.add_argument("--dtheta-dot-range", default=None, metavar="LO,HI",
                    help="|d(delta_theta)/dt| range [rad/s] of the eq (47) error model (paper kinds only; default 0.01,1)")


def handle(args: argparse.Namespace) -> int:
    from ..control.registry import REGISTRY, kind_of
    from ..judge.analysis import analyze, eq47_analysis, jsonable, summary_lines

    sc = load(args)
    if sc.controller.kind not in REGISTRY:
        raise ScenarioError("controller.kind", sc.controller.kind, "a built-in kind for analyze (a plug-in has no "
                            "linear model): " + ", ".join(REGISTRY))
    eq47_kinds = [name for name, k in REGISTRY.items() if k.eq47]
    rng = (0.01, 1.0)
    if args.dtheta_dot_range is not None:
        if not kind_of(sc.controller.kind).eq47:
            raise ScenarioError("--dtheta-dot-range", args.dtheta_dot_range,
                                f"only with controller.kind {', '.join(eq47_kinds)} (the eq (47) error model; "
                                f"this scenario runs {sc.controller.kind})")
        try:
            lo, hi = (float(x) for x in args.dtheta_dot_range.split(","))
        except ValueError:
            raise ScenarioError("--dtheta-dot-range", args.dtheta_dot_range, "LO,HI in rad/s") from None
        if not (0 < lo <= hi) or hi != hi or hi == float("inf"):
            raise ScenarioError("--dtheta-dot-range", args.dtheta_dot_range, "finite 0 < LO <= HI in rad/s")
        rng = (lo, hi)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # python-control's notes on its numerics (the results are checked)
        res = analyze(sc)
        if kind_of(sc.controller.kind).eq47:
            res["eq47"] = eq47_analysis(sc, rng)
    if args.json:
        print(json.dumps(jsonable(res), indent=2))
        return EXIT_OK
    for line in summary_lines(res):
        print(line)
    return EXIT_OK
