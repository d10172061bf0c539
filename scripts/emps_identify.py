"""IDIM-LS and idim_lag on the EMPS recording, and both on simulated EMPS loops of known truth
(docs/identification_emps.md regenerates from this script's output; its tables of the two models on
the recording are also in the identified.json of ``actuator-bench identify --data FILE --out DIR
[--friction asymmetric]``, which this script calls through the same function; the chain variants,
the plateau check and the coverage study are this script's alone).

1. ``data/emps/DATA_EMPS.mat``: both estimators, symmetric and asymmetric friction, through
   :func:`actuator_bench.studies.idim.identify_from_recording` (writes ``identified.json`` and
   ``nominal.yaml`` under ``--out``/symmetric and ``--out``/asymmetric), the published values beside
   them, the two-fold held-out errors, and the plateau-only friction (steady velocity, no
   acceleration) as a check of the model's structure.
2. ``--coverage N``: N simulated recordings of a known axis (M = 95 kg, Fv = 200 N*s/m, Fc = 20 N,
   offset = -3 N) in the EMPS loop driven by the recording's reference, gains and drive gain
   (:mod:`actuator_bench.studies.synthetic`: encoder step 5e-8 m, AR(1) force disturbance of
   1.5 N rms and 0.2 s correlation time, seeds 0..N-1), with a zero-order-hold drive and with a
   one-sample delay: mean error and spread of each estimator, and how often each interval covers
   the truth; also the noise-free loop (the bias alone).

    python scripts/emps_identify.py --out runs/emps_identify [--coverage 30]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from actuator_bench.studies.idim import (
    ESTIMATORS,
    IdimChain,
    central_difference,
    identify,
    identify_from_recording,
    matlab_filtfilt,
)
from actuator_bench.studies.recording import Recording, load_recording
from actuator_bench.studies.synthetic import ar1_disturbance, simulate_axis

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "emps" / "DATA_EMPS.mat"
PUBLISHED = {"symmetric": {"inertia": 95.1089, "viscous": 203.5034, "coulomb": 20.3935, "offset": -3.1648},
             "asymmetric": {"inertia": 95.15, "viscous_positive": 166.7, "coulomb_positive": 20.14,
                            "viscous_negative": 240.4, "coulomb_negative": 20.63}}
TRUTH = {"inertia": 95.0, "viscous": 200.0, "coulomb": 20.0, "offset": -3.0}


def emps(out: Path) -> None:
    for friction in ("symmetric", "asymmetric"):
        doc = identify_from_recording(DATA, friction, out / friction)
        print(f"\n== DATA_EMPS.mat, {friction} friction (written to {out / friction})")
        for est in ESTIMATORS:
            f = doc["estimators"][est][friction]
            cv = doc["diagnostics"]["held_out_relative_force_error_percent"][est][friction]
            print(f"-- {est}: condition number {f['condition_number']:.4g}, relative force error "
                  f"{f['relative_force_error_percent']:.4g} %, alignment {f['lag_samples']:.3f} samples, held-out "
                  f"errors {cv['first_on_second']:.3f} % / {cv['second_on_first']:.3f} %")
            acf = ", ".join(f"{k} {v:.2f}" for k, v in f["residual_autocorrelation"].items())
            print(f"   residual autocorrelation (decimated): {acf}")
            print(f"   {'parameter':<17}{'value':>11}{'published':>11}{'sd_ls %':>9}{'sd_hac %':>9}   ci95 (Newey-West)")
            for name, p in f["parameters"].items():
                pub = PUBLISHED[friction][name]
                print(f"   {name:<17}{p['value']:>11.4f}{pub:>11.4f}{p['sd_ls_percent']:>9.2f}{p['sd_hac_percent']:>9.2f}"
                      f"   [{p['ci95'][0]:.4f}, {p['ci95'][1]:.4f}]")
    variants(load_recording(DATA))
    plateaus(load_recording(DATA))


def variants(rec: Recording) -> None:
    """What makes the published digits come out: the benchmark chain against single changes to it."""
    from scipy import signal

    from actuator_bench.studies import idim

    keep = idim.matlab_filtfilt, idim.decimate, idim.central_difference

    def scipy_padding(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.asarray(signal.filtfilt(b, a, x))   # scipy's default: 3*max(len(a), len(b)) samples

    def scipy_decimate(x: np.ndarray, r: int, chain: IdimChain | None = None) -> np.ndarray:
        return np.asarray(signal.decimate(x, r, ftype="iir", zero_phase=True))

    def first_sample(x: np.ndarray, r: int, chain: IdimChain | None = None) -> np.ndarray:
        b, a = signal.cheby1(8, 0.05, 0.8 / r)   # MATLAB decimate's filter and padding, samples 0, r, 2r, ...
        return np.asarray(keep[0](b, a, x))[::r]

    def drop_after(x: np.ndarray, r: int, chain: IdimChain | None = None) -> np.ndarray:
        return keep[1](x, r, chain)[49:]   # with skip=0: 49 decimated samples dropped instead

    def zero_ends(x: np.ndarray, period: float) -> np.ndarray:
        d = np.gradient(x, period)
        d[0] = d[-1] = 0.0
        return d

    cases: list[tuple[str, dict[str, Any], IdimChain]] = [
             ("the benchmark chain (MATLAB filtfilt padding, MATLAB decimate, 49 dropped before)", {}, IdimChain()),
             ("scipy filtfilt's default padding (15 and 27 samples instead of 12 and 24)",
              {"matlab_filtfilt": scipy_padding}, IdimChain()),
             ("scipy.signal.decimate (its padding, first sample kept)", {"decimate": scipy_decimate}, IdimChain()),
             ("MATLAB decimate's filter, first sample kept instead of the last", {"decimate": first_sample},
              IdimChain()),
             ("central differences 0 at the two ends (instead of one-sided)", {"central_difference": zero_ends},
              IdimChain()),
             ("49 decimated samples dropped after the decimation, instead of 49 before",
              {"decimate": drop_after}, IdimChain(skip=0)),
             ("no samples dropped", {}, IdimChain(skip=0)),
             ("99 samples dropped", {}, IdimChain(skip=99))]
    print("\n== chain variants, symmetric IDIM-LS: M, Fv, Fc, offset; sd_ls %; condition number; relative error %")
    for label, patch, chain in cases:
        try:
            for k, fn in patch.items():
                setattr(idim, k, fn)
            f = identify(rec, "symmetric", "idim_ls", chain)
        finally:
            idim.matlab_filtfilt, idim.decimate, idim.central_difference = keep
        sd = 100 * f.sd_ls / np.abs(f.beta)
        print(f"   {np.round(f.beta, 4)}  {np.round(sd, 2)}  {f.condition_number:.2f}  {f.relative_error_percent:.2f}"
              f"   {label}")


def plateaus(rec: Recording) -> None:
    """Friction from the constant-velocity plateaus alone: mean force against the position's slope."""
    chain = IdimChain()
    from scipy import signal

    b, a = signal.butter(chain.butter_order, chain.butter_hz / (0.5 / rec.sample_period))
    v = central_difference(matlab_filtfilt(b, a, rec.position), rec.sample_period)
    acc = central_difference(v, rec.sample_period)
    quiet = (np.abs(acc) < 0.05 * np.abs(acc).max()) & (np.abs(v) > 0.1 * np.abs(v).max())
    edges = np.flatnonzero(np.diff(np.r_[0, quiet.astype(int), 0]))
    pts = []
    for s, e in zip(edges[::2], edges[1::2]):
        if e - s < round(0.15 / rec.sample_period):
            continue
        m = (e - s) // 5   # the middle 60 % of each plateau
        sl = slice(s + m, e - m)
        pts.append((np.polyfit(rec.time[sl], rec.position[sl], 1)[0], float(np.mean(rec.force[sl]))))
    vel, force = np.array(pts).T
    A = np.column_stack([vel, np.sign(vel), np.ones_like(vel)])
    beta, *_ = np.linalg.lstsq(A, force, rcond=None)
    r = force - A @ beta
    sd = np.sqrt(np.diag(np.linalg.inv(A.T @ A)) * (r @ r) / (vel.size - 3))
    from scipy import stats

    q = stats.t.ppf(0.975, vel.size - 3)
    print(f"\n== plateaus: {vel.size} constant-velocity plateaus (|a| < 5 % of max, |v| > 10 % of max, >= 0.15 s), "
          f"velocities {sorted({round(float(x), 3) for x in vel})} m/s")
    for name, val, s in zip(("viscous", "coulomb", "offset"), beta, sd):
        print(f"   {name:<9} {val:10.4f}  95 % [{val - q * s:.4f}, {val + q * s:.4f}] (Student, plateau scatter)")
    print(f"   rms of the plateau means about the fit {math.sqrt(r @ r / vel.size):.3f} N")


