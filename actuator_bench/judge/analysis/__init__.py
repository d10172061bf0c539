"""What the loop of a scenario will do, predicted without running it: linear loops, margins, limit cycles.

Units SI; angles [rad], torques [N*m] on the reducer output shaft, frequencies [Hz] where a name
says ``_hz``, else [rad/s].

The model (:func:`two_mass_of`)
    Reducer side J1 = reducer inertia + count*rotor_inertia*gear_ratio^2 with the viscous friction
    alpha2 on it (where eq (2) acts) and the drive torque u; load J2; the backlash between them, in
    contact a spring K (and the contact damping D, 0 by default), in the play nothing:

        J1 theta1'' = u - alpha2 theta1' + C,   J2 theta2'' = -C,   dtheta = theta2 - theta1,
        C = K dtheta + D dtheta'   (contact, the offset K*j0 dropped)      or  C = 0 (in the play).

    The rigid model is J = J1 + J2 with alpha2. Coulomb friction, stiction and the Stribeck term do
    not enter the linear model: while the reducer slides they are a constant (plus the viscous
    part); see the describing functions below for what they do at velocity reversals.
    ``plant`` values come from ``sc.plant``, ``nominal`` values from ``sc.nominal`` (no contact
    damping, the drive's nameplate torque limit).

The controller (:func:`linear_controller`)
    The law the scenario's ``controller.kind`` runs, built from :func:`~actuator_bench.config.context.context_of` like
    the controller itself, as a discrete transfer function y -> -u (u = -C(z) y) on the load encoder
    reading y = theta2(t_k), sampled every control period T:

    * velocity v = backward difference of y, through the optional first-order filter
      ``sensors.velocity_filter_hz`` (alpha = 1 - exp(-2 pi f_c T)), exactly as :mod:`sensors`:
      V(z) = alpha (1 - z^-1)/T / (1 - (1 - alpha) z^-1);
    * PD: C = Kp + Kd V (``pd``, ``coulomb_ff``; ``pd_equiv`` with Kp + rho/r);
    * PID: C = Kp + Kd V + Ki T/(1 - z^-1) (the integral includes the current sample, as
      :class:`~actuator_bench.control.kinds.pid.PIDFF`); its anti-windup and clip act only at the drive limit, where the
      saturation describing function takes over;
    * eq (46) correction (``paper_smooth``, ``paper_smooth_w``, ``paper``): phi_k = E phi_{k-1} - rho G e_k
      with E = exp(-r T), G = (1 - E)/r, r = ``controller.observer.lambda_over_theta_s`` (the
      observer's exact hold-equivalent step): C += rho G / (1 - E z^-1);
    * ``paper`` feeds alpha2_nominal * v back through F_hat: C -= alpha2 V (it cancels the plant's
      viscous damping).

    The friction feed-forward of the reference (``coulomb_ff``, ``pid_ff``, the nominal part of
    mu_hat in ``paper_smooth``) and I*theta_dd_d are exogenous inputs: they do not change the loop.
    Left out, and said so in the result: the literal ``paper``'s resets of mu_hat (nominal part and
    correction) at every sign change of the measured velocity - a relay on the differentiated
    encoder that switches the loop between the PD and the PD + correction, which no linear model
    shows - and -w_hat (``paper``, ``paper_smooth_w``), a torque of at most K*j_hat that switches
    with the direct/reverse mode. For ``paper`` the verdict is therefore conservative: ``stable`` is
    never true for it.

The control period (sampled-data loop)
    The runner measures at t_k and applies the command over [t_k, t_k + T) (zero-order hold, no
    computation delay; ``compute_delay`` adds whole periods of delay if a bench has one). The
    linear loops are discretised exactly: the mechanics with a ZOH (``control.c2d``), the
    controller already discrete. Stability = closed-loop poles inside the unit circle; the margins
    are those of L(z) = C(z) P(z) broken at the plant input (``control.stability_margins``).

Sensor quantisation and noise: noise only, not in the linear model (an encoder count is a bounded
error of the measured angle; the velocity filter sets how much of it reaches u).

Describing functions (:func:`limit_cycles`)
    The nonlinearity is cut out where it sits, between reducer and load: input dtheta, output C.
    With the controller closed around the free two-mass model (no spring) the linear part is
    G(jw) = -dtheta/C; the dead zone of half-width j0 and slope K (with the contact damping D,
    gated the same way) has the describing function N(A) = (K + jwD) n(j0/A),

        n(r) = 1 - (2/pi) (asin r + r sqrt(1 - r^2))   (A > j0; 0 below),

    and the torque limit L on the command (``saturation_df``) scales the controller by
    n_s(B) = (2/pi)(asin(L/B) + (L/B) sqrt(1 - (L/B)^2)) for a command amplitude B > L. B follows
    from A and w (the load moves with C alone: theta2 = C/(J2 w^2), B = |H(jw)| |theta2|), so the
    harmonic balance 1 + N(A) G(jw; n_s) = 0 is a function of (A, w) only; a solution is a
    predicted limit cycle if it is stable by the Loeb criterion
    (dX/dA dY/dw - dX/dw dY/dA > 0 for 1 + N G = X + jY). The sampled controller enters through its
    frequency response C(e^{jwT}) times the ZOH (1 - e^{-jwT})/(jwT) (aliasing neglected: the limit
    cycles found are below a tenth of the Nyquist frequency). The contact loop being unstable and no
    stable amplitude found is reported as unbounded growth.

The paper's eq (43)-(50) (:func:`eq47_analysis`)
    The corrected A of eq (47), its eigenvalues and the Lyapunov matrix of eq (48): the paper's
    error model, kept for the equation map (docs/paper.md). It is block-triangular and Hurwitz for
    any Kp, Kd > 0, so it says nothing about the loop's stability; :func:`spr_obstruction` shows
    why the step (49)->(50) cannot hold.

The package: :mod:`.model` (the two-mass mechanics, the controller's linear part from its kind),
:mod:`.loops` (loops, poles, margins), :mod:`.describing` (describing functions, harmonic balance),
:mod:`.report` (the verdict, the summary, the measured oscillation, JSON), :mod:`.eq47` (eq (43)-(50)).

Example
-------
>>> from actuator_bench.config.scenario import load_scenario
>>> out = analyze(load_scenario("paper_simulation"))
>>> out["kind"], out["stable"], out["plant"]["limit_cycle"]["predicted"]
('pd', True, False)
"""

