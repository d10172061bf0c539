"""``actuator-bench identify``: estimate the plant's friction, play, stiffness and inertias from measurements.

The experiment (controller kind ``identification``, :class:`~actuator_bench.control.kinds.identification.Identification`,
timing :class:`~actuator_bench.control.kinds.identification.ExperimentPlan`) drives the reducer through plateaus of
constant velocity both ways with smooth velocity changes between them, a slow reversal, and, during
the last backward plateau, an oscillation of the reducer inside the play while the load coasts. The
estimator reads only what a bench measures (:data:`MEASURED`): the two encoder readings and the
torque the servo commanded (it clips itself at the drive's nameplate limit, so with a torque drive
that is the torque applied). Velocities and accelerations are computed offline from the readings
(Savitzky-Golay, zero phase). Units SI, torques on the output shaft.

What each parameter is estimated from (output shaft; theta_r = theta_motor/gear_ratio):

* **friction** alpha0, alpha1, alpha2, beta of eq (2): the load has no friction of its own, so over
  a plateau's window the train's momentum balance gives mean(u) = F(v) + J_L*x (+ the reducer's small
  momentum term, an uncertainty), v the plateau's velocity (slope of theta_r) and x the load's
  velocity change per second. Where the load floats in the play (its reading one straight line
  within its noise) x = 0 exactly; where it bounces between the flanks (a plant whose Stribeck slope
  alpha1*beta exceeds alpha2 makes the servo ring at each slow passage) x comes from line fits at
  the window's ends and J_L is fitted with the friction (when three plateaus or more need it).
  Weighted nonlinear least squares of eq (2) on the 2*levels points (``scipy.optimize.least_squares``),
  covariance s^2 (J^T W J)^-1 scaled by the reduced chi^2 when that exceeds 1 (the plateaus are
  independent experiments; their scatter beyond the within-plateau noise is model and transient
  error, which the scale carries into the intervals). beta is not determined when no plateau was
  slower than ~1/beta (then alpha1 neither: the Stribeck drop was not seen).
* **reducer-side inertia** J_r (output gear + count*rotor_inertia*gear_ratio^2, what the data can
  see; the split between gear and rotors is not observable): with the load coasting in the play,
  u = J_r*theta_r'' + F(w_r). Projected on the oscillation's fundamental over blocks of two periods,
  the friction (an even function of time for a symmetric motion) drops out of the component in
  phase with the position, leaving J_r = -<u - F_hat, theta_1>/(w^2 <theta_1, theta_1>). The
  interval is Student's t over the blocks, plus the friction covariance propagated. J_r is not
  determined when the measured deflection over the oscillation reached the play's lower 95 % bound
  (the reducer hit the load: a play too narrow for ``gap_amplitude``) or the play is not determined.
* **backlash** K, j0 (and the encoders' offset delta0): in contact the transmitted torque
  C = J_r*theta_r'' - u + F(w_r) and the measured deflection d = theta_load - theta_r obey
  C = K*(d - delta0 - j0*sign C), fitted in its compliance form d = delta0 + j0*sign C + C/K: linear
  least squares in (delta0, j0, 1/K) on the samples where |C| is well above its noise floor (C is known
  to a small fraction of its range; d moves in contact only by C/K, which on a stiff gear is at the
  encoders' noise); cluster-robust covariance with one cluster per contact episode (the residuals
  within one are strongly correlated), Student's t with (clusters - 1) degrees of freedom; K's
  interval is 1/K's mapped through 1/x. K is not determined when the contact never deflected
  measurably (1/K's interval reaches 0, or the largest deflection is within 3x the encoders' noise).
* **load inertia** J_L: over each velocity change between two plateaus, the momentum balance
  J_L*dv_load + J_r*dv_r = integral (u - F(w_r)) dt (0 where the reducer sticks), dv from local
  line fits of both encoders at the two ends. Least squares over the velocity changes, Student's t
  over them, plus the friction and J_r covariances propagated.

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> sc = experiment_scenario(load_scenario("paper_simulation", kinds=(EXPERIMENT,)))
>>> sc.controller.kind, round(sc.sim.duration, 3)
('identification', 26.9)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from scipy import optimize, signal

from ..config.scenario import Scenario
from ..control.kinds.identification import IDENTIFICATION_KIND, ExperimentPlan, experiment_plan
from ..control.laws import tustin_friction
from ..errors import ScenarioError
from .identified import Estimate, Identified, t_interval

#: the experiment's controller kind (:data:`~actuator_bench.control.kinds.identification.IDENTIFICATION_KIND`)
EXPERIMENT = IDENTIFICATION_KIND.name
#: the traces the estimator reads: time, the two encoder readings and the commanded torque (nothing else)
MEASURED: tuple[str, ...] = ("time", "theta_load_meas", "theta_motor_meas", "u_command")
#: Savitzky-Golay windows [s] (short: accelerations and the oscillation; long: the friction's velocity) and order
SG_WINDOW = 0.021
SG_WINDOW_LONG = 0.101
SG_ORDER = 3
#: integrators that integrate joint damping implicitly (MuJoCo): the simulated reducer then responds as J_r + h*alpha2
IMPLICIT_DAMPING = ("euler", "implicit", "implicitfast")
#: cut-off of the zero-phase low-pass the contact regression runs on [Hz]
CONTACT_FILTER_HZ = 25.0
#: share of a plateau's analysed window over which each end velocity is fitted (the momentum correction)
PLATEAU_END_FIT = 0.1
#: an oscillation block counts for J_r only if the reducer's speed stays above this share of max_velocity
STOP_FRACTION = 0.02
#: fewest such blocks (of two periods) J_r is estimated from
MIN_BLOCKS = 5
#: floor of a plateau mean's standard error, relative to the mean command (the simulation's own consistency:
#: with ideal encoders a floating plateau's batch means agree to ~1e-8 and two such plateaus would pin the fit)
SE_FLOOR = 1e-5


# ---------------------------------------------------------------------------------------------------
# the experiment


def experiment_scenario(sc: Scenario) -> Scenario:
    """``sc`` with controller.kind ``identification`` (its ``controller.identification`` keys as given), the
    experiment's duration and no settling window; everything else (plant, sensors, nominal) as given.

    Refuses a voltage drive: its back-EMF makes the applied torque differ from the command.
    """
    if sc.plant.motors.drive == "voltage":
        raise ScenarioError("plant.motors.drive", "voltage", "torque or current for identify: it takes the commanded "
                            "torque as the applied one, which a voltage drive's back-EMF breaks")
    from ..config.scenario import with_kind

    sc = with_kind(sc, EXPERIMENT)
    plan = experiment_plan(sc.controller)
    return dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, duration=plan.duration),
                               metrics=dataclasses.replace(sc.metrics, settle=0.0))


#: the reason the backlash estimate gives when the contact was not seen on both flanks (what growing the
#: excitation answers)
FLANKS_NOT_SEEN = "the contact was not seen on both flanks in at least three episodes"
#: the excitation grows by this factor per new experiment (max_velocity and ramp_time alike)
EXCITATION_GROWTH = 2.0
#: the planned peak torque of a grown experiment stays below this share of the drive's nameplate limit
EXCITATION_TORQUE_SHARE = 0.8
#: the largest growth factor tried, whatever the torque allows (the experiment lasts ~this much longer)
MAX_EXCITATION_GROWTH = 8.0


def planned_peak_torque(sc: Scenario, max_velocity: float, ramp_time: float) -> float:
    """The largest torque [N*m] the experiment plans from rest to ``max_velocity`` [rad/s] in a quintic ramp of
    ``ramp_time`` [s], with the NOMINAL model (the designer's, as the servo's feed-forward): the whole train
    accelerated at the smoothstep's peak 1.875*v/ramp plus eq (2) at max_velocity."""
    nom = sc.nominal
    f = nom.friction
    jt = nom.load_inertia + nom.reducer_side_inertia(sc.plant.gear_ratio, sc.plant.motors.count)
    return jt * 1.875 * max_velocity / ramp_time + float(tustin_friction(max_velocity, f.coulomb, f.stiction, f.viscous,
                                                                         f.stribeck))


