"""The stiff-gear table of docs/identification.md: ``identify`` on plants whose contact stiffness K is 5x to
100x the nominal 1e4 N*m/rad, for two plays, with the ideal encoders (``paper_simulation``) and the bench's
quantised, noisy ones (``paper_experiment``); every other plant value the built-in one.

A stiff contact deflects by C/K, down to the encoders' noise: the play j0 [rad] must still come out right and
covered, and K [N*m/rad] either determined and covered or reported not determined (never a tight wrong number).
Per row: the estimate, its error, whether it is determined and whether its 95 % interval covers the truth.

    python scripts/identify_stiffness.py
"""

from __future__ import annotations

import itertools

from actuator_bench.config.scenario import load_scenario
from actuator_bench.studies.identify import identify

BASES = ("paper_simulation", "paper_experiment")
STIFFNESS = (5e4, 3e5, 1e6)    # [N*m/rad]; the scenario's stability bound at the 0.5 ms step is 1.97e6
HALF_WIDTH = (0.005, 0.02)     # [rad]


def main() -> None:
    print("| sensors | K [N*m/rad] | j0 [rad] | j0 identified (error) | covered | K identified [95 %] | determined | covered |")
    print("|---|---:|---:|---|---|---|---|---|")
    for base, K, j0 in itertools.product(BASES, STIFFNESS, HALF_WIDTH):
        sc = load_scenario(base, [f"plant.backlash.stiffness={K}", f"plant.backlash.half_width={j0}"],
                           kinds=("identification",))
        ident, _ = identify(sc)
        j, k = ident.half_width, ident.stiffness
        yes = lambda e, v: "yes" if e.ci95[0] <= v <= e.ci95[1] else "**no**"  # noqa: E731
        print(f"| {base} | {K:.0e} | {j0} | {j.value:.6f} ({100 * (j.value / j0 - 1):+.2f} %) | {yes(j, j0)} | "
              f"{k.value:.3g} [{k.ci95[0]:.3g}, {k.ci95[1]:.3g}] | {'yes' if k.determined else 'no'} | {yes(k, K)} |",
              flush=True)


if __name__ == "__main__":
    main()