from __future__ import annotations

from .describing import (
    HarmonicBalance,
    biased_dead_zone_df,
    coulomb_df,
    dead_zone_df,
    limit_cycles,
    saturation_df,
)
from .eq47 import closed_loop_matrices, correction_loop_poly, eq47_analysis, lyapunov, spr_obstruction
from .loops import (
    CROSSOVER_GRID,
    MARGIN_CHECK_RTOL,
    MARGIN_KEYS,
    PHASE_CHECK_DEG,
    UNIT_CIRCLE_TOL,
    grid_crossings,
    loop_margins,
    loop_summary,
    loop_transfer,
    margins_of,
    unit_circle_poles,
)
from .model import LinearController, TwoMass, linear_controller, mechanics, two_mass_of, velocity_estimator
from .report import analyze, analyze_model, jsonable, measured_oscillation, predicted_cycle, reference_cases, summary_lines

__all__ = [
    "TwoMass", "two_mass_of", "mechanics", "LinearController", "velocity_estimator", "linear_controller",
    "loop_transfer", "unit_circle_poles", "grid_crossings", "margins_of", "loop_summary", "loop_margins",
    "MARGIN_KEYS", "UNIT_CIRCLE_TOL", "MARGIN_CHECK_RTOL", "PHASE_CHECK_DEG", "CROSSOVER_GRID",
    "dead_zone_df", "saturation_df", "biased_dead_zone_df", "coulomb_df", "HarmonicBalance", "limit_cycles",
    "predicted_cycle", "analyze_model", "reference_cases", "analyze", "summary_lines", "measured_oscillation",
    "jsonable", "closed_loop_matrices", "lyapunov", "correction_loop_poly", "spr_obstruction", "eq47_analysis",
]