def excitation_growths(sc: Scenario) -> tuple[list[float], str]:
    """The growth factors g = 1, 2, 4, ... the experiment may run with (max_velocity*g and ramp_time*g: the same
    peak acceleration, a g-times faster sweep across the play, ~g^2 times the relative travel of a coasting load
    over a velocity change), and the bound that ends the list: the planned peak torque
    (:func:`planned_peak_torque`) within :data:`EXCITATION_TORQUE_SHARE` of the drive's limit, max_velocity within
    its key's bound, g <= :data:`MAX_EXCITATION_GROWTH`."""
    from ..control.kinds.identification import IdentificationExperiment

    g0 = sc.controller.section(IdentificationExperiment)
    bounds = {f.name: f.metadata["le"] for f in dataclasses.fields(IdentificationExperiment)}
    vmax_key, ramp_key = bounds["max_velocity"], bounds["ramp_time"]
    limit = EXCITATION_TORQUE_SHARE * sc.plant.torque_limit_output
    out, g = [1.0], EXCITATION_GROWTH
    while True:
        v, r = g0.max_velocity * g, g0.ramp_time * g
        if g > MAX_EXCITATION_GROWTH:
            why = f"growth {MAX_EXCITATION_GROWTH:g}x reached"
        elif v > vmax_key or r > ramp_key:
            why = f"controller.identification.max_velocity <= {vmax_key:g} rad/s and ramp_time <= {ramp_key:g} s"
        elif planned_peak_torque(sc, v, r) > limit:
            why = (f"a planned peak torque of {planned_peak_torque(sc, v, r):.4g} N*m would exceed "
                   f"{EXCITATION_TORQUE_SHARE:g} x the drive's {sc.plant.torque_limit_output:.4g} N*m")
        else:
            out.append(g)
            g *= EXCITATION_GROWTH
            continue
        return out, why


