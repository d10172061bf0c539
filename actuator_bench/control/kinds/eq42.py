"""Eq (42) with the paper's observers: kinds ``paper``, ``paper_smooth``, ``paper_smooth_w``; and ``pd_equiv``.

U = -Kp*e - Kd*e_dot + use_f*F_hat - use_w*w_hat + I*theta_dd_d with the friction observer mu_hat
(eq 19-20, the correction of eq 46), the dead-zone observer j_hat (eq 22) and the transmitted-torque
estimate w_hat (eq 25/34) of :mod:`actuator_bench.control.observers`. The three kinds differ in their
structural choices (:data:`EQ42_VARIANTS`, each overridden by ``controller.eq42.*``): ``paper`` is
eq (42) as written, ``paper_smooth`` corrected where the literal form fails on this plant (docs/paper.md
and the ablation of docs/controllers.md), ``paper_smooth_w`` that with -w_hat applied. ``pd_equiv`` is
the PD with the static proportional gain their correction loop adds (no friction model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ...errors import ScenarioError
from ...fields import DBL_MAX, DBL_MIN, param
from ..base import PD_KEYS, ControllerContext, Kind, LinearLaw, Term, Tunable
from ..observers import DeadZoneObserver, FrictionObserver, TransmittedTorqueObserver
from ..sensors import Measurement
from .pd import PD, PD_TUNABLE

__all__ = ["ObserverGains", "Eq42Options", "Eq42", "Paper", "PaperSmooth", "PaperSmoothW", "PDEquiv", "EQ42_VARIANTS",
           "SIGNAL_NAMES", "PAPER_FAMILY", "correction_equivalent_gain", "PAPER_KIND", "PAPER_SMOOTH_KIND", "PAPER_SMOOTH_W_KIND",
           "PD_EQUIV_KIND"]

#: the family of the paper's method (what "with compensation" means in the paper's figures)
PAPER_FAMILY = "eq42"
#: the internal signals of the eq (42) kinds: F_hat [N*m], mu_hat [N*m/rad^3], j_hat [rad], w_hat [N*m]
SIGNAL_NAMES: tuple[str, ...] = ("friction_hat", "mu_hat", "j_hat", "w_hat")


# ---- their gains sections (controller.observer, controller.eq42)


@dataclass(frozen=True)
class ObserverGains:
    """Gains of the observers of section III (what the controller's designer chose, not model beliefs)."""

    lambda_over_theta_s: float = param(10.0, "1/s", "lambda/|theta_dot_s| of eq (17)-(19), decay rate of mu_hat [paper]", gt=0)
    rho: float = param(1000.0, "N*m/(rad*s)",
                       "correction gain of eq (46) expressed on F_hat: the paper's rho times pi*b*a^2/2 (0 = off)",
                       ge=0)
    b: float | None = param(None, "rad", "b of eq (6)/(20) (default 2*a/pi: F_hat = breakaway at rest, see docs/paper.md)", gt=0,
                            optional=True)
    k: float = param(50.0, "1/s^2", "correction gain k of eq (22) on the dead-zone magnitude observer", ge=0)
    theta0: float = param(1.0, "rad", "|theta_0| of eq (21)-(22): sets the decay rate alpha2*|theta0|/I of j_hat_dot", gt=0)
    gamma: float = param(20.0, "1/rad", "gamma of eq (4)/(25)/(34) [paper]", gt=0)
    sigma0: float = param(1.0e4, "N*m/rad", "sigma0 of eq (5), contact stiffness: a = alpha0/sigma0 [paper]", gt=0)
    velocity_deadband: float = param(0.02, "rad/s", "below this |omega| the friction sign follows the reference velocity "
                                                    "(eq42.sign_source deadband: paper_smooth, paper_smooth_w)", ge=0)



@dataclass(frozen=True)
class Eq42Options:
    """The structural choices of the eq (42) variants, to study them one at a time (null = the kind's own choice).

    ``paper`` is measured / measured / false / error; ``paper_smooth`` and ``paper_smooth_w`` are
    deadband / reference / true / gap (see :class:`Eq42` and the ablation of docs/controllers.md).
    """

    sign_source: str | None = param(None, "-", "sign(theta_dot) of eq (19): measured (encoder-differentiated load velocity), "
                                               "deadband (measured above observer.velocity_deadband, the reference's below) "
                                               "or reference", choices=("measured", "deadband", "reference"), optional=True)
    viscous_source: str | None = param(None, "-", "velocity of the alpha2*theta_dot term of eq (20): measured or reference",
                                       choices=("measured", "reference"), optional=True)
    keep_correction: bool | None = param(None, "-", "the correction -rho*e of eq (46) survives the reset of mu_hat at a velocity "
                                                    "sign change", optional=True)
    dz_excitation: str | None = param(None, "-", "what drives eq (22): error (the tracking error e, as written) or gap "
                                                 "(|dtheta_meas| - j_hat)", choices=("error", "gap"), optional=True)



# ---- the law


def correction_equivalent_gain(rho: float, rate: float) -> float:
    """The static proportional gain of the eq (46) correction loop: rho/rate [N*m/rad].

    On F_hat the correction obeys phi_dot = -rate*phi - rho*e (``controllers.Eq42`` with
    keep_correction), i.e. phi = -rho/(s + rate) * e: below ``rate`` [1/s] it is a proportional
    term -(rho/rate)*e, a low-pass of the error added to Kp.

    >>> correction_equivalent_gain(1000.0, 10.0)
    100.0
    """
    return rho / rate



class Eq42(PD):
    """Eq (42) with observers: U = -Kp*e - Kd*e_dot + use_f*F_hat - use_w*w_hat + I*theta_dd_d.

    The observers get measurements only (see :mod:`actuator_bench.control.observers`) and nominal values.
    Options (set by the registered variants, each documented at its factory):

    ``sign_source``
        how sign(theta_dot) of eq (19) is taken: ``"measured"`` (sign of the encoder-differentiated
        load velocity, the paper as written), ``"deadband"`` (the measured sign while
        |omega_load_meas| >= ``deadband``, the reference velocity's sign below it) or ``"reference"``.
    ``viscous_source``
        velocity of the alpha2*theta_dot term of eq (20): ``"measured"`` or ``"reference"``.
    ``dz_excitation``
        what drives eq (22): ``"error"`` (the position error e, as written) or ``"gap"``
        (|dtheta_meas| - j_hat).

    These three and ``keep_correction`` are structural (one value per stacked batch); the gains,
    the observer parameters and the switches ``use_friction_hat``/``use_w_hat`` (0.0/1.0
    multipliers ``use_f``/``use_w``; ``apply_w_hat=False`` forces ``use_w`` = 0) may differ.
    """

    __slots__ = ("use_f", "use_w", "gear", "dt", "sign_source", "viscous_source", "dz_gap", "deadband",
                 "fo", "dz", "tt", "f_hat", "w_hat")
    _STRUCT = ("sign_source", "viscous_source", "dz_gap")
    #: the variants (Paper, PaperSmooth, PaperSmoothW) differ only in their construction: they stack together
    _STACK_BASE = True
    SIGNAL_NAMES: tuple[str, ...] = SIGNAL_NAMES

    def __init__(self, ctx: ControllerContext, *, sign_source: str = "measured", viscous_source: str = "measured",
                 dz_excitation: str = "error", keep_correction: bool = False, apply_w_hat: bool = True) -> None:
        if sign_source not in ("measured", "deadband", "reference"):
            raise ValueError(f"Eq42: sign_source must be measured, deadband or reference, got {sign_source!r}")
        if viscous_source not in ("measured", "reference"):
            raise ValueError(f"Eq42: viscous_source must be measured or reference, got {viscous_source!r}")
        if dz_excitation not in ("error", "gap"):
            raise ValueError(f"Eq42: dz_excitation must be error or gap, got {dz_excitation!r}")
        super().__init__(ctx.kp, ctx.kd, ctx.feedforward_inertia)
        c = ctx.controller
        o = ctx.section(ObserverGains)
        nom = ctx.nominal
        self.use_f = 1.0 if c.use_friction_hat else 0.0
        self.use_w = 1.0 if (c.use_w_hat and apply_w_hat) else 0.0
        self.gear = ctx.gear_ratio
        self.dt = ctx.control_period
        self.sign_source = sign_source
        self.viscous_source = viscous_source
        self.dz_gap = dz_excitation == "gap"
        self.deadband = o.velocity_deadband
        f = nom.friction
        self.fo = FrictionObserver(f.coulomb, f.stiction, f.viscous, o.sigma0, o.lambda_over_theta_s, o.b, o.rho,
                                   keep_correction)
        self.dz = DeadZoneObserver(f.viscous, o.theta0, nom.load_inertia, o.k, nom.backlash.half_width)
        self.tt = TransmittedTorqueObserver(nom.backlash.stiffness, o.gamma)
        self.f_hat = 0.0
        self.w_hat = 0.0

    def update(self, meas: Measurement) -> Any:
        op = self.op
        w_meas = meas.omega_load
        w_ref = meas.omega_ref
        u = self.pd_law(meas)
        e = self.e
        dt = self.dt
        # --- friction observer, eq (19)/(46)/(20): sign(theta_dot) by the variant's rule
        if self.sign_source == "measured":
            s = op.sign(w_meas)
        elif self.sign_source == "reference":
            s = op.sign(w_ref)
        else:   # deadband: the measured sign while |measured| >= deadband, the reference's below it
            s = op.sign(op.where(abs(w_meas) >= self.deadband, w_meas, w_ref))
        f_hat = self.fo.update(s, w_ref if self.viscous_source == "reference" else w_meas, e, dt)
        # --- dead zone and transmitted torque, eq (22) and (25)/(34), from the two encoders
        gear = self.gear
        dth = meas.theta_load - meas.theta_motor / gear
        j_hat = self.dz.update(abs(dth), dt, True) if self.dz_gap else self.dz.update(e, dt)
        w_hat = self.tt.update(dth, w_meas - meas.omega_motor / gear, j_hat, dt)
        self.f_hat = f_hat
        self.w_hat = w_hat
        self.u = u + self.use_f * f_hat - self.use_w * w_hat
        return self.u

    def signal_values(self) -> tuple[Any, ...]:
        return (self.f_hat, self.fo.mu_hat, self.dz.j, self.w_hat)
    @classmethod
    def from_context(cls, ctx: ControllerContext) -> Eq42:
        """The variant's choices (:attr:`OWN`), each replaced by ``controller.eq42.*`` where that is set."""
        opts = dict(cls.OWN)
        given_all = ctx.section(Eq42Options)
        for name in opts:
            given = getattr(given_all, name)
            if given is not None:
                opts[name] = given
        return cls(ctx, apply_w_hat=cls.APPLY_W_HAT, **opts)

    #: the variant's own structural choices (``controller.eq42.*`` null) and whether -w_hat may be applied
    OWN: dict[str, Any] = {}
    APPLY_W_HAT = True


#: the structural choices of the literal eq (42) and of the corrected variants
_LITERAL: dict[str, Any] = dict(sign_source="measured", viscous_source="measured", keep_correction=False,
                                dz_excitation="error")
_SMOOTH: dict[str, Any] = dict(sign_source="deadband", viscous_source="reference", keep_correction=True,
                               dz_excitation="gap")


class Paper(Eq42):
    """``paper``: eq (42) as written: sign(theta_dot) and alpha2*theta_dot from the measured load velocity,
    eq (22) driven by the position error e, w_hat of eq (25)/(34) subtracted."""

    __slots__ = ()
    OWN = _LITERAL
    APPLY_W_HAT = True


class PaperSmooth(Eq42):
    """``paper_smooth``: eq (42) corrected where the literal form fails on this plant (see docs/paper.md and the ablation
    of docs/controllers.md):

    1. sign(theta_dot) of eq (19): the measured sign while |omega_load_meas| >= observer.velocity_deadband,
       the reference velocity's sign below it. The literal sign of the differentiated load angle
       flips on every stick, backlash bounce or noise count near a reversal; each flip resets
       mu_hat (eq 19's initial condition) and swings F_hat by 2x the breakaway.
    2. alpha2*theta_dot of eq (20) from the reference velocity: the measured-velocity form cancels
       the plant's own viscous damping (positive feedback).
    3. the correction -rho*e of eq (46) survives velocity reversals (only the nominal part of
       mu_hat is re-initialised), so it acts as the leaky integral the Lyapunov argument asks for.
    4. -w_hat of eq (42) is not applied (the observers still run and are recorded); variant
       ``paper_smooth_w`` keeps it.
    The dead-zone observer is driven by the measured gap |dtheta_meas| - j_hat instead of e.
    """

    __slots__ = ()
    OWN = _SMOOTH
    APPLY_W_HAT = False


class PaperSmoothW(Eq42):
    """``paper_smooth_w``: ``paper_smooth`` with the -w_hat term of eq (42) applied (``controller.use_w_hat``), to
    measure what it does."""

    __slots__ = ()
    OWN = _SMOOTH
    APPLY_W_HAT = True


class PDEquiv(PD):
    """``pd_equiv``: PD with Kp + rho/rate, the proportional gain ``paper_smooth``'s correction loop adds (no friction
    model)."""

    __slots__ = ()

    @classmethod
    def from_context(cls, ctx: ControllerContext) -> PDEquiv:
        o = ctx.section(ObserverGains)
        return cls(ctx.kp + correction_equivalent_gain(o.rho, o.lambda_over_theta_s), ctx.kd, ctx.feedforward_inertia)


# ---- the checks of a scenario for these kinds


def _check_eq42(ctx: ControllerContext) -> None:
    """The friction observer's b needs alpha0 > 0 (or b given); its constants are finite, nonzero doubles."""
    o = ctx.section(ObserverGains)
    fr = ctx.nominal.friction
    if o.b is None and not fr.coulomb > 0:
        raise ScenarioError("nominal.friction.coulomb", fr.coulomb,
                            f"> 0 for controller.kind {ctx.controller.kind}: its friction observer derives b = 2*a/pi from "
                            "a = alpha0/sigma0 (or set controller.observer.b)")
    _check_observer_range(o, fr.coulomb, fr.breakaway)


def _check_observer_range(o: ObserverGains, alpha0: float, breakaway: float) -> None:
    """The eq (19)-(20) observer's constants are finite, nonzero doubles: a = alpha0/sigma0, a^3,
    breakaway/a^3 (mu_hat at rest), the gain pi*b*a^2/2 and rho over it (observers.FrictionObserver)."""
    if alpha0 > 0:
        a = alpha0 / o.sigma0
        a_lo = max(DBL_MIN, breakaway / DBL_MAX) ** (1.0 / 3.0) * (1.0 + 1e-12)
        a_hi = DBL_MAX ** (1.0 / 3.0) * (1.0 - 1e-12)
        if not a_lo <= a <= a_hi:
            raise ScenarioError("controller.observer.sigma0", o.sigma0,
                                f"in [{alpha0 / a_hi:.4g}, {alpha0 / a_lo:.4g}] N*m/rad with nominal.friction.coulomb = "
                                f"{alpha0:g} N*m (a = alpha0/sigma0, a^3 and breakaway/a^3 of eq (19) must be finite, "
                                "nonzero doubles)")
        b = o.b if o.b is not None else 2.0 * a / math.pi
        per_b = 0.5 * math.pi * a * a            # the gain pi*b*a^2/2 per unit b
        gain = per_b * b
        why = f"(F_hat's gain pi*b*a^2/2, a = alpha0/sigma0 = {a:.4g} rad, must be a finite nonzero double, and rho/gain finite)"
        if o.b is not None and not (DBL_MIN <= gain <= DBL_MAX and o.rho <= gain * DBL_MAX):
            lo = max(DBL_MIN, o.rho / DBL_MAX) / per_b
            raise ScenarioError("controller.observer.b", o.b, f"in [{lo:.4g}, {min(DBL_MAX, DBL_MAX / per_b):.4g}] rad {why}")
        if not DBL_MIN <= gain <= DBL_MAX:   # the default b = 2a/pi: gain = a^3, inside the range checked above
            raise ScenarioError("controller.observer.sigma0", o.sigma0, f"a value that keeps the gain {gain:.4g} {why}")
        if not o.rho <= gain * DBL_MAX:
            raise ScenarioError("controller.observer.rho", o.rho, f"<= {gain * DBL_MAX:.4g} N*m/(rad*s) {why}")


# ---- the linear part (judge.analysis)


def _eq42_linear(ctx: ControllerContext) -> LinearLaw:
    """PD + the eq (46) correction rho/(s + r) on F_hat (its exact held-input step); ``paper``: -alpha2_nominal*v too.

    phi_k = E phi_{k-1} - rho G e_k with E = exp(-r T), G = (1 - E)/r, r = lambda/|theta_dot_s|:
    phi = -rho G z/(z - E) e, u += phi, so C += rho G z/(z - E). Left out: the nominal part of F_hat
    (the reference's sign below the deadband: exogenous), the literal ``paper``'s resets at every sign
    change of the measured velocity (a relay, not a linear loop) and -w_hat (a bounded disturbance).
    """
    c = ctx.controller
    kind = c.kind
    o = ctx.section(ObserverGains)
    T = ctx.control_period
    kp, kd = ctx.kp, ctx.kd
    terms = [Term("y", kp), Term("v", kd)]
    gains: dict[str, float] = {"kp": kp, "kd": kd}
    names = ["Kp", "Kd*v"]
    left: list[str] = []
    literal = kind == PAPER_KIND.name
    if c.use_friction_hat:
        r = o.lambda_over_theta_s
        E = math.exp(-r * T)
        G = (1.0 - E) / r
        terms.append(Term("filter", None, (o.rho * G, 0.0), (1.0, -E)))
        gains.update({"rho": o.rho, "r": r})
        names.append("eq (46) correction rho/(s + r) on F_hat (held-input exact step)")
        if literal:
            terms.append(Term("v", -ctx.nominal.friction.viscous))
            gains["alpha2_measured"] = ctx.nominal.friction.viscous
            names.append("-alpha2_nominal*v (F_hat's viscous term on the measured velocity)")
            left.append("resets of mu_hat and of the correction at every sign change of the measured velocity "
                        "(a relay on the differentiated encoder: not a linear loop)")
        else:
            left.append("nominal friction part of F_hat (sign of the reference below the deadband: exogenous)")
    if kind != PAPER_SMOOTH_KIND.name and c.use_w_hat:
        left.append("-w_hat: a torque of at most K*j_hat switching with the direct/reverse mode (a bounded "
                    "disturbance for the loop; paper_smooth_w is judged on paper_smooth's loop)")
    # the literal paper's resets (with F_hat) and -w_hat are not in the model: not covered
    covered = not (literal and (c.use_friction_hat or c.use_w_hat))
    return LinearLaw(tuple(terms), gains, tuple(names), tuple(left), covered)


def _pd_equiv_linear(ctx: ControllerContext) -> LinearLaw:
    o = ctx.section(ObserverGains)
    kp_eq = ctx.kp + correction_equivalent_gain(o.rho, o.lambda_over_theta_s)
    return LinearLaw((Term("y", kp_eq), Term("v", ctx.kd)), {"kp": kp_eq, "kd": ctx.kd}, ("Kp + rho/r", "Kd*v"))


# ---- the kinds

#: what the eq (42) kinds read: the PD law's keys, the switches, every observer gain and structural choice
_EQ42_READS = PD_KEYS + ("use_friction_hat",) + tuple(f"observer.{n}" for n in ObserverGains.__dataclass_fields__) \
    + tuple(f"eq42.{n}" for n in Eq42Options.__dataclass_fields__)
_SECTIONS: tuple[tuple[str, type], ...] = (("observer", ObserverGains), ("eq42", Eq42Options))
#: the velocity deadband is read only with the friction sign from a deadband
_CONDITIONAL = {"observer.velocity_deadband": ("eq42.sign_source", "deadband")}
#: Kp, Kd and the correction loop's rho (0 = off is the edge: log from 10) and rate lambda/|theta_dot_s|
_TUNABLE = PD_TUNABLE + (Tunable("observer.rho", 10.0, 1.0e4, True), Tunable("observer.lambda_over_theta_s", 1.0, 100.0, True))


def _kind(name: str, cls: type[Eq42], law: str, w_hat: bool) -> Kind:
    return Kind(name=name, controller=cls, family=PAPER_FAMILY, reads=_EQ42_READS + (("use_w_hat",) if w_hat else ()),
                sections=_SECTIONS, linear=_eq42_linear,
                structure={f"eq42.{k}": v for k, v in cls.OWN.items()}, conditional=_CONDITIONAL, check=_check_eq42,
                tunable=_TUNABLE, eq47=True, law=law)


PAPER_KIND = _kind("paper", Paper, "eq (42) as written: friction observer mu_hat (eq 19 + correction -rho*e of eq 46, F_hat "
                   "of eq 20), dead-zone observer j_hat (eq 22 + k*e), w_hat of eq (25)/(34)", True)
PAPER_SMOOTH_KIND = _kind("paper_smooth", PaperSmooth, "corrected: sign of theta_dot from the reference below a deadband, "
                          "viscous term on theta_dot_d, correction kept across reversals, j_hat driven by the measured gap, "
                          "-w_hat not applied", False)
PAPER_SMOOTH_W_KIND = _kind("paper_smooth_w", PaperSmoothW, "paper_smooth with -w_hat applied", True)
PD_EQUIV_KIND = Kind(
    name="pd_equiv", controller=PDEquiv, family="pd", reads=PD_KEYS + ("observer.lambda_over_theta_s", "observer.rho"),
    sections=(("observer", ObserverGains),), linear=_pd_equiv_linear, tunable=_TUNABLE,
    law="PD with Kp + rho/(lambda/|theta_dot_s|): the static proportional gain paper_smooth's correction loop adds, "
        "without any friction model")

#: the structural choices of each eq (42) variant (``controller.eq42.*`` overrides them one by one)
EQ42_VARIANTS: dict[str, dict[str, Any]] = {k.name: dict(k.controller.OWN) for k in  # type: ignore[union-attr]
                                            (PAPER_KIND, PAPER_SMOOTH_KIND, PAPER_SMOOTH_W_KIND)}