def coverage(n: int) -> None:
    rec = load_recording(DATA)
    assert rec.reference is not None and rec.kp is not None and rec.kv is not None
    names = list(TRUTH)
    truth = np.array([TRUTH[k] for k in names])
    for delay in (0, 1):
        for noisy in (False, True):
            seeds = range(n) if noisy else range(1)
            err: dict[str, list[np.ndarray]] = {e: [] for e in ESTIMATORS}
            cov_hac: dict[str, list[np.ndarray]] = {e: [] for e in ESTIMATORS}
            cov_ls: dict[str, list[np.ndarray]] = {e: [] for e in ESTIMATORS}
            sd_hac: dict[str, list[np.ndarray]] = {e: [] for e in ESTIMATORS}
            lags = []
            for seed in seeds:
                dist = ar1_disturbance(rec.samples, rec.sample_period, 0.2, 1.5, seed) if noisy else None
                sim = simulate_axis(rec.reference, rec.sample_period, inertia=TRUTH["inertia"],
                                    viscous=TRUTH["viscous"], coulomb=TRUTH["coulomb"], offset=TRUTH["offset"],
                                    kp=rec.kp, kv=rec.kv, gain=rec.command_gain, delay=delay, quantum=5e-8,
                                    disturbance=dist)
                syn = Recording(path="synthetic", layout="npz", units="m", time=sim["time"], position=sim["position"],
                                command=sim["command"], command_gain=rec.command_gain)
                for est in ESTIMATORS:
                    f = identify(syn, "symmetric", est)
                    err[est].append(100 * (f.beta - truth) / np.abs(truth))
                    sd_hac[est].append(100 * f.sd_hac / np.abs(truth))
                    cov_hac[est].append(np.array([f.ci95(k)[0] <= TRUTH[k] <= f.ci95(k)[1] for k in names]))
                    cov_ls[est].append(np.array([f.ci95_ls(k)[0] <= TRUTH[k] <= f.ci95_ls(k)[1] for k in names]))
                    if est == "idim_lag":
                        lags.append(f.lag)
            label = (f"{'one-sample delay' if delay else 'zero-order hold'}, "
                     f"{f'AR(1) disturbance, {n} seeds' if noisy else 'no disturbance'}")
            print(f"\n== simulated EMPS loop, {label}; idim_lag's alignment {np.mean(lags):.3f} samples "
                  f"(sd {np.std(lags):.3f}); columns {', '.join(names)}")
            for est in ESTIMATORS:
                E = np.array(err[est])
                print(f"   {est:<9} mean error % {np.round(E.mean(0), 2)}" + (
                    f"  sd of error % {np.round(E.std(0), 2)}  mean Newey-West sd % "
                    f"{np.round(np.mean(sd_hac[est], 0), 2)}  coverage of ci95: Newey-West "
                    f"{np.round(np.mean(cov_hac[est], 0), 2)}, white-residual (benchmark) "
                    f"{np.round(np.mean(cov_ls[est], 0), 2)}" if noisy else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("runs/emps_identify"), help="directory for the written files")
    ap.add_argument("--coverage", type=int, default=0, help="number of simulated recordings per case (0: none)")
    args = ap.parse_args()
    emps(args.out)
    if args.coverage:
        coverage(args.coverage)


if __name__ == "__main__":
    main()