def grown(sc: Scenario, g: float) -> Scenario:
    """``sc`` with ``controller.identification.max_velocity`` and ``ramp_time`` multiplied by ``g``."""
    from ..control.kinds.identification import IdentificationExperiment

    c = sc.controller
    name = next(f.name for f in dataclasses.fields(c) if type(getattr(c, f.name)) is IdentificationExperiment)
    g0 = getattr(c, name)
    g1 = dataclasses.replace(g0, max_velocity=g0.max_velocity * g, ramp_time=g0.ramp_time * g)
    return dataclasses.replace(sc, controller=dataclasses.replace(c, **{name: g1}))


def identify(sc: Scenario, progress: Callable[[int, int], None] | None = None) -> tuple[Identified, Any]:
    """Run the experiment on ``sc``'s plant and estimate; returns (estimates, the run's result).
    ``progress(done, total)`` is told the experiment's control steps as they run.

    When the play's contact was not seen on both flanks (a play wide for the excitation: a coasting load does
    not cross it over the smaller velocity changes), the experiment runs again with its excitation grown
    (:func:`excitation_growths`: max_velocity and ramp_time x2, x4, ... up to the drive's torque), and only
    then are the play and the stiffness reported not determined, with the bound reached in the reason. The
    estimates and the run returned are those of the last experiment; ``diagnostics["excitation"]`` lists each.
    """
    from ..runs.runner import run_scenario

    growths, bound = excitation_growths(experiment_scenario(sc))
    tried: list[dict[str, Any]] = []
    for k, g in enumerate(growths):
        esc = experiment_scenario(grown(sc, g) if g != 1.0 else sc)
        res = run_scenario(esc, progress=progress)
        if res.diverged is not None:
            raise res.diverged
        ident = estimate(res.traces, esc)
        plan = experiment_plan(esc.controller)
        seen = FLANKS_NOT_SEEN not in ident.half_width.reason
        tried.append({"growth": g, "max_velocity": plan.max_velocity, "ramp_time": plan.ramp_time,
                      "both_flanks_seen": seen, "duration": plan.duration})
        if seen or k == len(growths) - 1:
            break
    ident.diagnostics["excitation"] = {"experiments": tried, "bound": bound}
    if not seen:
        last = tried[-1]
        grew = (f"also with the excitation grown {last['growth']:g}x" if len(tried) > 1 else
                "and the excitation could not grow")
        why = (f"{FLANKS_NOT_SEEN}, {grew} (max_velocity {last['max_velocity']:.4g} rad/s, ramp_time "
               f"{last['ramp_time']:.4g} s); the bound: {bound}")
        ident.half_width.reason = f"half_width: {why}"
        ident.stiffness.reason = f"stiffness: {why}"
    return ident, res


# ---------------------------------------------------------------------------------------------------
# the estimator


def estimate(traces: Mapping[str, np.ndarray], sc: Scenario) -> Identified:
    """Estimate from a run of the experiment: reads only the :data:`MEASURED` traces, the experiment's plan,
    the nameplate (gear ratio, motor count) and the nominal rotor inertia (for the split of J_r)."""
    meas = {k: np.asarray(traces[k], dtype=float) for k in MEASURED}
    plan = experiment_plan(sc.controller)
    gear = sc.plant.gear_ratio
    h = sc.sim.timestep if sc.sim.integrator in IMPLICIT_DAMPING else 0.0
    return _Estimator(meas, plan, gear, sc.plant.motors.count, sc.nominal.motors.rotor_inertia,
                      sc.nominal.reducer_inertia, h, sc.nominal.load_inertia).run()


def tustin_jacobian(v: np.ndarray, p: np.ndarray) -> np.ndarray:
    """d F/d (alpha0, alpha1, alpha2, beta) of eq (2) at velocities ``v`` [rad/s]."""
    s = np.sign(v)
    a = np.abs(v)
    e = np.exp(-p[3] * a)
    return np.column_stack([s, s * e, v, -s * p[1] * a * e])


