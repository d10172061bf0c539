"""Replay a recording's closed loop on the bench and score the simulation as the EMPS benchmark does.

:func:`replay` runs a scenario in the closed loop of a recording (:mod:`.recording`): the recording's
reference (``reference.kind: table``, written to ``reference.csv`` in the output directory), its
controller gains (``controller.emps.kp``, ``kv`` and ``drive_gain`` = the recording's ``command_gain``
when it has them; the scenario's otherwise, and ``replay.json`` says which), its input pulses
(``pulses``: volts added to the drive's command after its saturation, times the recording's
``command_gain``, during the control period of their sample, as in :mod:`.synthetic`), from rest at the
recording's first position (the model is invariant to a shift of position: the bench's axis starts at 0
and follows ``reference - position[0]``, and ``position[0]`` is added back to the simulated position).
The scenario's controller must be the recording's loop: kind ``emps``.

The errors are the EMPS benchmark's (data/emps/README.md, "Published reference results"): for each of
position, velocity, acceleration and force, ``100*||x_measured - x_simulated|| / ||x_measured||`` over
every sample, with

* position: the encoder ``position`` against the simulated axis position (true, not quantised);
* velocity, acceleration: the measured ones "computed as for IDIM-LS" (:mod:`.idim`: the position
  filtered forward-backward by the 4th-order Butterworth at 100 Hz with MATLAB's padding, central
  differences, once and twice) against the simulation's true velocity and the central difference of it;
* force: ``command_gain*command`` against ``drive_gain*nu_sim``, the simulated controller's output at
  the same sample (the recording's ``vir(k)`` is the law's output at sample k; ``replay.json`` also
  gives the force applied in the sample's period, ``drive_gain*nu_sim(k - delay)``, as
  ``force_applied_percent``).

``nominal``: replay a model identified from a recording (``actuator-bench identify --data``) instead of
the scenario's plant. ``identified.json`` sets the plant's mass (``load_inertia`` = M minus the scenario's
reducer and rotor inertias) and friction: the symmetric model with its offset, or (``friction``
asymmetric) Fc+/Fc-/Fv+/Fv- and no offset; a ``nominal.yaml`` sets M, Fc, Fv (the scenario's offset
stands). Both also set the nominal model (``--nominal``, which the ``emps`` kind does not read).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from ..config.overrides import nominal_overrides
from ..config.scenario import Scenario, load_scenario
from ..control.kinds.emps import EMPS_KIND, EMPSGains
from ..errors import InputFileError, ScenarioError
from ..outputs.files import atomic_path, atomic_write_text, clear_outputs
from ..plant.builder import BuiltModel
from ..plant.stepper import Plant
from ..runs.runner import ProgressFn, run_scenario
from .idim import IdimChain, central_difference, matlab_filtfilt
from .recording import Recording, load_recording

__all__ = ["REPLAY_OUTPUTS", "PULSE_INPUT", "PulsedPlant", "relative_error_percent", "measured_motion", "replay",
           "replay_scenario", "summary_lines", "write_recording"]

#: what :func:`replay` writes into its directory (an earlier replay's are replaced, other files left alone)
REPLAY_OUTPUTS = ("replay.json", "traces.csv", "reference.csv", "scenario.yaml", "replay.png")
#: how a recording's pulses enter the loop (replay.json says it)
PULSE_INPUT = ("pulses [command unit] x the recording's command_gain, added after the command's saturation, as a "
               "force on the axis during the control period of their sample")
#: the published forward simulation of the EMPS benchmark on DATA_EMPS.mat (data/emps/README.md) [%]
PUBLISHED_FORWARD_SIMULATION = {"position": 0.013752, "velocity": 0.22911, "acceleration": 8.6036, "force": 5.848}
#: relative agreement required between the recording's sample period and the scenario's control period
PERIOD_TOLERANCE = 1e-6


class PulsedPlant(Plant):
    """The plant with an input force [N or N*m] added during each control period (the recording's pulses).

    ``force[k]`` acts on the reducer joint (as ``qfrc_applied``) during control period k, after the
    drive's saturation; after the last entry, none.
    """

    def __init__(self, built: BuiltModel, sc: Scenario, force: np.ndarray) -> None:
        self.pulse_force = [float(x) for x in np.asarray(force, dtype=float)]
        super().__init__(built, sc)

    def _bind(self) -> tuple[Any, Any, Any]:
        read, step, warned = super()._bind()
        applied, ir, force = self.d.qfrc_applied, self.ir, self.pulse_force
        n = len(force)
        counter = [0]

        def pulsed_step(u_output: float) -> tuple[float, ...]:
            k = counter[0]
            applied[ir] = force[k] if k < n else 0.0
            counter[0] = k + 1
            return step(u_output)

        return read, pulsed_step, warned


def relative_error_percent(measured: np.ndarray, simulated: np.ndarray) -> float:
    """The EMPS benchmark's error: 100*||measured - simulated|| / ||measured|| [%] (2-norms over the samples).

    >>> relative_error_percent(np.array([3.0, 4.0]), np.array([3.0, 3.5]))
    10.0
    """
    m = np.asarray(measured, dtype=float)
    return float(100.0 * np.linalg.norm(m - np.asarray(simulated, dtype=float)) / np.linalg.norm(m))


def measured_motion(rec: Recording, chain: IdimChain | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Velocity [unit/s] and acceleration [unit/s^2] of a recording computed as for IDIM-LS (the module docstring)."""
    c = chain or IdimChain()
    b, a = signal.butter(c.butter_order, c.butter_hz / (0.5 / rec.sample_period))
    v = central_difference(matlab_filtfilt(b, a, rec.position), rec.sample_period)
    return v, central_difference(v, rec.sample_period)


def _refuse(path: str, problem: str, expected: str) -> InputFileError:
    return InputFileError(path, problem, expected)


def _model_overrides(path: str, sc: Scenario) -> tuple[list[str], dict[str, Any]]:
    """The ``plant.*`` and ``nominal.*`` overrides of the model in ``path`` (identified.json or nominal.yaml) and
    what was taken from it."""
    p = Path(path)
    extra = sc.plant.reducer_side_inertia   # the scenario's inertia besides the load: M = load_inertia + this
    if p.suffix == ".json":
        try:
            doc = json.loads(p.read_text())
            friction = doc["friction"]
            get = {k: float(doc[k]["value"]) for k in doc if isinstance(doc[k], dict) and doc[k].get("value") is not None
                   and k in ("inertia", "viscous", "coulomb", "offset", "viscous_positive", "viscous_negative",
                             "coulomb_positive", "coulomb_negative")}
            if friction not in ("symmetric", "asymmetric") or "inertia" not in get:
                raise KeyError("friction/inertia")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise _refuse(path, f"is not an identified.json of `actuator-bench identify --data` ({type(exc).__name__})",
                          "the identified.json (or nominal.yaml) of identify --data") from None
        if get["inertia"] - extra <= 0:
            raise _refuse(path, f"has inertia {get['inertia']:g} <= the scenario's reducer and rotor inertia {extra:g}",
                          "an inertia above the scenario's reducer-side inertia")
        sets = [f"plant.load_inertia={get['inertia'] - extra!r}", f"nominal.load_inertia={get['inertia'] - extra!r}"]
        if friction == "asymmetric":
            model = {"inertia": get["inertia"], "coulomb_positive": get["coulomb_positive"],
                     "coulomb_negative": get["coulomb_negative"], "viscous_positive": get["viscous_positive"],
                     "viscous_negative": get["viscous_negative"], "offset": 0.0}
            sets += [f"plant.friction.coulomb={model['coulomb_positive']!r}",
                     f"plant.friction.coulomb_negative={model['coulomb_negative']!r}",
                     f"plant.friction.viscous={model['viscous_positive']!r}",
                     f"plant.friction.viscous_negative={model['viscous_negative']!r}", "plant.offset=0.0"]
        else:
            model = {k: get[k] for k in ("inertia", "viscous", "coulomb", "offset")}
            sets += [f"plant.friction.coulomb={model['coulomb']!r}", f"plant.friction.viscous={model['viscous']!r}",
                     f"plant.offset={model['offset']!r}", f"nominal.friction.coulomb={model['coulomb']!r}",
                     f"nominal.friction.viscous={model['viscous']!r}"]
        return sets, {"file": str(path), "friction": friction, "model": model}
    sets = nominal_overrides(path)
    values = {s.split("=", 1)[0]: float(s.split("=", 1)[1]) for s in sets}
    plant: list[str] = []
    if "nominal.load_inertia" in values:
        plant.append(f"plant.load_inertia={values['nominal.load_inertia'] - extra!r}")
    for key in ("friction.coulomb", "friction.viscous"):
        if f"nominal.{key}" in values:
            plant.append(f"plant.{key}={values['nominal.' + key]!r}")
    return sets + plant, {"file": str(path), "friction": "symmetric", "model": values,
                          "offset": f"the scenario's plant.offset = {sc.plant.offset:g} (nominal.yaml has no offset)"}


def _checked(base: Scenario, rec: Recording) -> Scenario:
    """Refuse a scenario whose loop is not the recording's: another controller kind, another sample period."""
    if base.controller.kind != EMPS_KIND.name:
        raise ScenarioError("controller.kind", base.controller.kind, f"{EMPS_KIND.name} (replay runs the recording's "
                            "closed loop: its law, with its gains)")
    T = base.sim.control_period
    if not abs(rec.sample_period - T) <= PERIOD_TOLERANCE * T:
        raise ScenarioError("sim.control_period", T, f"the recording's sample period {rec.sample_period:.9g} s (within "
                            f"{PERIOD_TOLERANCE:g} relative; {rec.path})")
    return base


def replay_scenario(scenario: str | Path, rec: Recording, reference_file: Path, overrides: Sequence[str] = (),
                    nominal: str | None = None) -> tuple[Scenario, dict[str, Any]]:
    """The scenario of a replay of ``rec`` (its reference in ``reference_file``, which must exist when this is
    called) and what was taken from where."""
    base = _checked(load_scenario(scenario, list(overrides)), rec)
    T = base.sim.control_period
    sets = [f"sim.duration={rec.samples * T!r}", "reference.kind=table", f"reference.file={reference_file}"]
    gains: dict[str, Any] = {}
    g = base.controller.section(EMPSGains)
    for key, value, mine in (("kp", rec.kp, g.kp), ("kv", rec.kv, g.kv), ("drive_gain", rec.command_gain, g.drive_gain)):
        if value is not None:
            sets.append(f"controller.emps.{key}={float(value)!r}")
        gains[key] = {"value": float(value) if value is not None else mine,
                      "from": "recording" if value is not None else "scenario"}
    taken: dict[str, Any] = {"gains": gains}
    if nominal is not None:
        model_sets, taken["model"] = _model_overrides(nominal, base)
        sets += model_sets
    return load_scenario(scenario, [*overrides, *sets]), taken


def _write_reference(path: Path, rec: Recording, start: float) -> None:
    T = rec.sample_period
    assert rec.reference is not None
    rows = "\n".join(f"{k * T!r},{float(q - start)!r}" for k, q in enumerate(rec.reference))
    atomic_write_text(path, f"# the reference of {rec.path} minus its first position {start!r} (replay)\n"
                            f"time,position\n{rows}\n")


def _figure(path: Path, t: np.ndarray, series: dict[str, tuple[np.ndarray, np.ndarray]], units: dict[str, str],
            errors: dict[str, float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for ax, (name, (meas, sim)) in zip(axes, series.items()):
        ax.plot(t, meas, lw=0.8, label="measured")
        ax.plot(t, sim, lw=0.8, ls="--", label="simulated")
        ax.set_ylabel(f"{name} [{units[name]}]")
        ax.set_title(f"{name}: relative error {errors[name]:.4g} %", fontsize=9)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


def replay(scenario: str | Path, data: str | Path, out_dir: str | Path, *, nominal: str | None = None,
           overrides: Sequence[str] = (), progress: ProgressFn | None = None,
           replacing: Callable[[list[str]], None] | None = None) -> dict[str, Any]:
    """Replay recording ``data`` in ``scenario``'s closed loop; write :data:`REPLAY_OUTPUTS` into ``out_dir``.

    The function ``actuator-bench replay SCENARIO --data FILE --out DIR [--nominal FILE] [--set ...]`` calls.
    The recording, the scenario and the model file are checked before anything in ``out_dir`` is touched
    (one-line refusals: :class:`~actuator_bench.errors.InputFileError` for the recording, missing variables,
    wrong lengths, NaN, a time base that is not increasing and uniform; a recording without a reference;
    :class:`~actuator_bench.errors.ScenarioError` for the scenario); then what an earlier replay wrote there
    is removed (``replacing`` is called with the names), the reference table is written, the scenario run,
    and ``replay.json``, ``traces.csv``, ``scenario.yaml`` and ``replay.png`` written (atomically).

    Returns the ``replay.json`` document: ``relative_error_percent`` {position, velocity, acceleration,
    force} (module docstring; over the samples simulated: ``samples_compared``), ``force_applied_percent``,
    ``status`` (``ok``, or how the run ended early), ``recording``, ``scenario``, ``gains`` (value and
    source), ``model`` (with ``nominal``), ``pulses`` (how many samples carry one, and how they enter), the
    published forward simulation for comparison and the definitions.
    """
    rec = load_recording(data)
    if rec.reference is None:
        raise _refuse(rec.path, "has no reference (qg, or a reference column)",
                      "a recording of a closed loop with its reference (replay follows it)")
    out = Path(out_dir)
    start = float(rec.position[0])
    ref_path = (out / "reference.csv").resolve()
    base = _checked(load_scenario(scenario, list(overrides)), rec)   # refusals before anything is written
    if nominal is not None:
        _model_overrides(nominal, base)
    out.mkdir(parents=True, exist_ok=True)
    removed = clear_outputs(out, REPLAY_OUTPUTS)
    if replacing is not None:
        replacing(removed)
    _write_reference(ref_path, rec, start)
    sc, taken = replay_scenario(scenario, rec, ref_path, overrides, nominal)
    gain = rec.command_gain
    pulses = rec.pulses
    factory: Any = Plant
    if pulses is not None:
        force = gain * pulses

        def factory(built: BuiltModel, s: Scenario) -> Plant:
            return PulsedPlant(built, s, force)

    res = run_scenario(sc, progress=progress, plant_factory=factory)
    tr = res.traces
    n = int(np.asarray(tr["time"]).size)
    g = sc.controller.section(EMPSGains)
    q_sim = np.asarray(tr["theta_load"])[:n] + start
    v_sim = np.asarray(tr["omega_load"])[:n]
    a_sim = central_difference(v_sim, sc.sim.control_period) if n > 1 else np.zeros(n)
    f_sim = g.drive_gain * np.asarray(tr["emps_command"])[:n]
    f_applied = g.drive_gain * np.asarray(tr["emps_applied"])[:n]
    v_meas, a_meas = measured_motion(rec)
    f_meas = rec.force
    series = {"position": (rec.position[:n], q_sim), "velocity": (v_meas[:n], v_sim),
              "acceleration": (a_meas[:n], a_sim), "force": (f_meas[:n], f_sim)}
    errors = {k: relative_error_percent(m, s) for k, (m, s) in series.items()}
    units = rec.quantity_units()
    status = res.metrics.get("status", "ok")
    doc: dict[str, Any] = {
        "recording": {"path": str(data), "layout": rec.layout, "samples": rec.samples, "units": rec.units,
                      "sample_period_s": rec.sample_period, "first_position": start},
        "scenario": sc.name,
        "status": status,
        "samples_compared": n,
        "relative_error_percent": errors,
        "force_applied_percent": relative_error_percent(f_meas[:n], f_applied),
        "units": {k: units[k] for k in ("position", "velocity", "acceleration", "force")},
        "gains": taken["gains"],
        "delay_periods": g.delay,
        "model": taken.get("model", {"file": None, "plant": "the scenario's"}),
        "plant": {"mass": sc.plant.load_inertia + sc.plant.reducer_side_inertia,
                  "coulomb": sc.plant.friction.coulomb, "viscous": sc.plant.friction.viscous,
                  "coulomb_negative": getattr(sc.plant.friction, "coulomb_negative", None),
                  "viscous_negative": getattr(sc.plant.friction, "viscous_negative", None),
                  "offset": sc.plant.offset},
        "pulses": {"present": pulses is not None,
                   "samples_nonzero": int(np.count_nonzero(pulses)) if pulses is not None else 0,
                   "input": PULSE_INPUT if pulses is not None else None},
        "published_forward_simulation_percent": {
            "values": PUBLISHED_FORWARD_SIMULATION,
            "of": "the EMPS benchmark's model simulated in its loop against DATA_EMPS.mat (data/emps/README.md)"},
        "definitions": {
            "error": "100*||x_measured - x_simulated||/||x_measured||, 2-norms over samples_compared",
            "position": "the recording's position against the simulated axis position (true) + first_position",
            "velocity": "IDIM-LS's: Butterworth 4th order 100 Hz forward-backward (MATLAB padding), central "
                        "differences; against the simulation's true velocity",
            "acceleration": "the central difference of IDIM-LS's velocity; against the central difference of the "
                            "simulated true velocity",
            "force": "command_gain*command against drive_gain*nu_sim at the same sample (the controller's output)",
            "force_applied": "against drive_gain*nu_sim(k - delay), the force of the sample's period"},
        "runtime_s": res.metrics.get("wall_time_s"),
    }
    if res.diverged is not None:
        doc["ended"] = str(res.diverged)
    elif res.interrupted is not None:
        doc["ended"] = f"interrupted at control step {n}"
    header = ["time", *(f"{k}_{w}" for k in series for w in ("measured", "simulated")), "force_applied_simulated",
              "pulses"]
    cols = [np.asarray(tr["time"])[:n], *(x for pair in series.values() for x in pair), f_applied,
            (pulses[:n] if pulses is not None else np.zeros(n))]
    table = np.column_stack(cols)
    lines = [",".join(header)] + [",".join(f"{x:.10g}" for x in row) for row in table]
    atomic_write_text(out / "traces.csv", "\n".join(lines) + "\n")
    atomic_write_text(out / "scenario.yaml", sc.to_yaml())
    _figure(out / "replay.png", np.asarray(tr["time"])[:n], series, units, errors)
    atomic_write_text(out / "replay.json", json.dumps(_finite(doc), indent=2) + "\n")
    return doc


def write_recording(res: Any, path: str | Path, units: str = "m") -> Path:
    """Write a run of an ``emps``-kind scenario as a recording (``.npz``, :mod:`.recording`'s layout) [returns the path].

    ``time`` [s], ``position`` = the motor encoder's reading over the gear ratio (quantised, what the
    controller read), ``command`` = the controller's nu [V] at each sample, ``reference``,
    ``command_gain`` = ``controller.emps.drive_gain``, ``kp``, ``kv``; ``units`` the axis's (``m`` for the
    unit-radius prismatic reading of the emps scenario).
    """
    sc = res.scenario
    g = sc.controller.section(EMPSGains)
    tr = res.traces
    p = Path(path)
    np.savez(p, time=np.asarray(tr["time"]), position=np.asarray(tr["theta_motor_meas"]) / sc.plant.gear_ratio,
             command=np.asarray(tr["emps_command"]), reference=np.asarray(tr["theta_ref"]), command_gain=g.drive_gain,
             kp=g.kp, kv=g.kv, units=units)
    return p


def _finite(x: Any) -> Any:
    """``x`` with non-finite floats as None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def summary_lines(doc: dict[str, Any]) -> list[str]:
    """What ``actuator-bench replay`` prints."""
    e = doc["relative_error_percent"]
    u = doc["recording"]
    pub = doc["published_forward_simulation_percent"]["values"]
    lines = [f"replay of {u['path']} ({u['samples']} samples, {doc['samples_compared']} simulated, status {doc['status']}) "
             f"in scenario {doc['scenario']}",
             "relative error [%]: " + ", ".join(f"{k} {v:.4g}" for k, v in e.items())
             + f" (force applied in the period: {doc['force_applied_percent']:.4g})",
             "published forward simulation on DATA_EMPS.mat [%]: " + ", ".join(f"{k} {v:g}" for k, v in pub.items())]
    gains = doc["gains"]
    lines.append("gains: " + ", ".join(f"{k} {v['value']:g} ({v['from']})" for k, v in gains.items())
                 + f"; delay {doc['delay_periods']} period(s)")
    if doc["pulses"]["present"]:
        lines.append(f"pulses: {doc['pulses']['samples_nonzero']} samples nonzero, {doc['pulses']['input']}")
    if "ended" in doc:
        lines.append(f"ended early: {doc['ended']}")
    return lines
