"""The numbers of docs/emps.md: the replay of the EMPS recording on the bench and what changes it.

    python scripts/emps_replay.py --out runs/emps_replay

(about 2 minutes of CPU). It writes, under ``--out``: ``symmetric/`` (``actuator-bench replay emps --data
data/emps/DATA_EMPS.mat``), ``identified_asymmetric/`` and ``asymmetric/`` (identify --data --friction
asymmetric, then replay --nominal its identified.json), and prints

* the four errors of each replay, of the delay-0 loop, at three physics steps;
* the same loop simulated outside MuJoCo: exactly with the bench's sticking (Karnopp: the axis holds
  while |f - offset| <= Fc; :mod:`actuator_bench.studies.synthetic`), and with a sign(q') friction
  integrated by semi-implicit Euler (no sticking: the velocity chatters around 0 at the reversals);
  the errors over the whole recording and within 50 ms of each stop of the measured velocity
  (reversals included), and the time each model spends at rest there;
* ``identify --data`` (both estimators) on the emps scenario's own simulated recording.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy import io as sio

from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.kinds.emps import EMPS, EMPSGains
from actuator_bench.control.sensors import Measurement
from actuator_bench.runs.runner import run_scenario
from actuator_bench.studies.idim import identify_from_recording
from actuator_bench.studies.recording import load_recording
from actuator_bench.studies.replay import measured_motion, relative_error_percent, replay, write_recording
from actuator_bench.studies.synthetic import simulate_axis

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "emps" / "DATA_EMPS.mat"
TRUTH = {"inertia": 95.1089, "viscous": 203.5034, "coulomb": 20.3935, "offset": -3.1648}
GAIN = 35.15065188


def row(name: str, e: dict[str, float], extra: str = "") -> str:
    return (f"| {name} | {e['position']:.4g} | {e['velocity']:.4g} | {e['acceleration']:.4g} | {e['force']:.4g} |"
            + (f" {extra} |" if extra else ""))


def sign_model(qg: np.ndarray, substeps: int, delay: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The loop with F = Fv*q' + Fc*sign(q') (no sticking), semi-implicit Euler with ``substeps`` per ms."""
    M, Fv, Fc, off = TRUTH["inertia"], TRUTH["viscous"], TRUTH["coulomb"], TRUTH["offset"]
    law = EMPS(EMPSGains(kp=160.18, kv=243.45, drive_gain=GAIN, delay=delay), 1e-3, 1.0)
    m = Measurement()
    q = v = 0.0
    h = 1e-3 / substeps
    Q, V, NU = (np.empty(qg.size) for _ in range(3))
    for k in range(qg.size):
        Q[k], V[k] = q, v
        m.theta_motor, m.theta_ref = round(q / 5e-8) * 5e-8, float(qg[k])
        f = law.update(m)
        NU[k] = law.nu
        for _ in range(substeps):
            v += h * (f - Fv * v - Fc * np.sign(v) - off) / M
            q += h * v
    return Q, V, NU


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/emps_replay")
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    d = sio.loadmat(str(DATA))
    qm, qg, vir = (d[k].ravel() for k in ("qm", "qg", "vir"))
    rec = load_recording(DATA)
    v_meas, a_meas = measured_motion(rec)

    print("## replay on the bench (relative error [%]: position, velocity, acceleration, force)\n")
    print("| replay | position | velocity | acceleration | force | force applied in the period |")
    print("|---|---|---|---|---|---|")
    sym = replay("emps", DATA, out / "symmetric")
    print(row("`replay emps` (IDIM-LS model, delay 1, 0.5 ms steps)", sym["relative_error_percent"],
              f"{sym['force_applied_percent']:.4g}"))
    cmd = [sys.executable, "-m", "actuator_bench", "identify", "--data", str(DATA), "--out",
           str(out / "identified_asymmetric"), "--friction", "asymmetric", "-q"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    asym = replay("emps", DATA, out / "asymmetric", nominal=str(out / "identified_asymmetric" / "identified.json"))
    print(row("`--nominal` the asymmetric identified.json", asym["relative_error_percent"],
              f"{asym['force_applied_percent']:.4g}"))
    for label, sets in (("delay 0 (`--set controller.emps.delay=0`)", ["controller.emps.delay=0"]),
                        ("sim.timestep 1 ms", ["sim.timestep=0.001"]), ("sim.timestep 0.1 ms", ["sim.timestep=0.0001"])):
        r = replay("emps", DATA, out / "variant", overrides=sets)
        print(row(label, r["relative_error_percent"], f"{r['force_applied_percent']:.4g}"))
    print(row("published forward simulation", {"position": 0.013752, "velocity": 0.22911, "acceleration": 8.6036,
                                               "force": 5.848}, "-"))

    print("\n## the loop outside MuJoCo: the bench's sticking against sign(q')\n")
    # the stops and reversals: each run of samples where the measured (IDIM-LS) velocity is below 2 mm/s,
    # centred on its smallest |v|; windows of +-50 ms around them
    slow = np.abs(v_meas) < 2e-3
    edges = np.flatnonzero(np.diff(np.concatenate([[0], slow.astype(int), [0]])))
    centres = [int(a0 + np.argmin(np.abs(v_meas[a0:b0]))) for a0, b0 in zip(edges[::2], edges[1::2])]
    centres = [c for c in centres if c > 100]      # not the start
    sign_changes = sum(1 for c in centres if np.sign(v_meas[max(c - 60, 0)]) != np.sign(v_meas[min(c + 60, qm.size - 1)]))
    near = np.zeros(qm.size, dtype=bool)
    for k in centres:
        near[max(0, k - 50):k + 50] = True
    bench = np.loadtxt(out / "symmetric" / "traces.csv", delimiter=",", skiprows=1)
    header = (out / "symmetric" / "traces.csv").read_text().splitlines()[0].split(",")
    col = {h: bench[:, i] for i, h in enumerate(header)}
    print(f"{len(centres)} stops of the measured velocity (below 2 mm/s; {sign_changes} of them reversals); "
          f"{int(near.sum())} samples within 50 ms of one\n")
    print("| model | position [%] | force [%] | force within 50 ms of a stop [%] | at rest (\\|q'\\| < 1e-6 m/s) [ms per stop] |")
    print("|---|---|---|---|---|")
    f_meas = GAIN * vir

    def line(name: str, q: np.ndarray, v: np.ndarray, nu: np.ndarray) -> None:
        e_f = relative_error_percent(f_meas, GAIN * nu)
        e_near = relative_error_percent(f_meas[near], GAIN * nu[near])
        rest = float(np.sum(np.abs(v[near]) < 1e-6)) / len(centres)
        print(f"| {name} | {relative_error_percent(qm, q):.4g} | {e_f:.4g} | {e_near:.4g} | {rest:.3g} |")

    line("bench replay (MuJoCo frictionloss, 0.5 ms)", col["position_simulated"], col["velocity_simulated"],
         col["force_simulated"] / GAIN)
    ex = simulate_axis(qg, 1e-3, inertia=TRUTH["inertia"], viscous=TRUTH["viscous"], coulomb=TRUTH["coulomb"],
                       offset=TRUTH["offset"], kp=160.18, kv=243.45, gain=GAIN, delay=1, quantum=5e-8)
    line("exact, sticking (Karnopp)", ex["position_true"], ex["velocity_true"], ex["command"])
    for sub in (1, 10):
        q, v, nu = sign_model(qg, sub, 1)
        line(f"sign(q'), semi-implicit Euler {1.0 / sub:g} ms", q, v, nu)

    print("\n## identify --data on the emps scenario's own recording\n")
    res = run_scenario(load_scenario("emps"))
    write_recording(res, out / "emps_simulated.npz")
    print("| estimator | M [kg] | Fv [N*s/m] | Fc [N] | offset [N] |")
    print("|---|---|---|---|---|")
    print("| truth (the scenario) | " + " | ".join(f"{v:g}" for v in TRUTH.values()) + " |")
    for est in ("idim_ls", "idim_lag"):
        doc = identify_from_recording(out / "emps_simulated.npz", "symmetric", out / f"identified_simulated_{est}", est)
        cells = []
        for k, v in TRUTH.items():
            lo, hi = doc[k]["ci95"]
            inside = "inside" if lo <= v <= hi else "**outside**"
            cells.append(f"{doc[k]['value']:.4f} ({100 * (doc[k]['value'] / v - 1):+.2f} %) [{lo:.4f}, {hi:.4f}] {inside}")
        print(f"| `{est}` | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