class _Estimator:
    def __init__(self, meas: dict[str, np.ndarray], plan: ExperimentPlan, gear: float, count: int,
                 rotor_nominal: float, gear_inertia_nominal: float, implicit_h: float = 0.0,
                 load_inertia_nominal: float = math.nan) -> None:
        self.plan = plan
        self.t = meas["time"]
        n = self.t.size
        if n < 100 or self.t[-1] < plan.duration - 2 * (self.t[1] - self.t[0]):
            raise ScenarioError("traces", f"{n} samples to t = {self.t[-1]:g} s",
                                f"a complete identification experiment ({plan.duration:g} s)")
        self.T = float(self.t[1] - self.t[0])
        self.gear, self.count, self.rotor_nominal = gear, count, rotor_nominal
        self.gear_inertia_nominal = gear_inertia_nominal
        self.th_r = meas["theta_motor_meas"] / gear
        self.th_l = meas["theta_load_meas"]
        self.u = meas["u_command"]
        w = int(round(SG_WINDOW / self.T)) | 1
        self.w_r = signal.savgol_filter(self.th_r, w, SG_ORDER, deriv=1, delta=self.T)
        wl = int(round(SG_WINDOW_LONG / self.T)) | 1
        self.w_s = signal.savgol_filter(self.th_r, wl, SG_ORDER, deriv=1, delta=self.T)
        # sliding for sure: above 3 encoder counts over the long window (the count: the smallest step of the reading)
        steps = np.abs(np.diff(self.th_r))
        q = float(np.min(steps[steps > 0])) if np.any(steps > 0) else 0.0
        self.w_th = max(1e-3, 3.0 * q / SG_WINDOW_LONG)
        self.sliding = (np.abs(self.w_s) > self.w_th) & (np.abs(self.w_r) > max(1e-3, 3.0 * q / SG_WINDOW)) & \
            (np.sign(self.w_r) == np.sign(self.w_s))
        self.implicit_h = implicit_h
        # the nominal load inertia: weights the plateaus' load-momentum uncertainty (and their correction
        # when too few plateaus saw the load move to fit it)
        self.jl_used = load_inertia_nominal
        self.diag: dict[str, Any] = {}

    def mask(self, a: float, b: float) -> np.ndarray:
        return (self.t >= a) & (self.t < b)

    # ---- friction from the plateaus
    def plateaus(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per plateau: velocity (slope of theta_r), mean command, its standard error, two systematic terms
        and the load's velocity change per second (0 when the load floated).

        The load has no friction of its own, so over a window the whole train's momentum balance is
        exact whatever the play does: mean(u) = mean(F(w_r)) + (J_r*dw_r + J_L*dw_L)/window. A load that
        floats without touching keeps its velocity (dw_L = 0); one that bounces between the flanks (a
        plant whose Stribeck slope alpha1*beta exceeds alpha2 makes the reducer ring at every slow
        passage and kicks it) transmits its momentum change: x = dw_L/window, whose coefficient J_L
        :meth:`friction` fits with the friction. Returned: v, mean(u), the batch-means standard error
        combined with the end velocities' fit errors (times the nominal J_L), the reducer momentum term
        (nominal J_r, an uncertainty), the variance of w_r (for eq (2)'s curvature) and x."""
        v, f, se, mom, var, corr = [], [], [], [], [], []
        jr_nom = self.gear_inertia_nominal + self.count * self.rotor_nominal * self.gear ** 2
        jl = self.jl_used if math.isfinite(self.jl_used) else 0.0
        for i in range(2 * self.plan.levels):
            a, b = self.plan.plateau(i)
            a = a + 0.3 * (b - a)
            h = PLATEAU_END_FIT * (b - a)
            # end velocities: line fits over [a, a+h) and [b-h, b); the balance holds between their centres
            w_ra, s_ra = self._velocity_se(self.th_r, a, a + h)
            w_rb, s_rb = self._velocity_se(self.th_r, b - h, b)
            w_la, s_la = self._velocity_se(self.th_l, a, a + h)
            w_lb, s_lb = self._velocity_se(self.th_l, b - h, b)
            a, b = a + 0.5 * h, b - 0.5 * h
            m = self.mask(a, b)
            tt = self.t[m]
            slope = np.polyfit(tt - tt.mean(), self.th_r[m], 1)[0]
            uu = self.u[m]
            nb = 10
            bm = np.array([c.mean() for c in np.array_split(uu, nb)])
            if self._load_floats(a - 0.5 * h, b + 0.5 * h):
                x = sx = 0.0           # free, frictionless load: its velocity is constant, dw_L = 0 exactly
            else:
                x = (w_lb - w_la) / (b - a)
                sx = math.hypot(s_la, s_lb) / (b - a)
            v.append(slope)
            f.append(uu.mean())
            corr.append(x)
            se.append(math.sqrt(max(bm.std(ddof=1) / math.sqrt(nb), SE_FLOOR * max(1.0, abs(uu.mean()))) ** 2
                                + (jl * sx) ** 2))
            mom.append(jr_nom * (w_rb - w_ra) / (b - a))
            var.append(float(np.var(self.w_r[m])))
        return np.array(v), np.array(f), np.array(se), np.array(mom), np.array(var), np.array(corr)

    def friction(self) -> None:
        v, f, se_stat, mom, wvar, x = self.plateaus()
        se = se_stat
        # the load's momentum change enters as J_L*x: J_L is fitted with the friction when at least three
        # plateaus saw the load hit a flank, else held at the nominal (it then multiplies (nearly) nothing)
        free_jl = int(np.count_nonzero(x)) >= 3
        jl_nom = self.jl_used if math.isfinite(self.jl_used) else 0.0
        npar = 5 if free_jl else 4
        self.diag["plateaus"] = {"velocity": v, "mean_torque": f, "standard_error": se, "load_velocity_rate": x,
                                 "load_inertia_fitted": free_jl}

        def full(p: np.ndarray) -> np.ndarray:
            return p if free_jl else np.append(p, jl_nom)

        def resid(p: np.ndarray) -> np.ndarray:
            q = full(p)
            return (tustin_friction(v, *q[:4]) + q[4] * x - f) / se

        def jac(p: np.ndarray) -> np.ndarray:
            J = tustin_jacobian(v, full(p)[:4])
            if free_jl:
                J = np.column_stack([J, x])
            return J / se[:, None]

        best = None
        sgn, av = np.sign(v), np.abs(v)
        for beta in np.logspace(-1, 3.5, 91):   # separable: linear in the alphas (and J_L) for each beta
            cols = [sgn, sgn * np.exp(-beta * av), v] + ([x] if free_jl else [])
            X = np.column_stack(cols) / se[:, None]
            rhs = (f - (0.0 if free_jl else jl_nom * x)) / se
            coef, *_ = np.linalg.lstsq(X, rhs, rcond=None)
            coef = np.maximum(coef, 0.0)
            r = float(np.sum((X @ coef - rhs) ** 2))
            if best is None or r < best[0]:
                best = (r, np.array([*coef[:3], beta, *coef[3:]]))
        assert best is not None

        def fit(x0: np.ndarray) -> Any:
            return optimize.least_squares(resid, x0, jac=jac, bounds=(0.0, np.inf), method="trf", x_scale="jac",
                                          xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000)

        sol = fit(best[1])
        # the mean command is F(v) only up to the reducer's momentum change over the window and, F being
        # curved, 0.5*F''(v)*var(w_r) (Jensen): both enter each plateau's uncertainty, then the fit is redone
        q = sol.x
        curv = 0.5 * q[1] * q[3] ** 2 * np.exp(-q[3] * np.abs(v)) * wvar
        se = np.sqrt(se_stat ** 2 + mom ** 2 + curv ** 2)
        self.diag["plateaus"].update({"standard_error": se, "momentum_term": mom, "curvature_term": curv})
        sol = fit(q)
        p5 = sol.x
        J = jac(p5)
        dof = v.size - npar
        chi2 = float(np.sum(sol.fun ** 2)) / dof
        scale = max(chi2, 1.0)
        cov5 = np.linalg.pinv(J.T @ J) * scale
        p, cov = p5[:4], cov5[:4, :4]
        self.diag["plateaus"]["load_inertia"] = float(full(p5)[4])
        self.fric_p, self.fric_cov = p, cov
        self.diag["friction_fit"] = {"reduced_chi2": chi2, "dof": dof, "covariance": cov}
        if free_jl:
            self.diag["friction_fit"]["load_inertia_sd"] = math.sqrt(max(float(cov5[4, 4]), 0.0))
        names = ("alpha0", "alpha1", "alpha2", "beta")
        est = [Estimate(float(p[k]), t_interval(float(p[k]), math.sqrt(max(cov[k, k], 0.0)), dof)) for k in range(4)]
        for e, nm in zip(est, names):
            e.check(nm)
        vmin = float(np.min(np.abs(v)))
        beta, a1 = est[3], est[1]
        if beta.determined and beta.value * vmin > 1.0:
            beta.determined = False
            beta.reason = (f"beta: no plateau slower than 1/beta = {1 / beta.value:.3g} rad/s (slowest {vmin:.3g} rad/s): "
                           "the Stribeck drop was not resolved; lower controller.identification.min_velocity")
        if not beta.determined and a1.determined:
            a1.determined = False
            a1.reason = "alpha1: the Stribeck term is not resolved (" + beta.reason + ")"
        self.coulomb, self.stiction, self.viscous, self.stribeck = est

    def fhat(self, w: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
        return tustin_friction(w, *(self.fric_p if p is None else p))

    def _propagate(self, fn: Any, p: np.ndarray, cov: np.ndarray) -> float:
        """Variance of fn(p) from cov by central differences."""
        g = np.zeros(p.size)
        for k in range(p.size):
            h = 1e-4 * max(abs(p[k]), 1e-3)
            dp = np.zeros(p.size)
            dp[k] = h
            g[k] = (fn(p + dp) - fn(p - dp)) / (2 * h)
        return float(g @ cov @ g)

    # ---- reducer-side inertia from the oscillation inside the play
    def reducer_side(self) -> None:
        plan = self.plan
        a, b = plan.oscillation
        per = 1.0 / plan.gap_frequency
        cycles = 2
        nblk = int(math.floor((b - a) / (cycles * per)))
        wg = 2 * math.pi * plan.gap_frequency
        m_all = self.mask(a, a + nblk * cycles * per)
        # blocks in which the reducer kept sliding: where it stops (a servo that overshoots the planned
        # amplitude), friction is the unknown holding torque and the time symmetry the projection rests on
        # is lost (stick-slip is not reversible)
        v_stop = STOP_FRACTION * plan.max_velocity
        blocks = sliding = [k for k in range(nblk)
                  if np.min(np.abs(self.w_r[self.mask(a + k * cycles * per, a + (k + 1) * cycles * per)])) > v_stop]
        stopped = len(blocks) < MIN_BLOCKS
        if stopped:   # the value from every block (the play's and the load's estimates use it), not determined
            blocks = list(range(nblk))

        def block_estimates(p: np.ndarray) -> np.ndarray:
            y = self.u - self.fhat(self.w_r, p)
            out = []
            for k in blocks:
                m = self.mask(a + k * cycles * per, a + (k + 1) * cycles * per)
                tt = self.t[m] - self.t[m].mean()
                X = np.column_stack([np.ones_like(tt), tt, np.sin(wg * self.t[m]), np.cos(wg * self.t[m])])
                th = np.linalg.lstsq(X, self.th_r[m], rcond=None)[0]
                yy = np.linalg.lstsq(X, y[m], rcond=None)[0]
                out.append(-(yy[2] * th[2] + yy[3] * th[3]) / (wg * wg * (th[2] ** 2 + th[3] ** 2)))
            return np.array(out) - self.implicit_h * float(p[2])

        jb = block_estimates(self.fric_p)
        # the simulated reducer responds as J_r + h*alpha2 when MuJoCo integrates its damping implicitly
        # (M*a = f - D*(v + h*a)); the estimate is of the physical J_r
        h_a2 = self.implicit_h * float(self.fric_p[2])
        val = float(jb.mean())
        # sampled data relate u and theta through the zero-order hold only up to a relative (w*T)^2/24 in
        # magnitude (the ZOH double integrator T^2(z+1)/(2J(z-1)^2) against 1/(J s^2)): a systematic term
        disc = val * (wg * self.T) ** 2 / 24.0
        var = float(jb.var(ddof=1)) / jb.size + self._propagate(lambda p: float(block_estimates(p).mean()),
                                                                 self.fric_p, self.fric_cov) + disc * disc
        est = Estimate(val, t_interval(val, math.sqrt(var), jb.size - 1),
                       extra={"quantity": "reducer side: output gear + count*rotor_inertia*gear_ratio^2"})
        amp = float(np.std(self.th_r[m_all] - np.polyval(np.polyfit(self.t[m_all], self.th_r[m_all], 1),
                                                         self.t[m_all])) * math.sqrt(2))
        self.diag["reducer_side_inertia"] = {"blocks": jb, "oscillation_amplitude": amp,
                                             "implicit_damping_term": h_a2, "sliding_blocks": len(sliding),
                                             "blocks_total": nblk}
        if stopped:
            est.determined = False
            est.reason = (f"reducer-side inertia: the reducer came within {v_stop:g} rad/s of rest in "
                          f"{nblk - len(sliding)} of the oscillation's {nblk} blocks (it must slide throughout; lower "
                          "controller.identification.gap_amplitude)")
        self.jr = est.check("reducer-side inertia")
        self.jr_var = var

    # ---- backlash from the contact episodes
    def backlash(self) -> None:
        plan = self.plan
        j_resp = self.jr.value + self.implicit_h * float(self.fric_p[2])
        # C = J_r*theta_r'' - u + F(w_r) and d = theta_load - theta_r through one zero-phase low-pass L (the
        # acceleration as the central second difference of L(theta_r)): C = K*(d - edge) holds for L(C), L(d)
        # inside a contact episode, and the contact ringing (above the cut-off) drops out of both sides alike
        bb, aa = signal.butter(4, CONTACT_FILTER_HZ * 2.0 * self.T)
        lf = lambda x: signal.filtfilt(bb, aa, x)  # noqa: E731
        th_f = lf(self.th_r)
        acc = np.zeros_like(th_f)
        acc[1:-1] = (th_f[2:] - 2.0 * th_f[1:-1] + th_f[:-2]) / (self.T * self.T)
        f_raw = np.where(self.sliding, self.fhat(self.w_s), np.nan)
        c_hat = j_resp * acc - lf(self.u) + lf(np.nan_to_num(f_raw))
        d = lf(self.th_l - self.th_r)
        n = plan.levels
        # sliding throughout +-the filter's memory: the friction is eq (2) there
        memory = int(round(2.0 / CONTACT_FILTER_HZ / self.T))
        slid = signal.convolve(np.isnan(f_raw).astype(float), np.ones(2 * memory + 1), mode="same") == 0.0
        usable = ~self.mask(plan.gap_start, plan.gap_end) & slid
        usable &= ~self.mask(plan.step_start(n), plan.step_start(n + 1)) & ~self.mask(plan.plateau(2 * n)[0], np.inf)
        free = np.zeros_like(usable)
        for i in range(2 * plan.levels):
            a, b = plan.plateau(i)
            free |= self.mask(a + 0.5 * (b - a), b)
        noise = float(np.std(c_hat[free & usable]))
        cmax = float(np.max(np.abs(c_hat[usable])))
        thresh = max(8.0 * noise, 0.1 * cmax)
        sel = usable & (np.abs(c_hat) > thresh)
        s = np.sign(c_hat)
        # clusters: contiguous runs of selected samples (a contact episode), merged across gaps < 50 ms
        idx = np.flatnonzero(sel)
        breaks = np.flatnonzero(np.diff(idx) > int(0.05 / self.T)) + 1
        groups = np.split(idx, breaks)
        groups = [g[memory:-memory] for g in groups if g.size > 2 * memory + 5]
        idx = np.concatenate(groups) if groups else np.array([], dtype=int)
        self.diag["contact"] = {"samples": int(idx.size), "episodes": len(groups), "torque_threshold": thresh,
                                "torque_noise": noise, "max_torque": cmax}
        sides = {float(v) for v in np.unique(s[idx])} if idx.size else set()
        if len(groups) < 3 or sides != {-1.0, 1.0}:
            why = FLANKS_NOT_SEEN
            self.half_width = Estimate(math.nan, (math.nan, math.nan), False, f"half_width: {why}")
            self.stiffness = Estimate(math.nan, (math.nan, math.nan), False, f"stiffness: {why}")
            self.delta0 = 0.0
            return
        # the compliance form d = delta0 + j0*sign C + C/K, least squares in (delta0, j0, 1/K): its regressor C is
        # known to a small fraction of its range, while d varies in a contact by only C/K (~1e-5 rad for a stiff
        # gear, at the encoders' noise). Regressing C on d instead (C = K*(d - delta0 - j0*sign C)) attenuates K
        # by that noise and makes j0 = (K*j0)/K the ratio of two undetermined numbers on a stiff contact, although
        # the deflections on the two flanks determine j0 there to a fraction of a percent.
        X = np.column_stack([np.ones(idx.size), s[idx], c_hat[idx]])
        y = d[idx]
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        r = y - X @ coef
        bread = np.linalg.inv(X.T @ X)
        G = len(groups)
        pos = np.cumsum([0] + [g.size for g in groups])
        meat = np.zeros((3, 3))
        for k in range(G):
            sc_ = X[pos[k]:pos[k + 1]].T @ r[pos[k]:pos[k + 1]]
            meat += np.outer(sc_, sc_)
        n, p = idx.size, 3
        cov = bread @ meat @ bread * (G / (G - 1)) * ((n - 1) / (n - p))
        delta0, j0, h = (float(c) for c in coef)
        sdj = math.sqrt(float(cov[1, 1]))
        # K = 1/h; its interval is the compliance's mapped through 1/h (exact for a monotone map), unbounded
        # above when the compliance's interval reaches 0 (a contact stiffer than the data can tell)
        h_lo, h_hi = t_interval(h, math.sqrt(float(cov[2, 2])), G - 1)
        K = 1.0 / h if h > 0.0 else math.inf
        k_ci = (1.0 / h_hi if h_hi > 0.0 else math.inf, 1.0 / h_lo if h_lo > 0.0 else math.inf)
        self.delta0 = delta0
        defl = cmax * max(h, 0.0)  # the largest deflection in contact, cmax/K [rad]
        # the noise of the (low-passed) deflection: its scatter about a straight line over each floating half of a
        # plateau (the load drifts relative to the reducer there, fast in a wide play: a line, not noise)
        resid = []
        for i in range(2 * plan.levels):
            a, b = plan.plateau(i)
            sel_w = self.mask(a + 0.5 * (b - a), b)
            if int(sel_w.sum()) > 3:
                tt = self.t[sel_w] - self.t[sel_w].mean()
                resid.append(d[sel_w] - np.polyval(np.polyfit(tt, d[sel_w], 1), tt))
        # robust (1.4826 x the median absolute deviation): a window where the load touches a flank is not floating
        r_all = np.concatenate(resid) if resid else np.array([math.nan])
        dnoise = float(1.4826 * np.median(np.abs(r_all - np.median(r_all))))
        self.diag["contact"].update({"delta0": self.delta0, "max_deflection": defl, "deflection_noise": dnoise,
                                     "covariance": cov})
        self.half_width = Estimate(j0, t_interval(j0, sdj, G - 1)).check("half_width")
        if h_lo > 0.0:
            self.stiffness = Estimate(K, k_ci).check("stiffness")
        else:
            self.stiffness = Estimate(K, k_ci, False, f"stiffness: the compliance 1/K's 95 % interval [{h_lo:.3g}, "
                                      f"{h_hi:.3g}] rad/(N*m) reaches 0: the contact did not deflect measurably")
        if self.stiffness.determined and not defl > 3.0 * dnoise:
            self.stiffness.determined = False
            self.stiffness.reason = (f"stiffness: the contact deflected at most {defl:.3g} rad, within 3x the "
                                     f"deflection noise {dnoise:.3g} rad")

    # ---- load inertia from the momentum balance over the velocity changes
    def _velocity(self, th: np.ndarray, t0: float, t1: float) -> float:
        m = self.mask(t0, t1)
        tt = self.t[m]
        return float(np.polyfit(tt - tt.mean(), th[m], 1)[0])

    def _load_floats(self, t0: float, t1: float, pieces: int = 10) -> bool:
        """The load reading over [t0, t1) is one straight line within its noise: no contact changed its velocity.

        Residual variance of one line fit against the pooled residual variance of ``pieces`` separate line
        fits (the reading's own noise and quantisation): a contact's kink makes the first exceed the second
        (threshold 4x, i.e. twice the noise in rms; an absolute floor of (1e-9 rad)^2 for ideal encoders)."""
        m = np.flatnonzero(self.mask(t0, t1))
        tt, th = self.t[m] - self.t[m].mean(), self.th_l[m]
        r = th - np.polyval(np.polyfit(tt, th, 1), tt)
        full = float(r @ r) / max(r.size - 2, 1)
        ss, dof = 0.0, 0
        for seg in np.array_split(np.arange(m.size), pieces):
            ts = tt[seg]
            rs = th[seg] - np.polyval(np.polyfit(ts, th[seg], 1), ts)
            ss += float(rs @ rs)
            dof += seg.size - 2
        return full <= 4.0 * ss / max(dof, 1) + 1e-18

    def _velocity_se(self, th: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
        """Slope of a line fit of ``th`` over [t0, t1) and its standard error from the residuals [rad/s]."""
        m = self.mask(t0, t1)
        tt = self.t[m] - self.t[m].mean()
        coef = np.polyfit(tt, th[m], 1)
        r = th[m] - np.polyval(coef, tt)
        s2 = float(r @ r) / max(tt.size - 2, 1)
        return float(coef[0]), math.sqrt(s2 / float(tt @ tt))

    def load(self) -> None:
        plan = self.plan
        n = plan.levels
        h = min(0.15, 0.3 * plan.plateau_time)
        rows = []
        for i in range(2 * n + 1):
            dv = plan.plateau_velocity(i) - plan.plateau_velocity(i - 1)
            # between two moving plateaus only: the start from rest and the stop end stuck, where the friction
            # is the unknown holding torque, and the slow reversal passes through it
            if i in (0, n, 2 * n) or abs(dv) < 0.05 * plan.max_velocity:
                continue
            ta = plan.step_start(i) - 0.2
            a, b = plan.plateau(i)
            tb = a + 0.5 * (b - a)
            va = (self._velocity(self.th_l, ta - h, ta + h), self._velocity(self.th_r, ta - h, ta + h))
            vb = (self._velocity(self.th_l, tb - h, tb + h), self._velocity(self.th_r, tb - h, tb + h))
            rows.append((i, self.mask(ta, tb), vb[0] - va[0], vb[1] - va[1]))

        def solve(p: np.ndarray, jr: float) -> tuple[float, np.ndarray, np.ndarray]:
            integrand = np.where(self.sliding, self.u - self.fhat(self.w_s, p), 0.0)
            z = np.array([integrand[m].sum() * self.T - jr * dvr for _, m, _, dvr in rows])
            x = np.array([dvl for _, _, dvl, _ in rows])
            return float(z @ x / (x @ x)), z, x

        # the simulated reducer's momentum responds as (J_r + h*alpha2)*dv under implicit damping (see reducer_side)
        jr = self.jr.value + self.implicit_h * float(self.fric_p[2])
        jl, z, x = solve(self.fric_p, jr)
        r = z - jl * x
        m = x.size
        var = float(r @ r / (m - 1) / (x @ x))
        var += self._propagate(lambda p: solve(p, jr)[0], self.fric_p, self.fric_cov)
        hj = 1e-4 * max(abs(jr), 1e-6)
        dj = (solve(self.fric_p, jr + hj)[0] - solve(self.fric_p, jr - hj)[0]) / (2 * hj)
        var += dj * dj * self.jr_var
        self.diag["load_inertia"] = {"steps": [i for i, *_ in rows], "dv_load": x, "impulse_net": z,
                                     "per_step": z / x}
        self.jl = Estimate(jl, t_interval(jl, math.sqrt(var), m - 1)).check("load inertia")

    def check_oscillation_inside_play(self) -> None:
        """Mark J_r undetermined unless the oscillation provably stayed off both flanks.

        J_r comes from u = J_r*theta_r'' + F(w_r), true only while the load floats: the measured
        deflection theta_load - theta_r over the oscillation must stay inside delta0 +- j0 (j0's lower
        95 % bound). When the play is not determined there is nothing to check against."""
        if not self.jr.determined:
            return
        a, b = self.plan.oscillation
        m = self.mask(a, b)
        d = self.th_l[m] - self.th_r[m]
        if not self.half_width.determined:
            self.jr.determined = False
            self.jr.reason = ("reducer-side inertia: the play is not determined, so nothing shows that the "
                              "oscillation stayed inside it (the load floating)")
            return
        reach = float(np.max(np.abs(d - self.delta0)))
        self.diag["reducer_side_inertia"]["deflection_reach"] = reach
        if reach >= self.half_width.ci95[0]:
            self.jr.determined = False
            self.jr.reason = (f"reducer-side inertia: the oscillation reached {reach:.3g} rad from the play's centre, "
                              f"not inside the half-width {self.half_width.value:.3g} rad (the load was hit); lower "
                              "controller.identification.gap_amplitude")

    def run(self) -> Identified:
        self.friction()
        self.reducer_side()
        self.backlash()
        self.load()
        self.check_oscillation_inside_play()
        reflected = self.count * self.rotor_nominal * self.gear ** 2
        g = self.jr.value - reflected
        gear_est = Estimate(g, (self.jr.ci95[0] - reflected, self.jr.ci95[1] - reflected), self.jr.determined,
                            self.jr.reason, extra={"quantity": "output gear only = reducer-side inertia - count*"
                                                   "nominal rotor_inertia*gear_ratio^2", "reflected_rotors": reflected})
        if gear_est.determined and not g > 0:
            gear_est.determined = False
            gear_est.reason = (f"output gear inertia: the reducer-side inertia {self.jr.value:.4g} is not above the "
                               f"nominal rotors' reflected {reflected:.4g} kg*m^2")
        return Identified(self.coulomb, self.stiction, self.viscous, self.stribeck, self.half_width, self.stiffness,
                          self.jl, self.jr, gear_est, self.diag)
