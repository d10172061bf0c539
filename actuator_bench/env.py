"""A Gymnasium environment of a scenario: one step per control period, the action an output-shaft torque.

``ActuatorEnv(scenario)`` runs the scenario's plant, sensors and reference through the same control
steps as ``actuator-bench run`` (:func:`actuator_bench.runs.runner.control_steps`, which
:func:`~actuator_bench.runs.runner.step_loop` runs with the controller's ``update``: here, without one,
the steps yield each measurement and are sent the agent's action, one control period per
:meth:`ActuatorEnv.step`), and judges the episode like any run
(:meth:`actuator_bench.runs.runner.PreparedRun.result`). Needs the optional dependency ``gymnasium``
(``pip install 'actuator-bench[gym]'``). The user's guide is ``docs/api.md``, section 6.

* **Action**: the output-shaft torque [N*m] for the coming control period, a ``Box`` of shape (1,)
  within +-the drive's total torque limit (``plant.torque_limit_output``). It is applied as any
  controller's command: split over the motors, each clipped at its limit (a value outside the box
  is clipped so, not refused).
* **Observation**: the measurement fields in the order of :attr:`ActuatorEnv.observation_names`
  (float64; time [s], reference [rad, rad/s, rad/s^2], encoder readings [rad; theta_motor on the
  motor shaft] and their differentiated velocities [rad/s]): what a controller sees, nothing else.
* **Reward**: -e^2 * T [rad^2*s] with e = theta_load - theta_ref the *measured* tracking error at
  t_{k+1}, the observation the step returns, and T the control period: the episode's return is
  -T * sum_{k=1..n} e_meas(t_k)^2.
* **Episode**: the scenario's duration, n = ``sim.n_control`` steps; the n-th step is *truncated*
  (a time limit; the task itself has no end). A divergence of the physics *terminates* it (the
  observation returned is the last valid one, the reward that of its error). ``info`` is empty
  during an episode; on its last step ``info["metrics"]`` holds the run's metrics and verdict
  (``acceptable``, ``violations``), the only truth the environment hands out, and
  :attr:`ActuatorEnv.result` the judged run (traces, ``write(dir)``).
* ``reset(seed=s)`` runs the episode with the sensor-noise seed ``sim.seed = s`` (the scenario's own
  seed reproduces ``actuator-bench run``); ``reset()`` without a seed draws the noise seed from the
  environment's generator (``np_random``), so successive episodes see new noise.
* A controller written for the bench runs in it unchanged: build it with :attr:`ActuatorEnv.context`
  and feed it :meth:`ActuatorEnv.measurement` of each observation.

**Normalised mode** (``normalize=True``; registered also as :data:`NORMALIZED_ENV_ID`) for learning
agents; the physics, the episode and its judging are those above, bit for bit. The scales are the
:class:`Normalization` of the scenario (:attr:`ActuatorEnv.normalization`), each from what a
controller may know (the nameplate, the nominal model, the reference), or given:

* **Action**: ``Box(-1, 1, (1,), float32)``, the torque ``a * L`` [N*m] with L the drive's total
  output-shaft torque limit of the nameplate (``context.torque_limit``); ``a`` beyond +-1 is clipped by
  the drive as above.
* **Observation**: float32, each measurement divided by its scale (:attr:`ActuatorEnv.observation_scale`):
  the time by the duration n*T (in [0, 1]); theta_ref, theta_load by the angle scale Theta, theta_motor by
  gear_ratio*Theta; omega_ref, omega_load by the velocity scale Omega, omega_motor by gear_ratio*Omega;
  alpha_ref by the acceleration scale. The reference entries lie in [-1, 1] by construction; the
  others in ``[-bound, bound]`` (``observation_bound``, 100 by default): a reading beyond it is
  **clipped** there, warned about (once per episode, naming the entry) and counted
  (:attr:`ActuatorEnv.clipped_observations`, ``info["clipped_observations"]`` on the last step).
* **Reward**: -(e/e_s)^2 [-] per step with e as above [rad] and e_s the error scale [rad] (the angle
  scale by default: an agent that does nothing on a sine earns about -0.5 per step).

Examples
--------
>>> env = ActuatorEnv("paper_simulation", overrides=["sim.duration=0.003"])
>>> obs, info = env.reset(seed=0)
>>> env.unwrapped.observation_names[:2], obs.shape, info
(('time', 'theta_ref'), (8,), {})
>>> for _ in range(3):
...     obs, reward, terminated, truncated, info = env.step([0.0])
>>> truncated, terminated, sorted(info)
(True, False, ['metrics'])
>>> env = ActuatorEnv("paper_simulation", overrides=["sim.duration=0.003"], normalize=True)
>>> env.action_space, env.observation_space.dtype, env.normalization.angle    # Theta: the sine's 3 rad
(Box(-1.0, 1.0, (1,), float32), dtype('float32'), 3.0)
>>> obs, info = env.reset(seed=0)
>>> float(env.step([0.25])[0][0]), round(env.normalization.torque * 0.25, 9)   # t_1/(n*T); a 45 N*m action
(0.3333333432674408, 45.0)
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import time as _time
import warnings
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec

from .api import Result, load_scenario
from .config.context import context_of
from .config.scenario import Scenario
from .control.base import ControllerContext
from .control.reference import ChirpReference, RampReference, Reference, SineReference, StepReference, TableReference, load_table
from .control.sensors import Measurement
from .runs.runner import LoopEnd, PreparedRun, plan_run

#: the id under which the environment is registered with Gymnasium (``gymnasium.make(ENV_ID, scenario=...)``)
ENV_ID = "actuator_bench/Actuator-v0"
#: the id of its normalised mode (``gymnasium.make(NORMALIZED_ENV_ID, scenario=...)`` is
#: ``gymnasium.make(ENV_ID, scenario=..., normalize=True)``)
NORMALIZED_ENV_ID = "actuator_bench/ActuatorNormalized-v0"
#: the default bound of the normalised observation's entries (in units of their scales) [-]
OBSERVATION_BOUND = 100.0


def reference_scales(ref: Reference, duration: float) -> tuple[float, float, float]:
    """Bounds of |theta_ref| [rad], |omega_ref| [rad/s], |alpha_ref| [rad/s^2] over [0, ``duration``] [s] from the
    reference's definition (0 where it has none: a step's speed, a ramp's acceleration).

    Sine: |offset| + |A|, |A|*w, |A|*w^2 (w = 2*pi*f); chirp: |offset| + |A|, |A|*w1, |A|*(w1^2 + 2*pi*|f1 - f0|/
    sweep_time) with w1 = 2*pi*max(f0, f1); step: max(|offset|, |offset + amplitude|), 0, 0; ramp: the larger of
    |offset| and |offset + slope*max(duration - start, 0)|, |slope|, 0; table: its largest |position| and |slope|
    between rows, 0. The sine's are its peaks (reached within
    a period), the chirp's upper bounds; none depends on the duration but the ramp's angle, so an episode
    shorter than the reference's period keeps the scales of a long one.

    >>> reference_scales(SineReference(amplitude=3.0, frequency=0.05), 2.0)   # doctest: +ELLIPSIS
    (3.0, 0.942477..., 0.296088...)
    """
    if isinstance(ref, SineReference):
        w = 2.0 * math.pi * ref.frequency
        return abs(ref.offset) + abs(ref.amplitude), abs(ref.amplitude) * w, abs(ref.amplitude) * w * w
    if isinstance(ref, ChirpReference):
        w1 = 2.0 * math.pi * max(ref.f0, ref.f1)
        dw = 2.0 * math.pi * abs(ref.f1 - ref.f0) / ref.sweep_time
        return abs(ref.offset) + abs(ref.amplitude), abs(ref.amplitude) * w1, abs(ref.amplitude) * (w1 * w1 + dw)
    if isinstance(ref, StepReference):
        return max(abs(ref.offset), abs(ref.offset + ref.amplitude)), 0.0, 0.0
    if isinstance(ref, RampReference):
        end = ref.offset + ref.slope * max(duration - ref.start, 0.0)
        return max(abs(ref.offset), abs(end)), abs(ref.slope), 0.0
    if isinstance(ref, TableReference):
        tt, qq = load_table(ref.file)
        return float(np.max(np.abs(qq))), float(np.max(np.abs(np.diff(qq) / np.diff(tt)))), 0.0
    raise TypeError(f"reference: unsupported kind {type(ref).__name__}")


def _check_scale(key: str, value: Any, unit: str) -> None:
    """Refuse anything but a finite real number > 0 (one line naming ``key``)."""
    if not (isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(float(value))
            and float(value) > 0):
        raise ValueError(f"{key}: expected a finite number > 0 [{unit}], got {value!r}")


def _s(unit: str, doc: str) -> Any:
    """A scale field: its unit and meaning (checked finite and > 0 by :class:`Normalization`)."""
    return field(metadata=dict(unit=unit, doc=doc, gt=0.0))


@dataclass(frozen=True)
class Normalization:
    """The scales of the environment's normalised mode, SI (each finite and > 0).

    Built by :meth:`of` from what a controller may know of a scenario: the drive's nameplate
    (torque limit, gear ratio), the nominal inertia and the reference's definition
    (:func:`reference_scales`: the task, known in advance), never the plant's truth.
    """

    torque: float = _s("N*m", "the torque of action +1: the drive's total output-shaft torque limit (nameplate)")
    time: float = _s("s", "the episode's duration n*T: the time entry t/(n*T) lies in [0, 1]")
    angle: float = _s("rad", "Theta: theta_ref and theta_load in units of it, theta_motor in units of gear_ratio*Theta; "
                      "default the reference's peak |theta_ref| (reference_scales)")
    velocity: float = _s("rad/s", "Omega: omega_ref and omega_load in units of it, omega_motor in units of "
                         "gear_ratio*Omega; default the reference's peak |omega_ref|, else (a step) "
                         "sqrt(Theta*L/J), the peak speed of a rest-to-rest move over Theta at the full torque L on "
                         "the nominal inertia J")
    acceleration: float = _s("rad/s^2", "alpha_ref in units of it; default the reference's peak |alpha_ref|, "
                             "else (a step, a ramp) Omega^2/Theta")
    error: float = _s("rad", "e_s of the reward -(e/e_s)^2; default Theta")
    gear_ratio: float = _s("-", "the nameplate's gear ratio (motor shaft angle per output shaft angle)")
    bound: float = _s("-", "|obs_i| of the entries other than the time is clipped at it (in units of their scales)")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check_scale(f.name, getattr(self, f.name), f.metadata["unit"])

    @classmethod
    def of(cls, sc: Scenario, *, angle: float | None = None, velocity: float | None = None,
           acceleration: float | None = None, error: float | None = None,
           bound: float = OBSERVATION_BOUND) -> Normalization:
        """The scales of scenario ``sc``: each given one as given, the others derived (field docs).

        Raises ``ValueError`` (naming ``angle_scale``) when the reference's angle bound is 0 (a reference
        that is 0 throughout) and no angle scale is given: no angle scale follows from it then.
        """
        for key, value, unit in (("angle_scale", angle, "rad"), ("velocity_scale", velocity, "rad/s"),
                                 ("acceleration_scale", acceleration, "rad/s^2"), ("error_scale", error, "rad"),
                                 ("observation_bound", bound, "-")):
            if value is not None:
                _check_scale(key, value, unit)
        ctx = context_of(sc)
        n, T = sc.sim.n_control, sc.sim.control_period
        ref_angle, ref_velocity, ref_acceleration = reference_scales(sc.reference, n * T)
        if angle is None:
            angle = ref_angle
            if not angle > 0:
                raise ValueError("angle_scale: expected a given angle scale [rad] (the reference is 0 throughout, "
                                 "so none follows from it), got None")
        if velocity is None:
            velocity = ref_velocity if ref_velocity > 0 else math.sqrt(angle * ctx.torque_limit / ctx.total_inertia)
        if acceleration is None:
            acceleration = ref_acceleration if ref_acceleration > 0 else velocity ** 2 / angle
        return cls(torque=ctx.torque_limit, time=n * T, angle=angle, velocity=velocity, acceleration=acceleration,
                   error=angle if error is None else error, gear_ratio=ctx.gear_ratio, bound=bound)

    def observation_scale(self) -> np.ndarray:
        """The scale of each entry of the observation (:attr:`ActuatorEnv.observation_names` order) [SI]."""
        N = self.gear_ratio
        return np.array([self.time, self.angle, self.velocity, self.acceleration, self.angle, N * self.angle,
                         self.velocity, N * self.velocity], dtype=np.float64)


class ActuatorEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """A scenario as a Gymnasium environment: one step per control period, the action an output-shaft torque.

    The action, observation, reward, episode and seeding are those of the module docstring. Its
    ``controller`` section is not used: the agent is the controller.

    Parameters
    ----------
    scenario : Scenario or str or pathlib.Path
        A :class:`~actuator_bench.config.scenario.Scenario`, or a built-in name or YAML path loaded with
        ``overrides``.
    overrides : sequence of str
        ``KEY=VALUE`` strings, as ``--set`` (only with a name or path).
    render_mode : None
        The environment does not render: None only.
    normalize : bool
        The normalised mode (module docstring), with the scales of :meth:`Normalization.of`.
    angle_scale, velocity_scale, acceleration_scale, error_scale : float, optional
        Replace the normalised mode's default scales: angle [rad], velocity [rad/s], acceleration
        [rad/s^2], tracking error [rad] (refused without ``normalize``).
    observation_bound : float, optional
        The normalised observations' bound [-] (100 by default; refused without ``normalize``).

    Attributes
    ----------
    scenario : Scenario
        The resolved scenario.
    torque_limit : float
        The action's bound: the drive's total torque limit on the output shaft [N*m].
    control_period : float
        One step, T [s].
    n_steps : int
        Steps in an episode (``sim.n_control``).
    action_space : gymnasium.spaces.Box
        ``Box(-torque_limit, torque_limit, (1,), float64)`` [N*m]; normalised mode
        ``Box(-1, 1, (1,), float32)`` [-].
    observation_space : gymnasium.spaces.Box
        The measurement fields of :attr:`observation_names`: [0, duration] for the time [s], the finite
        float64 range for the rest; normalised mode float32, [0, 1] for the time and
        ``[-observation_bound, observation_bound]`` for the rest [-].
    result : Result or None
        The judged run once an episode has ended (``traces``, ``metrics``, ``write(dir)``), else None.
    """

    metadata: dict[str, Any] = {"render_modes": []}
    #: the observation vector's entries, in order (units in the module docstring)
    observation_names: tuple[str, ...] = ("time", "theta_ref", "omega_ref", "alpha_ref", "theta_load", "theta_motor",
                                          "omega_load", "omega_motor")

    def __init__(self, scenario: Scenario | str | Path = "paper_simulation", overrides: Sequence[str] = (),
                 render_mode: str | None = None, *, normalize: bool = False, angle_scale: float | None = None,
                 velocity_scale: float | None = None, acceleration_scale: float | None = None,
                 error_scale: float | None = None, observation_bound: float | None = None) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode: expected None (this environment does not render), got {render_mode!r}")
        if not isinstance(normalize, bool | np.bool_):
            raise ValueError(f"normalize: expected True or False, got {normalize!r}")
        scales = {"angle_scale": angle_scale, "velocity_scale": velocity_scale,
                  "acceleration_scale": acceleration_scale, "error_scale": error_scale,
                  "observation_bound": observation_bound}
        given = {k: v for k, v in scales.items() if v is not None}
        if given and not normalize:
            key = next(iter(given))
            raise ValueError(f"{key}: expected None without normalize=True (a scale of the normalised mode), "
                             f"got {given[key]!r}")
        normalize = bool(normalize)
        self.render_mode = render_mode
        # how to make this environment again (gymnasium.make replaces it by the registered spec)
        kwargs: dict[str, Any] = {"scenario": scenario, "overrides": list(overrides)}
        if normalize:
            kwargs.update(normalize=True, **given)
        self.spec = EnvSpec(ENV_ID, entry_point=f"{__name__}:ActuatorEnv", kwargs=kwargs)
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, overrides)
        if isinstance(scenario, Scenario) and overrides:
            raise ValueError("overrides: expected none with a Scenario object (load_scenario applies them)")
        sc = self.scenario
        self.torque_limit = sc.plant.torque_limit_output     # [N*m] output shaft
        self.control_period = sc.sim.control_period          # [s]
        self.n_steps = sc.sim.n_control
        #: the scales of the normalised mode (None without it)
        self.normalization: Normalization | None = None
        #: the scale of each observation entry [SI] (ones without the normalised mode)
        self.observation_scale = np.ones(len(self.observation_names))
        #: observations of this episode with an entry clipped at the bound (normalised mode)
        self.clipped_observations = 0
        if normalize:
            nz = Normalization.of(sc, angle=angle_scale, velocity=velocity_scale, acceleration=acceleration_scale,
                                  error=error_scale,
                                  bound=OBSERVATION_BOUND if observation_bound is None else observation_bound)
            self.normalization = nz
            self.observation_scale = nz.observation_scale()
            self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
            high = np.full(len(self.observation_names), nz.bound, dtype=np.float32)
            low = -high
            low[0], high[0] = 0.0, 1.0                         # time / (n*T)
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        else:
            self.action_space = spaces.Box(-self.torque_limit, self.torque_limit, shape=(1,), dtype=np.float64)
            big = np.finfo(np.float64).max   # no physical bound: the finite float64 range (every finite reading is inside)
            low = np.full(len(self.observation_names), -big)
            high = np.full(len(self.observation_names), big)
            low[0], high[0] = 0.0, self.n_steps * self.control_period   # time [s]: t_0 .. t_n
            self.observation_space = spaces.Box(low, high, dtype=np.float64)
        self.result: Result | None = None
        self._run: PreparedRun | None = None
        self._steps: Generator[Measurement, Any, LoopEnd] | None = None
        self._k = 0                      # control steps done in this episode
        self._meas: Measurement | None = None
        self._obs = np.zeros(len(self.observation_names), dtype=self.observation_space.dtype)
        self._wall0 = 0.0
        self._warned = False             # the clipping warning of this episode was given

    @property
    def context(self) -> ControllerContext:
        """The controller context of the scenario (what a controller may know besides its measurements:
        ``params``, ``nominal``, ``control_period``, ...): build a controller for this environment with it."""
        return context_of(self.scenario)

    def measurement(self, obs: Any) -> Measurement:
        """An observation vector as the :class:`~actuator_bench.control.sensors.Measurement` a controller's
        ``update`` takes (its fields :attr:`observation_names`, Python floats). In the normalised mode the
        observation is scaled back (:attr:`observation_scale`): the reading to float32 precision, a
        clipped entry at its bound."""
        m = Measurement()
        values = np.asarray(obs, dtype=np.float64)
        if self.normalization is not None:
            values = values * self.observation_scale
        for name, value in zip(self.observation_names, values.tolist(), strict=True):
            setattr(m, name, value)
        return m

    def _observe(self, meas: Measurement) -> np.ndarray:
        raw = np.array([getattr(meas, name) for name in self.observation_names], dtype=np.float64)
        nz = self.normalization
        if nz is None:
            return raw
        x = raw / self.observation_scale
        out = np.abs(x) > nz.bound
        if out.any():
            self.clipped_observations += 1
            if not self._warned:
                self._warned = True
                i = int(np.flatnonzero(out)[0])
                warnings.warn(f"ActuatorEnv: {self.observation_names[i]} = {raw[i]:.6g} is {x[i]:.6g} scales "
                              f"({self.observation_scale[i]:.6g}), beyond the observation bound +-{nz.bound:g}: clipped "
                              f"there (counted in info['clipped_observations']; further clips of this episode "
                              f"are counted, not warned)", stacklevel=3)
            x = np.clip(x, -nz.bound, nz.bound)
        return x.astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode at t_0 with the plant at rest.

        Parameters
        ----------
        seed : int, optional
            The sensor-noise seed ``sim.seed`` of the episode (the scenario's own reproduces
            ``actuator-bench run``); None: drawn from the environment's generator ``np_random``.
        options : None
            No options are taken (a non-empty mapping raises ``ValueError``).

        Returns
        -------
        observation : numpy.ndarray
            The measurement at t_0 (float64, :attr:`observation_names`; SI).
        info : dict
            Empty.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"options: expected none, got {sorted(options)}")
        noise_seed = seed if seed is not None else int(self.np_random.integers(0, 2 ** 63 - 1))
        sc = dataclasses.replace(self.scenario, sim=dataclasses.replace(self.scenario.sim, seed=noise_seed))
        if self._steps is not None:
            self._steps.close()          # an episode left unfinished
        self._run = PreparedRun(plan_run(sc, external=True))
        self._steps = self._run.steps(_no_signals, final_sample=True)
        self._k = 0
        self.result = None
        self.clipped_observations = 0
        self._warned = False
        self._meas = next(self._steps)   # the measurement at t_0
        self._obs = self._observe(self._meas)
        self._wall0 = _time.perf_counter()
        return self._obs.copy(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``action`` for one control period [t_k, t_k+1).

        Parameters
        ----------
        action : array_like
            One output-shaft torque [N*m] (normalised mode: in units of the torque limit [-]), shape (1,)
            (or a scalar): split over the motors, each clipped at its limit, as any controller's command
            (outside the action space it is clipped so, not refused).

        Returns
        -------
        observation : numpy.ndarray
            The measurement at t_k+1 (float64, :attr:`observation_names`; SI; normalised mode: float32,
            scaled).
        reward : float
            -e^2*T [rad^2*s], e = theta_load - theta_ref the measured tracking error of ``observation``
            (normalised mode: -(e/e_s)^2 [-]).
        terminated : bool
            True when the physics diverged (the observation is then the last valid one).
        truncated : bool
            True on the episode's last step (a time limit).
        info : dict
            Empty during an episode; on its last step ``{"metrics": ...}``, the run's metrics and verdict
            (normalised mode: and ``clipped_observations``).

        Raises
        ------
        ValueError
            A non-finite action or one of another size (nothing is stepped).
        RuntimeError
            The episode has not started (call :meth:`reset`) or has ended.
        """
        steps, run = self._steps, self._run
        if steps is None or run is None or self.result is not None:
            raise RuntimeError("ActuatorEnv.step: call reset() first (the episode has not started or has ended)")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        nz = self.normalization
        what = "one output-shaft torque [N*m]" if nz is None else "one torque in units of the torque limit [-]"
        if a.size != 1:
            raise ValueError(f"action: expected {what} (shape (1,)), got shape {np.shape(action)}")
        if not math.isfinite(float(a[0])):
            # refused before it reaches the plant (MuJoCo would flag the physics unstable and the judge call the
            # run diverged, a claim about the plant that would be false); the episode goes on with the next step
            raise ValueError(f"action: expected a finite {what[4:]}, got {float(a[0])}")
        torque = float(a[0]) if nz is None else float(a[0]) * nz.torque
        end: LoopEnd | None = None
        try:
            # t_{k+1}; after the n-th period t_n, the sensors' final sample (never recorded)
            self._meas = steps.send(torque)
            self._obs = self._observe(self._meas)
            self._k += 1
            if self._k == self.n_steps:
                steps.send(None)          # the final sample is out: the steps end (StopIteration)
        except StopIteration as stop:
            end = stop.value
        meas = self._meas
        assert meas is not None
        e = meas.theta_load - meas.theta_ref
        reward = -(e * e) * self.control_period if nz is None else -(e / nz.error) ** 2
        terminated = end is not None and end.ending is not None      # the physics diverged
        truncated = end is not None and not terminated
        info: dict[str, Any] = {}
        if end is not None:
            self._steps = None
            self.result = Result(run.result(end, _time.perf_counter() - self._wall0))
            info["metrics"] = dict(self.result.metrics)
            if nz is not None:
                info["clipped_observations"] = self.clipped_observations
        return self._obs.copy(), float(reward), terminated, truncated, info


def _no_signals() -> tuple[()]:
    """The agent's signals: none (the environment records the plant, the measurement and the action)."""
    return ()


if ENV_ID not in gymnasium.registry:
    gymnasium.register(ENV_ID, entry_point=f"{__name__}:ActuatorEnv")
if NORMALIZED_ENV_ID not in gymnasium.registry:
    gymnasium.register(NORMALIZED_ENV_ID, entry_point=f"{__name__}:ActuatorEnv", kwargs={"normalize": True})
