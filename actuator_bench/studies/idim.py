"""A rigid axis's inverse dynamic model identified from a recording (IDIM), as the EMPS benchmark does it.

The model (the recording's units, :data:`~actuator_bench.studies.recording.UNITS`; for a
prismatic axis M [kg], Fv [N*s/m], Fc, offset [N])::

    symmetric:   tau = M*q'' + Fv*q' + Fc*sign(q') + offset
    asymmetric:  tau = M*q'' + Fv+ * q'*[q' > 0] + Fc+ * [q' > 0] + Fv- * q'*[q' < 0] - Fc- * [q' < 0]

with tau = command_gain * command, linear in the parameters. Both estimators run the benchmark's
filter chain (:class:`IdimChain`):

1. the position filtered forward and backward by a 4th-order Butterworth low-pass at 100 Hz
   (:func:`matlab_filtfilt`: MATLAB's ``filtfilt`` edge handling, an odd reflection of
   3*(order) samples);
2. velocity and acceleration by central differences (:func:`central_difference`; one-sided at the
   two ends, as the benchmark's ``diffcent``);
3. the first 49 samples dropped, before the decimation (the filters' start-up; none at the end);
4. every regressor column and the force decimated by r = round(0.8*(fs/2)/40 Hz) = 10 at 1 kHz
   (:func:`decimate`: MATLAB's ``decimate``, a zero-phase 8th-order Chebyshev type I low-pass with
   0.05 dB ripple at 0.8*(fs/2)/r, then one sample in r, aligned on the last sample: the parallel
   filter of IDIM).

``idim_ls`` is then ordinary least squares, exactly the benchmark's: on EMPS's ``DATA_EMPS.mat`` it
gives the published values to their printed digits (the filter-chain details that make it so are in
docs/identification_emps.md). Its standard deviations (``sd_ls``: the residuals' sample standard
deviation times the square root of diag((X'X)^-1)) assume white residuals; the residuals of a real
recording are coloured (model error that varies with position and velocity, slow disturbances),
so every estimate also carries a heteroskedasticity- and autocorrelation-consistent covariance
(Newey-West, Bartlett weights over :attr:`IdimChain.hac_bandwidth_s`), and the 95 % intervals
``ci95`` are from it (normal quantile).

``idim_lag`` is this package's own estimator: the same chain and least squares, with the regressors
evaluated ``lag`` samples after the force sample they explain, ``lag`` (fractional, linear
interpolation) chosen to minimise the decimated residual. A drive that holds the command over the
period (zero-order hold) acts on the motion half a sample after the command's sample, one that
applies it one sample later 1.5 samples after; IDIM-LS assumes 0, which biases Fv (low) and Fc
(high) on a simulated EMPS loop (the measured numbers are in docs/identification_emps.md).

Not determined by a recording of this kind, and reported so (never guessed): the play and the
stiffness between motor and load and the split of M into motor and load inertia (one encoder sees
the whole moving inertia; the estimators here do not use a load encoder when there is one), and
stiction (the model's friction is Coulomb + viscous).

Example
-------
>>> import numpy as np
>>> y = decimate(np.ones(100), 10)   # the Chebyshev filter's gain at 0 Hz, both passes: -0.1 dB
>>> y.size, round(float(y[0]), 6), round(10 ** (-0.1 / 20), 6)
(10, 0.988553, 0.988553)
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import optimize, signal, stats

from ..errors import InputFileError, ScenarioError
from ..outputs.files import IDENTIFY_OUTPUTS, atomic_write_text, clear_outputs
from .recording import Recording, load_recording

#: a ``progress(done, total)`` callback (the CLI's reporter; units of work proportional to wall time)
ProgressFn = Callable[[float, float], None]

FRICTION_MODELS = ("symmetric", "asymmetric")
ESTIMATORS = ("idim_ls", "idim_lag")
#: the parameters of each friction model, in the regressor's column order
PARAMETERS: dict[str, tuple[str, ...]] = {
    "symmetric": ("inertia", "viscous", "coulomb", "offset"),
    "asymmetric": ("inertia", "viscous_positive", "coulomb_positive", "viscous_negative", "coulomb_negative"),
}
#: the UNITS entry each parameter is expressed in
PARAMETER_UNIT = {"inertia": "inertia", "viscous": "viscous", "coulomb": "coulomb", "offset": "offset",
                  "viscous_positive": "viscous", "viscous_negative": "viscous", "coulomb_positive": "coulomb",
                  "coulomb_negative": "coulomb"}
MODEL_TEXT = {"symmetric": "tau = M*q'' + Fv*q' + Fc*sign(q') + offset",
              "asymmetric": "tau = M*q'' + Fv+*q'*[q'>0] + Fc+*[q'>0] + Fv-*q'*[q'<0] - Fc-*[q'<0]"}
#: fewest decimated samples a fit is made from
MIN_DECIMATED = 50
#: fewest decimated samples moving each way (Coulomb friction and offset, or the two sides of the
#: asymmetric model, are not separable without motion both ways)
MIN_EACH_WAY = 10
#: condition number of the decimated regressor above which the recording does not determine the model
MAX_CONDITION = 1e6
#: why the top-level answer is the one it is (identified.json ``answer.why``; followed by how the two
#: estimators compare on the recording at hand)
WHY = {
    "idim_ls": ("the EMPS benchmark's IDIM-LS, reproduced to the published digits on DATA_EMPS.mat: the reference "
                "other results are compared against; idim_lag (estimators.idim_lag) is the better choice when the "
                "drive's timing is unknown or delayed"),
    "idim_lag": ("this package's estimator: IDIM-LS with the force-motion alignment estimated, which removes the bias "
                 "IDIM-LS's zero alignment gives on a simulated EMPS loop (docs/identification_emps.md)"),
}


#: evaluations of idim_lag's bounded search after its grid, about (xatol 1e-3 on a 0.2-sample bracket): the
#: progress's estimate of that part of the work
_REFINE_EVALUATIONS = 15


class _Work:
    """How far an identification is, for a :data:`ProgressFn`: one unit is one regressor column decimated
    over the whole recording (a half counts half); the total is planned up front (:func:`_plan`)."""

    def __init__(self, progress: ProgressFn | None, total: float) -> None:
        self.progress, self.total, self.done = progress, total, 0.0

    def add(self, units: float) -> None:
        self.done = min(self.total, self.done + units)
        if self.progress is not None:
            self.progress(self.done, self.total)


def _columns(friction: str) -> int:
    """Columns decimated for one design (the symmetric model's constant column is decimated once per chain)."""
    return 3 if friction == "symmetric" else 5


def _designs(estimator: str, chain: IdimChain) -> int:
    """Designs one fit builds: idim_ls one; idim_lag its grid and its bounded search (about)."""
    return 1 if estimator == "idim_ls" else _lag_grid(chain).size + _REFINE_EVALUATIONS


def _plan(models: tuple[str, ...], chain: IdimChain, cross_validate: bool) -> float:
    """The units of work of :func:`identification_document` (see :class:`_Work`): the chain (the force and
    the constant column decimated), each estimator's fit of each model, and the held-out fits (two halves
    each, with their own chains and one prediction each)."""
    fits = sum(_designs(e, chain) * _columns(m) for e in ESTIMATORS for m in models)
    held = sum(_designs(e, chain) * _columns(m) + 2 + _columns(m) for e in ESTIMATORS for m in models)
    return 2 + fits + (held if cross_validate else 0)


def _param(default: Any, unit: str, doc: str) -> Any:
    return field(default=default, metadata={"unit": unit, "doc": doc})


@dataclass(frozen=True)
class IdimChain:
    """The filter chain and the interval settings of IDIM (defaults: the EMPS benchmark's chain)."""

    butter_order: int = _param(4, "-", "order of the zero-phase Butterworth low-pass on the position")
    butter_hz: float = _param(100.0, "Hz", "cut-off of that Butterworth")
    skip: int = _param(49, "samples", "dropped at the start, after differentiation and before decimation")
    decimated_bandwidth_hz: float = _param(40.0, "Hz", "the benchmark's freq_decim (2*20 Hz): decimation factor "
                                           "r = round(0.8*(fs/2)/this), 10 at 1 kHz")
    cheby_order: int = _param(8, "-", "order of the decimation's Chebyshev type I low-pass (MATLAB decimate's "
                              "default; lowered as MATLAB does when the filter is numerically inaccurate)")
    cheby_ripple_db: float = _param(0.05, "dB", "pass-band ripple of that Chebyshev filter")
    hac_bandwidth_s: float = _param(1.0, "s", "span of the Newey-West (Bartlett) autocovariance window of the "
                                    "intervals, in time (EMPS's residuals stay correlated for a good part of a "
                                    "second: docs/identification_emps.md)")
    lag_min: float = _param(-1.0, "samples", "lower bound of idim_lag's alignment search")
    lag_max: float = _param(3.0, "samples", "upper bound of idim_lag's alignment search")
    lag_grid: float = _param(0.1, "samples", "step of the alignment search's grid (refined by a bounded search)")

    def to_json(self) -> dict[str, Any]:
        """The chain's settings with their units."""
        return {f.name: {"value": getattr(self, f.name), "unit": f.metadata["unit"]} for f in fields(self)}


# ---------------------------------------------------------------------------------------------------
# the filter chain


def matlab_filtfilt(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Zero-phase filtering as MATLAB's ``filtfilt``: odd reflection of 3*(max(len(a), len(b)) - 1) samples
    at each end and the steady-state initial conditions (scipy's default pads 3 more samples)."""
    return np.asarray(signal.filtfilt(b, a, x, padtype="odd", padlen=3 * (max(len(a), len(b)) - 1)))


def central_difference(x: np.ndarray, period: float) -> np.ndarray:
    """(x[k+1] - x[k-1])/(2*period) inside, first-order one-sided differences at the two ends [unit/s]."""
    return np.gradient(x, period)


def decimation_factor(chain: IdimChain, rate: float) -> int:
    """The benchmark's factor round(0.8*(rate/2)/decimated_bandwidth_hz) (half away from zero, as MATLAB)."""
    return max(1, int(math.floor(0.8 * (rate / 2.0) / chain.decimated_bandwidth_hz + 0.5)))


def _filter_db(b: np.ndarray, a: np.ndarray, w: float) -> float:
    """Magnitude [dB] of b/a at the normalised frequency w (1 = Nyquist)."""
    z = np.exp(-1j * np.pi * w * np.arange(max(len(a), len(b))))
    return float(20.0 * np.log10(abs(np.dot(z[: len(b)], b) / np.dot(z[: len(a)], a))))


def decimate(x: np.ndarray, factor: int, chain: IdimChain | None = None) -> np.ndarray:
    """MATLAB's ``decimate(x, factor)``: zero-phase Chebyshev type I low-pass at 0.8/factor of Nyquist, then
    every ``factor``-th sample, the last one kept (MATLAB starts at factor - (factor*ceil(n/factor) - n)).

    The order (8 by default) is lowered, as MATLAB does, until the filter's magnitude at its edge
    is -ripple within 1e-6 dB. An even order's gain at 0 Hz is -ripple too (-0.1 dB after both
    passes): IDIM decimates every column and the force alike, so that scale leaves the fit unchanged.
    ``scipy.signal.decimate`` differs: its filtfilt pads 3 samples more and it keeps the first sample,
    which does not reproduce the benchmark's digits.
    """
    chain = chain or IdimChain()
    x = np.asarray(x, dtype=float)
    if factor == 1:
        return x.copy()
    edge = 0.8 / factor
    order = chain.cheby_order
    while order > 0:
        b, a = signal.cheby1(order, chain.cheby_ripple_db, edge)
        if np.any(b != 0) and abs(_filter_db(b, a, edge) + chain.cheby_ripple_db) <= 1e-6:
            break
        order -= 1
    if order == 0:
        raise ValueError(f"decimate: no Chebyshev filter is accurate for the factor {factor}")
    y = matlab_filtfilt(b, a, x)
    n = x.size
    start = factor - (factor * (-(-n // factor)) - n)   # MATLAB's nbeg (1-based)
    return y[start - 1::factor]


# ---------------------------------------------------------------------------------------------------
# the regression


@dataclass(frozen=True)
class Design:
    """The decimated regression of one recording: ``X @ beta ~ y`` [force units]."""

    X: np.ndarray
    y: np.ndarray
    names: tuple[str, ...]
    factor: int
    period: float   # of the decimated samples [s]
    lag: float      # the regressors' alignment [samples of the recording]


class _Chain:
    """The filtered motion of a recording, computed once; designs for any alignment from it."""

    def __init__(self, rec: Recording, chain: IdimChain, total_samples: int | None = None) -> None:
        self.rec, self.chain = rec, chain
        self.total_samples = total_samples or rec.samples   # of the whole recording (a half's share of the work)
        rate = 1.0 / rec.sample_period
        if not chain.butter_hz < 0.5 * rate:
            raise InputFileError(rec.path, f"is sampled at {rate:.6g} Hz", f"a sampling rate above twice the chain's "
                                 f"{chain.butter_hz:g} Hz Butterworth cut-off (the EMPS chain is defined at 1 kHz)")
        self.factor = decimation_factor(chain, rate)
        usable = (rec.samples - chain.skip) // self.factor
        if usable < MIN_DECIMATED:
            raise InputFileError(rec.path, f"has {rec.samples} samples, {max(usable, 0)} after the chain's start-up "
                                 f"({chain.skip} samples) and decimation by {self.factor}",
                                 f"a recording of at least {chain.skip + MIN_DECIMATED * self.factor} samples")
        if not np.any(rec.force[chain.skip:]):
            raise InputFileError(rec.path, f"has a force (command_gain*command) of zero at every sample after the "
                                 f"chain's start-up ({chain.skip} samples)", "a recording of a driven axis")
        b, a = signal.butter(chain.butter_order, chain.butter_hz / (0.5 * rate))
        with np.errstate(all="ignore"):   # an overflow is refused below, in one line
            q = matlab_filtfilt(b, a, rec.position)
            self.v = central_difference(q, rec.sample_period)
            self.acc = central_difference(self.v, rec.sample_period)
            self.y = decimate(rec.force[chain.skip:], self.factor, chain)
        for name, x, out in (("position", rec.position, (self.v, self.acc)), ("force", rec.force, (self.y,))):
            if not all(np.all(np.isfinite(o)) for o in out):
                raise InputFileError(rec.path, f"overflows double precision in the filter chain (largest |{name}| "
                                     f"{float(np.max(np.abs(x))):.3g})", "values in SI units of a physical axis")
        self._ones = decimate(np.ones(rec.samples - chain.skip), self.factor, chain)
        self._cache: dict[tuple[str, float], Design] = {}

    def design(self, friction: str, lag: float = 0.0) -> Design:
        key = (friction, float(lag))
        if key in self._cache:
            return self._cache[key]
        s = self.chain.skip
        if lag == 0.0:
            v, acc = self.v, self.acc
        else:
            k = np.arange(self.v.size, dtype=float)
            v, acc = np.interp(k + lag, k, self.v), np.interp(k + lag, k, self.acc)
        if friction == "symmetric":
            cols = [acc, v, np.sign(v)]
        else:
            pos, neg = (v > 0).astype(float), (v < 0).astype(float)
            cols = [acc, v * pos, pos, v * neg, -neg]
        X = np.column_stack([decimate(c[s:], self.factor, self.chain) for c in cols]
                            + ([self._ones] if friction == "symmetric" else []))
        d = Design(X, self.y, PARAMETERS[friction], self.factor, self.factor * self.rec.sample_period, float(lag))
        self._cache[key] = d
        return d


def _ssr(d: Design) -> float:
    beta = np.linalg.lstsq(d.X, d.y, rcond=None)[0]
    r = d.y - d.X @ beta
    return float(r @ r)


def newey_west(X: np.ndarray, residuals: np.ndarray, bandwidth: int) -> np.ndarray:
    """HAC covariance of the least-squares estimate: (X'X)^-1 S (X'X)^-1 * m/(m - p), S the Bartlett-weighted
    sum of the autocovariances of x_t*e_t up to ``bandwidth`` lags (Newey & West 1987).

    >>> rng = np.random.default_rng(0)
    >>> X = np.column_stack([np.ones(4000), rng.standard_normal(4000)])
    >>> e = rng.standard_normal(4000)
    >>> hac, ols = newey_west(X, e, 0), np.linalg.inv(X.T @ X) * (e @ e) / (4000 - 2)
    >>> bool(np.allclose(np.diag(hac), np.diag(ols), rtol=0.1))
    True
    """
    m, p = X.shape
    g = X * residuals[:, None]
    S = g.T @ g
    for lag in range(1, min(bandwidth, m - 1) + 1):
        w = 1.0 - lag / (bandwidth + 1.0)
        G = g[lag:].T @ g[:-lag]
        S += w * (G + G.T)
    B = np.linalg.inv(X.T @ X)
    return np.asarray(B @ S @ B * (m / (m - p)))


@dataclass
class Fit:
    """One estimator's least-squares fit of one friction model (values in the recording's units)."""

    estimator: str
    friction: str
    names: tuple[str, ...]
    beta: np.ndarray
    sd_ls: np.ndarray           # the benchmark's: std(residuals, ddof=1)*sqrt(diag((X'X)^-1))
    cov_hac: np.ndarray         # Newey-West
    condition_number: float     # 2-norm condition number of the decimated regressor
    relative_error_percent: float   # 100*||y - X beta||/||y|| (decimated)
    residual_std: float
    samples: int                # decimated
    lag: float                  # samples of the recording
    hac_lags: int
    period: float               # of the decimated samples [s]
    residuals: np.ndarray       # y - X beta, decimated [force units]
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def sd_hac(self) -> np.ndarray:
        return np.sqrt(np.diag(self.cov_hac))

    def value(self, name: str) -> float:
        return float(self.beta[self.names.index(name)])

    def ci95(self, name: str) -> tuple[float, float]:
        """value -+ 1.96 * the Newey-West standard deviation."""
        i = self.names.index(name)
        z = float(stats.norm.ppf(0.975))
        return float(self.beta[i] - z * self.sd_hac[i]), float(self.beta[i] + z * self.sd_hac[i])

    def ci95_ls(self, name: str) -> tuple[float, float]:
        """value -+ Student's t(m - p) * the benchmark's standard deviation (white residuals assumed)."""
        i = self.names.index(name)
        q = float(stats.t.ppf(0.975, self.samples - len(self.names)))
        return float(self.beta[i] - q * self.sd_ls[i]), float(self.beta[i] + q * self.sd_ls[i])

    def predict(self, d: Design) -> np.ndarray:
        return np.asarray(d.X @ self.beta)

    def residual_autocorrelation(self, lags_s: tuple[float, ...] = (0.01, 0.1, 0.5, 1.0)) -> dict[str, float]:
        """Sample autocorrelation of the decimated residuals at the given lags [s] (keys ``"0.01 s"``, ...)."""
        e = self.residuals - self.residuals.mean()
        out = {}
        for lag_s in lags_s:
            k = int(round(lag_s / self.period))
            if 0 < k < e.size:
                out[f"{lag_s:g} s"] = float(e[:-k] @ e[k:] / (e @ e))
        return out

    def to_json(self, units: dict[str, str]) -> dict[str, Any]:
        params = {}
        for i, n in enumerate(self.names):
            params[n] = {"value": float(self.beta[i]), "ci95": list(self.ci95(n)), "unit": units[PARAMETER_UNIT[n]],
                         "sd_hac": float(self.sd_hac[i]),
                         "sd_hac_percent": _percent(self.sd_hac[i], self.beta[i]),
                         "sd_ls": float(self.sd_ls[i]), "sd_ls_percent": _percent(self.sd_ls[i], self.beta[i]),
                         "ci95_ls": list(self.ci95_ls(n))}
        return {"estimator": self.estimator, "friction": self.friction, "model": MODEL_TEXT[self.friction],
                "parameters": params, "condition_number": self.condition_number,
                "relative_force_error_percent": self.relative_error_percent,
                "residual_std": self.residual_std, "residual_std_unit": units["force"],
                "decimated_samples": self.samples, "lag_samples": self.lag,
                "hac_lags": self.hac_lags, "residual_autocorrelation": self.residual_autocorrelation(), **self.extra}


def _percent(sd: float, value: float) -> float | None:
    return float(100 * sd / abs(value)) if value != 0 else None


def _check_excited(rec: Recording, d: Design) -> None:
    col = 1 if d.names[1] == "viscous" else None
    v = d.X[:, col] if col is not None else d.X[:, 1] + d.X[:, 3]
    up, down = int(np.sum(v > 0)), int(np.sum(v < 0))
    if min(up, down) < MIN_EACH_WAY:
        raise InputFileError(rec.path, f"moves one way only ({up} decimated samples with positive velocity, {down} "
                             "negative)", f"a recording that moves both ways for at least {MIN_EACH_WAY} decimated "
                             "samples each (Coulomb friction and offset are not separable otherwise)")
    cond = float(np.linalg.cond(d.X))
    if not cond < MAX_CONDITION:
        raise InputFileError(rec.path, f"does not excite the model (regressor condition number {cond:.3g})",
                             f"a recording whose regressor's condition number is below {MAX_CONDITION:g} "
                             "(accelerations and velocities of both signs)")


def fit_design(d: Design, estimator: str, friction: str, chain: IdimChain) -> Fit:
    """Least squares on one design, with the benchmark's and the Newey-West standard deviations."""
    beta = np.linalg.lstsq(d.X, d.y, rcond=None)[0]
    r = d.y - d.X @ beta
    m, p = d.X.shape
    sd_ls = np.std(r, ddof=1) * np.sqrt(np.diag(np.linalg.inv(d.X.T @ d.X)))
    lags = max(0, int(round(chain.hac_bandwidth_s / d.period)))
    return Fit(estimator, friction, d.names, beta, sd_ls, newey_west(d.X, r, lags), float(np.linalg.cond(d.X)),
               float(100 * np.linalg.norm(r) / np.linalg.norm(d.y)), float(np.std(r, ddof=1)), m, d.lag, lags,
               d.period, r)


def _lag_grid(c: IdimChain) -> np.ndarray:
    """idim_lag's alignment grid [samples]: lag_min to lag_max by lag_grid."""
    return np.arange(c.lag_min, c.lag_max + 0.5 * c.lag_grid, c.lag_grid)


def _fit(ch: _Chain, estimator: str, friction: str, work: _Work | None = None) -> Fit:
    """One estimator's fit of one model; ``work`` is told of each design built (the rest of the fit's
    planned units when it ends). A fit whose values or deviations are not finite (forces so large that
    their squares overflow) is refused in one line."""
    with np.errstate(all="ignore"):
        f = _fit_unchecked(ch, estimator, friction, work)
        finite = all(np.all(np.isfinite(x)) for x in (f.beta, f.sd_ls, f.cov_hac, f.residuals)) \
            and math.isfinite(f.relative_error_percent) and math.isfinite(float(f.residuals @ f.residuals))
    if not finite:
        raise InputFileError(ch.rec.path, f"gives a fit that is not finite in double precision (largest |force| "
                             f"{float(np.max(np.abs(ch.rec.force))):.3g}, |position| "
                             f"{float(np.max(np.abs(ch.rec.position))):.3g})", "values in SI units of a physical axis")
    return f


def _fit_unchecked(ch: _Chain, estimator: str, friction: str, work: _Work | None) -> Fit:
    share = ch.rec.samples / ch.total_samples * _columns(friction)   # the units of one design
    d0 = ch.design(friction, 0.0)
    _check_excited(ch.rec, d0)
    if estimator == "idim_ls":
        f = fit_design(d0, estimator, friction, ch.chain)
        if work is not None:
            work.add(share)
        return f
    c = ch.chain
    grid = _lag_grid(c)

    def scan(L: float) -> float:
        out = _ssr(ch.design(friction, L))
        if work is not None:
            work.add(share)
        return out

    ssr = np.array([scan(float(L)) for L in grid])
    i = int(np.argmin(ssr))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = optimize.minimize_scalar(lambda L: _ssr(ch.design(friction, float(L))), bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-3})
    lag = float(res.x) if res.fun <= ssr[i] else float(grid[i])
    f = fit_design(ch.design(friction, lag), estimator, friction, c)
    if work is not None:   # the bounded search's evaluations, as planned
        work.add(share * _REFINE_EVALUATIONS)
    at_bound = i in (0, grid.size - 1)
    f.extra["lag_s"] = lag * ch.rec.sample_period
    f.extra["lag_determined"] = not at_bound
    if at_bound:
        f.extra["lag_reason"] = (f"the residual is smallest at the search bound ({lag:.3g} samples of "
                                 f"[{c.lag_min:g}, {c.lag_max:g}]): the alignment is not determined")
    f.extra["lag_scan"] = {"lag_samples": [float(x) for x in grid], "relative_force_error_percent":
                           [float(100 * math.sqrt(s) / np.linalg.norm(d0.y)) for s in ssr]}
    return f


def identify(rec: Recording, friction: str = "symmetric", estimator: str = "idim_ls",
             chain: IdimChain | None = None) -> Fit:
    """Fit one friction model to a validated recording with one estimator (``idim_ls`` or ``idim_lag``).

    Raises :class:`~actuator_bench.errors.InputFileError` when the recording is too short or too
    slowly sampled for the chain, moves one way only or does not excite the model."""
    if friction not in FRICTION_MODELS:
        raise ScenarioError("--friction", friction, " or ".join(FRICTION_MODELS))
    if estimator not in ESTIMATORS:
        raise ScenarioError("--estimator", estimator, " or ".join(ESTIMATORS))
    return _fit(_Chain(rec, chain or IdimChain()), estimator, friction)


def held_out_errors(rec: Recording, friction: str, estimator: str, chain: IdimChain | None = None,
                    work: _Work | None = None) -> dict[str, float]:
    """Two-fold cross-validation over the recording's halves: the relative force error [%] (decimated) of
    the fit on one half predicting the other (``first_on_second``, ``second_on_first``), the
    prediction made with the fitting half's alignment."""
    chain = chain or IdimChain()
    n = rec.samples // 2
    halves = [_Chain(rec.window(0, n), chain, rec.samples), _Chain(rec.window(n, rec.samples), chain, rec.samples)]
    if work is not None:
        work.add(2)   # the two halves' chains
    fits = [_fit(h, estimator, friction, work) for h in halves]
    out = {}
    for name, (f, other) in {"first_on_second": (fits[0], halves[1]), "second_on_first": (fits[1], halves[0])}.items():
        d = other.design(friction, f.lag)
        out[name] = float(100 * np.linalg.norm(d.y - f.predict(d)) / np.linalg.norm(d.y))
        if work is not None:
            work.add(other.rec.samples / rec.samples * _columns(friction))
    return out


# ---------------------------------------------------------------------------------------------------
# identified.json and nominal.yaml


def _not_determined(rec: Recording) -> dict[str, dict[str, Any]]:
    if rec.load_position is None:
        one = "the recording has one encoder (no load_position): the motor-to-load deflection is never measured"
        play = stiff = one
        load = ("one encoder sees the whole moving inertia (motor, transmission and "
                "load together, reported as inertia); its split needs a load encoder")
    else:
        why = ("this estimator fits the rigid one-inertia model and does not use the recording's load encoder "
               "(actuator-bench identify's own experiment estimates the play and the stiffness)")
        play = stiff = load = why
    stiction = ("the model's friction is Coulomb + viscous (sign(q')); the breakaway "
                "above Coulomb at the reversals is not part of it")
    return {k: {"value": None, "determined": False, "reason": r}
            for k, r in (("play", play), ("stiffness", stiff), ("load_inertia", load), ("stiction", stiction))}


def _agreement(fits: dict[tuple[str, str], Fit], friction: str) -> str:
    """How the two estimators' values of the selected model compare with each other's ci95, on this recording."""
    a, b = fits[("idim_ls", friction)], fits[("idim_lag", friction)]
    both = [n for n in a.names if a.ci95(n)[0] <= b.value(n) <= a.ci95(n)[1] and b.ci95(n)[0] <= a.value(n) <= b.ci95(n)[1]]
    if len(both) == len(a.names):
        return "on this recording each estimator's values lie inside the other's intervals"
    apart = ", ".join(n for n in a.names if n not in both)
    return f"on this recording the estimators disagree beyond their intervals on {apart}"


def _sha256(path: str) -> str | None:
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None   # None: a recording made in memory


def _entry(f: Fit, name: str, units: dict[str, str]) -> dict[str, Any]:
    return {"value": f.value(name), "ci95": list(f.ci95(name)), "unit": units[PARAMETER_UNIT[name]],
            "estimator": f.estimator, "friction": f.friction}


def identification_document(rec: Recording, friction: str = "symmetric", estimator: str = "idim_ls",
                            chain: IdimChain | None = None, cross_validate: bool = True,
                            progress: ProgressFn | None = None) -> dict[str, Any]:
    """The ``identified.json`` document of :func:`identify_from_recording` (without writing anything).

    ``progress(done, total)`` is called as the fits go (units: regressor columns decimated over the
    recording, proportional to the wall time), ending at ``done == total``."""
    if friction not in FRICTION_MODELS:
        raise ScenarioError("--friction", friction, " or ".join(FRICTION_MODELS))
    if estimator not in ESTIMATORS:
        raise ScenarioError("--estimator", estimator, " or ".join(ESTIMATORS))
    chain = chain or IdimChain()
    models = ("symmetric",) if friction == "symmetric" else ("symmetric", "asymmetric")
    work = _Work(progress, _plan(models, chain, cross_validate))
    ch = _Chain(rec, chain)
    work.add(2)
    fits = {(e, m): _fit(ch, e, m, work) for e in ESTIMATORS for m in models}
    units = rec.quantity_units()
    sym, top = fits[(estimator, "symmetric")], fits[(estimator, friction)]
    doc: dict[str, Any] = {
        "recording": {"path": rec.path, "sha256": _sha256(rec.path),
                      "layout": rec.layout, "samples": rec.samples, "sample_period_s": rec.sample_period,
                      "duration_s": float(rec.time[-1] - rec.time[0]), "axis": units["axis"],
                      "command_unit": rec.command_unit, "command_gain": rec.command_gain,
                      "has_load_position": rec.load_position is not None, "has_reference": rec.reference is not None,
                      "has_pulses": rec.pulses is not None},
        "units": {k: units[k] for k in ("position", "force", "inertia", "viscous", "coulomb", "offset")},
        "friction": friction,
        "model": MODEL_TEXT[friction],
        "answer": {"estimator": estimator, "why": WHY[estimator] + "; " + _agreement(fits, friction),
                   "intervals": f"ci95: value -+ 1.96 Newey-West standard deviations (Bartlett window "
                                f"{chain.hac_bandwidth_s:g} s): the residuals are coloured, so the benchmark's "
                                "white-residual deviations (estimators.*.parameters.*.sd_ls) are too narrow"},
    }
    # the top-level answer: the selected model's inertia; viscous, coulomb, offset always from the symmetric
    # model (the bench's nominal keys); the asymmetric model's friction beside them
    doc["inertia"] = _entry(top, "inertia", units)
    for name in ("viscous", "coulomb", "offset"):
        doc[name] = _entry(sym, name, units)
    if friction == "asymmetric":
        for name in ("viscous_positive", "viscous_negative", "coulomb_positive", "coulomb_negative"):
            doc[name] = _entry(top, name, units)
    doc.update(_not_determined(rec))
    doc["estimators"] = {e: {m: fits[(e, m)].to_json(units) for m in models} for e in ESTIMATORS}
    doc["diagnostics"] = {"condition_number": top.condition_number,
                          "relative_force_error_percent": top.relative_error_percent,
                          "decimation_factor": ch.factor, "filter_chain": chain.to_json()}
    if cross_validate:
        doc["diagnostics"]["held_out_relative_force_error_percent"] = {
            e: {m: held_out_errors(rec, m, e, chain, work) for m in models} for e in ESTIMATORS}
    work.add(work.total)   # the planned bounded-search evaluations are an estimate: end at the total
    return doc


def nominal_yaml(doc: dict[str, Any]) -> str:
    """``nominal.yaml`` for ``--nominal``: nominal.load_inertia, friction.coulomb, friction.viscous from the
    symmetric model of the selected estimator, with a comment block stating the units and what is left out."""
    u = doc["units"]
    prismatic = u["position"] == "m"
    sec = {"load_inertia": doc["inertia"]["value"] if doc["friction"] == "symmetric"
           else doc["estimators"][doc["answer"]["estimator"]]["symmetric"]["parameters"]["inertia"]["value"],
           "friction": {"coulomb": doc["coulomb"]["value"], "viscous": doc["viscous"]["value"]}}
    rec = doc["recording"]
    digest = f"sha256 {rec['sha256'][:16]}..." if rec["sha256"] else "made in memory"
    head = [f"# identified from {rec['path']} ({digest}) by "
            f"actuator_bench.studies.idim ({doc['answer']['estimator']}, symmetric model: {MODEL_TEXT['symmetric']})",
            f"# units: the recording's, a {rec['axis']} axis: load_inertia [{u['inertia']}], friction.viscous "
            f"[{u['viscous']}], friction.coulomb [{u['coulomb']}]"]
    if prismatic:
        head += ["# the bench's nominal keys are rotary (kg*m^2, N*m*s/rad, N*m): use this file only with a scenario that",
                 "# models the axis as a prismatic (slide) joint or as the rotary model with a unit radius (1 m, so the",
                 "# numbers carry over), e.g. the emps scenario; never with the paper's rotary actuator"]
    head += ["# load_inertia is the whole moving inertia seen by the one encoder (motor, transmission and load together)",
             f"# not here: offset = {doc['offset']['value']:.6g} {u['offset']} (the nominal has no key for a constant "
             "force); stiction, Stribeck, play, stiffness (not identified: the scenario's nominal stands)"]
    if doc["friction"] == "asymmetric":
        vals = ", ".join(f"{k} = {doc[k]['value']:.6g}" for k in ("viscous_positive", "coulomb_positive",
                                                                   "viscous_negative", "coulomb_negative"))
        head.append(f"# the asymmetric model ({vals}) has no nominal keys: the symmetric fit is written")
    head.append("# use: actuator-bench run|compare|sweep SCENARIO --nominal nominal.yaml")
    return "\n".join(head) + "\n" + yaml.safe_dump({"nominal": sec}, sort_keys=False, default_flow_style=False)


def identify_from_recording(path: str | Path, friction: str, out_dir: str | Path, estimator: str = "idim_ls",
                            chain: IdimChain | None = None, *, progress: ProgressFn | None = None,
                            replacing: Callable[[list[str]], None] | None = None) -> dict[str, Any]:
    """Identify a rigid axis from a recording; write ``identified.json`` and ``nominal.yaml`` into ``out_dir``.

    The function ``actuator-bench identify --data FILE --out DIR [--friction asymmetric] [--estimator
    idim_lag]`` calls. Everything is computed, and every refusal made, before anything in ``out_dir``
    is touched; then what an earlier ``identify`` wrote there (:data:`~actuator_bench.outputs.files.IDENTIFY_OUTPUTS`,
    its own experiment's ``experiment/`` included, so that one directory never mixes two
    identifications) is removed, other files are left alone, and the two files are written
    atomically (:func:`write_identification`).

    Parameters
    ----------
    path
        A recording: ``.mat`` (the EMPS layout), ``.csv`` or ``.npz``
        (:mod:`actuator_bench.studies.recording` documents the layouts).
    friction
        ``"symmetric"`` (M, Fv, Fc, offset) or ``"asymmetric"`` (adds Fv+, Fc+, Fv-, Fc-; no offset).
    out_dir
        Directory to write into (created with its parents); nothing is written elsewhere, and nothing
        at all when the input is refused.
    estimator
        Which estimator gives the top-level answer: ``"idim_ls"`` (default: the benchmark's IDIM-LS)
        or ``"idim_lag"``. Both are always computed and reported under ``estimators``.
    chain
        The filter chain (default: the benchmark's, :class:`IdimChain`).
    progress
        ``progress(done, total)``, called as the fits go (:func:`identification_document`).
    replacing
        Called with the names removed from ``out_dir`` (sorted; empty when none) just before the
        files are written (the CLI's one line saying what it replaced).

    Returns
    -------
    dict
        The ``identified.json`` document. Top level, in the recording's units (``units``; a prismatic
        axis: kg, N*s/m, N, N): ``inertia``, ``viscous``, ``coulomb``, ``offset``, each
        ``{value, ci95: [lo, hi], unit, estimator, friction}`` (``inertia`` from the selected friction
        model, the others from the symmetric one); with ``friction="asymmetric"`` also
        ``viscous_positive``, ``viscous_negative``, ``coulomb_positive``, ``coulomb_negative``. Not
        determined: ``play``, ``stiffness``, ``load_inertia``, ``stiction`` as
        ``{value: null, determined: false, reason}``. Also ``answer`` (which estimator and why, how
        the intervals are made), ``recording``, ``model``, ``estimators`` (every estimator and model
        with its benchmark and Newey-West deviations, condition number, relative force error,
        alignment) and ``diagnostics`` (the top answer's condition number and relative force error,
        the filter chain, two-fold held-out errors).

    Raises
    ------
    InputFileError
        The recording is refused (one line naming the file and what is wrong; exit status 2).
    ScenarioError
        ``friction`` or ``estimator`` is not one of the allowed names.
    """
    if friction not in FRICTION_MODELS:
        raise ScenarioError("--friction", friction, " or ".join(FRICTION_MODELS))
    if estimator not in ESTIMATORS:
        raise ScenarioError("--estimator", estimator, " or ".join(ESTIMATORS))
    rec = load_recording(path)
    doc = identification_document(rec, friction, estimator, chain, progress=progress)
    write_identification(doc, out_dir, replacing)
    return doc


def write_identification(doc: dict[str, Any], out_dir: str | Path,
                         replacing: Callable[[list[str]], None] | None = None) -> list[str]:
    """Write ``doc`` as ``out_dir/identified.json`` and its ``nominal.yaml`` (created with its parents),
    after removing what an earlier ``identify`` wrote there (:data:`~actuator_bench.outputs.files.IDENTIFY_OUTPUTS`;
    other files are left alone). Each file is written under a temporary name and renamed
    (:func:`~actuator_bench.outputs.files.atomic_write_text`), ``nominal.yaml`` first and
    ``identified.json`` last, so neither is ever truncated and ``identified.json`` exists only once both
    are complete. ``replacing`` is called with the names removed (sorted) before the files are
    written; they are also returned."""
    text_json = json.dumps(doc, indent=2) + "\n"
    text_yaml = nominal_yaml(doc)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    removed = clear_outputs(out, IDENTIFY_OUTPUTS)
    if replacing is not None:
        replacing(removed)
    atomic_write_text(out / "nominal.yaml", text_yaml)
    atomic_write_text(out / "identified.json", text_json)
    return removed


def summary_lines(doc: dict[str, Any]) -> list[str]:
    """The command's short summary: the recording, the estimator and model, one line per identified
    parameter (value, unit, 95 % interval; with ``asymmetric`` friction, the model each comes from),
    the names of what is not determined, and the fit's diagnostics (condition number, relative force
    error, the held-out errors, the other estimator's error and idim_lag's alignment)."""
    rec, ans, diag = doc["recording"], doc["answer"], doc["diagnostics"]
    est, friction = ans["estimator"], doc["friction"]
    other = next(e for e in ESTIMATORS if e != est)
    out = [f"{Path(rec['path']).name}: {rec['samples']} samples every {rec['sample_period_s'] * 1e3:.4g} ms "
           f"({rec['duration_s']:.4g} s), a {rec['axis']} axis",
           f"{est}, {friction} friction: {doc['model']}; 95 % intervals from Newey-West deviations"]
    undetermined = []
    for k, e in doc.items():
        if not isinstance(e, dict) or "value" not in e:
            continue
        if e.get("determined", True) is False:
            undetermined.append(k)
            continue
        model = f"  ({e['friction']} model)" if friction == "asymmetric" else ""
        out.append(f"{k:<18} {e['value']:>12.7g} {e['unit']:<7} 95% [{e['ci95'][0]:.6g}, {e['ci95'][1]:.6g}]{model}")
    if undetermined:
        out.append(f"not determined (identified.json says why): {', '.join(undetermined)}")
    fit = doc["estimators"][est][friction]
    line = (f"fit: condition number {diag['condition_number']:.4g}, relative force error "
            f"{diag['relative_force_error_percent']:.3g} % ({fit['decimated_samples']} samples after decimation "
            f"by {diag['decimation_factor']})")
    held = diag.get("held_out_relative_force_error_percent")
    if held is not None:
        h = held[est][friction]
        line += f"; held out (one half predicting the other) {h['first_on_second']:.3g} % / {h['second_on_first']:.3g} %"
    out.append(line)
    lag = doc["estimators"]["idim_lag"][friction]
    align = f"alignment {lag['lag_samples']:.3g} samples" + ("" if lag.get("lag_determined", True) else
                                                             " (at the search bound: not determined)")
    mine = f"; {align}" if est == "idim_lag" else ""
    theirs = f", {align}" if other == "idim_lag" else ""
    out[-1] += mine
    out.append(f"{other} beside it (estimators.{other} in identified.json): relative force error "
               f"{doc['estimators'][other][friction]['relative_force_error_percent']:.3g} %{theirs}")
    return out
