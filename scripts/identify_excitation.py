"""The table of docs/identification.md's "A play wider than the experiment expects": plays of 1.7x to 100x
the nominal on a plant off the nominal by 10-40 % in every value the experiment measures.

For each play, ``identify`` (the bench's experiment on the ``paper_experiment`` sensors) and what it reports:
the experiments run (growth of the excitation, whether both flanks were seen), j0 [rad] and K [N*m/rad] with
their 95 % intervals and whether they are determined. ``tests/test_identify.py`` asserts on the same plants.

    python scripts/identify_excitation.py
"""

from __future__ import annotations

from actuator_bench.config.scenario import load_scenario
from actuator_bench.studies.identify import identify

#: a plant off the nominal by 10-40 % in every value the experiment measures (the nominal stays as written)
OFF_NOMINAL = ["plant.friction.coulomb=10.4", "plant.friction.stiction=1.2", "plant.friction.viscous=19.2",
               "plant.friction.stribeck=7", "plant.load_inertia=14.5", "plant.reducer_inertia=0.011",
               "plant.backlash.stiffness=7500"]

#: (the table's label, the overrides beside OFF_NOMINAL)
CASES = [("0.017 rad (1.7x nominal)", ["plant.backlash.half_width=0.017"]),
         ("0.03 rad (3x)", ["plant.backlash.half_width=0.03"]),
         ("0.4 rad (40x)", ["plant.backlash.half_width=0.4"]),
         ("1 rad, motors 0.3 N*m", ["plant.backlash.half_width=1.0", "plant.motors.torque_limit=0.3"])]


def main() -> None:
    for label, ov in CASES:
        ident, _ = identify(load_scenario("paper_experiment", [*OFF_NOMINAL, *ov], kinds=("identification",)))
        ex = [(e["growth"], e["both_flanks_seen"]) for e in ident.diagnostics["excitation"]["experiments"]]
        j, k = ident.half_width, ident.stiffness
        print(f"{label}: experiments (growth, both flanks seen) {ex} | j0 {j.value:.6f} [{j.ci95[0]:.6f}, "
              f"{j.ci95[1]:.6f}] determined {j.determined} | K {k.value:.0f} [{k.ci95[0]:.0f}, {k.ci95[1]:.0f}] "
              f"determined {k.determined}", flush=True)


if __name__ == "__main__":
    main()
