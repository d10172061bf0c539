"""The plant's native MuJoCo callbacks: the Stribeck or LuGre passive force, the first-substep force
record, and the gear-wear integral.

MuJoCo has no element for the Stribeck term of eq (2), ``alpha1*(1 - exp(-beta*|w|))*sign(w)``
(frictionloss and damping carry the rest of the friction), so it is a passive force added by a
``mjcb_passive`` callback. The LuGre model (``plant.friction.model: lugre``) is native too: its
bristle force sigma0*z + sigma1*dz/dt is a passive force of the same callback, and its bristle
state z is the activation of a state-holding actuator (dyntype ``user``, no force), advanced by
MuJoCo once per step with the rate a ``mjcb_act_dyn`` callback returns - the rate that makes the
Euler update of the activation the exact exponential solution of the bristle ODE over the step
(see the C file and docs/plant.md, which also give the evidence for not using MuJoCo's
``dcmotor`` ``lugre`` attribute: the same equations and the same exact update, but MuJoCo's
implicit integrators take sigma1 as a constant velocity derivative, which makes the reducer
respond as if its inertia were J + h*sigma1 while it slides). The callback is C
(``csrc/passive.c``), compiled once with the system C compiler against the headers shipped in the
``mujoco`` wheel and installed through ``ctypes``, as
MuJoCo's Python docs describe: unlike a Python callback, ``mujoco.batch`` runs it on its own
threads without the GIL, so a control period of ``substeps`` physics steps is ONE ``mj_step`` /
``Batch.step(nstep=substeps)`` call with no Python in between. The law itself is
:func:`actuator_bench.control.laws.stribeck_passive`; the C function is that law line for line (tested to
agree to the last bit but one: libm's ``exp`` against numpy's).

The same passive callback is the voltage drive's current limit (a chopper drive,
:data:`NUMERIC_CHOPPER`; :mod:`actuator_bench.plant.drives`): it runs before MuJoCo computes the
actuators, so it lowers each voltage-driven motor's ``ctrl`` (its terminal voltage) for the step to the
bound that keeps the winding current within the limit, and the sensor callback puts the caller's
command back after the step.

A second callback (``mjcb_sensor``, for a user sensor) copies the forces MuJoCo computed in the
first substep of a control period into ``userdata`` (layout :data:`USERDATA`), so the runner and
the batch record the friction, backlash and motor torques computed from the state at t_k without
stepping the substeps one by one. With gear wear (``plant.backlash.wear_rate`` > 0) it also
integrates dj0/dt = k_w*|C|*|w_reducer| once per physics step into ``userdata`` (slot ``wear``):
the wear is simulation state, reset with the MjData, on every batch thread.

Models opt in through custom numerics written by :func:`configure` (see the C file); every other
model in the process is untouched by the callbacks. The callbacks are process-wide (MuJoCo has one
``mjcb_passive``): :func:`install` (called by the plant, not at model build time) refuses to
replace a callback the host application set, and :func:`verify` (after every run) reports one that
was replaced meanwhile.

Build: ``$CC`` (default ``cc``) with ``-O2 -ffp-contract=off`` into ``$ACTUATOR_BENCH_CACHE`` (default
``~/.cache/actuator_bench``), keyed by the source, the compiler and MuJoCo's version; written
atomically, so parallel processes (Dask workers) can build at the same time.

Example
-------
>>> import mujoco
>>> from actuator_bench.plant.builder import build_model
>>> from actuator_bench.config.scenario import load_scenario
>>> built = build_model(load_scenario("paper_simulation"))
>>> _ = install()                                              # what the plant does when it is built
>>> d = mujoco.MjData(built.model)
>>> d.qvel[built.dof_reducer] = 1.0
>>> mujoco.mj_forward(built.model, d)
>>> round(float(d.qfrc_passive[built.dof_reducer]), 6)      # -alpha2*w + alpha1*(1 - e^-beta): -16 + 1.5*(1 - e^-10)
-14.500068
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..errors import NativeBuildError

__all__ = ["install", "verify", "CallbackConflict", "configure", "library_path", "NativeBuildError", "USERDATA", "NUSERDATA",
           "NUMERIC_STRIBECK", "NUMERIC_RECORD", "NUMERIC_LUGRE", "NUMERIC_WEAR", "SENSOR_NAME",
           "LUGRE_ACTUATOR", "LugreParams", "add_lugre_state", "wear_completed", "NUMERIC_CHOPPER",
           "CHOPPER_SLOTS", "CHOPPER_RECORDED", "add_chopper", "configure_chopper"]

#: numeric [dof, alpha1 (N*m), beta (s/rad)]: the Stribeck term acts on that dof (dof -1: off)
NUMERIC_STRIBECK = "actuator_bench_stribeck"
#: numeric [reducer dof, slack dof]: whose forces the sensor callback records
NUMERIC_RECORD = "actuator_bench_record"
#: numeric [dof, actuator id, sigma0 (N*m/rad), sigma1 (N*m*s/rad), alpha0, alpha1 (N*m), omega_s (rad/s)]:
#: the LuGre bristle force on that dof, z the activation of that actuator (dof -1: off)
NUMERIC_LUGRE = "actuator_bench_lugre"
#: numeric [reducer dof, slack dof, k_w (rad/(N*m*rad))]: the wear integral (k_w = 0: off)
NUMERIC_WEAR = "actuator_bench_wear"
#: numeric [first userdata slot u, count, then per motor: actuator id, current limit (MuJoCo's current units,
#: A*Kt/Ke)]: the voltage drive's current limit (a chopper; csrc/passive.c); absent: off. Four userdata
#: slots per motor from u on: command, the voltage written into ctrl, written flag, recorded voltage
NUMERIC_CHOPPER = "actuator_bench_chopper"
#: userdata slots per chopped motor, and the offset of the recorded (first-substep) terminal voltage
CHOPPER_SLOTS, CHOPPER_RECORDED = 4, 3
#: the user sensor that makes MuJoCo call the sensor callback at the acceleration stage
SENSOR_NAME = "actuator_bench_forces"
#: the state-holding actuator whose activation is the LuGre bristle deflection z [rad]
LUGRE_ACTUATOR = "lugre_bristle"
#: userdata slots: the flag the caller sets before a control period, then what the callback records;
#: the wear integral: ``wear`` = growth of the half-width over the committed steps [rad],
#: ``wear_step`` = the increment of the last step sampled, ``wear_next`` = the time from which it
#: counts as completed (see :func:`wear_completed`)
USERDATA = {"flag": 0, "frictionloss": 1, "passive": 2, "limit": 3, "actuator": 4, "wear": 5, "wear_step": 6,
            "wear_next": 7}
#: from slot NUSERDATA on, the callback also records each actuator's actuator_force (as nuserdata allows;
#: AB_FORCES in csrc/passive.c)
NUSERDATA = len(USERDATA)
_WEAR, _WEAR_STEP, _WEAR_NEXT = USERDATA["wear"], USERDATA["wear_step"], USERDATA["wear_next"]

#: LuGre parameters for :func:`configure`: (sigma0 [N*m/rad], sigma1 [N*m*s/rad], alpha0 [N*m],
#: alpha1 [N*m], omega_s [rad/s])
LugreParams = tuple[float, float, float, float, float]

_SOURCE = Path(__file__).resolve().parent / "csrc" / "passive.c"
_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
_INSTALLED: dict[str, Any] = {}
_LOCK = threading.Lock()   # sweeps build models on several threads at once



def _compiler() -> str:
    cc = os.environ.get("CC", "cc")
    path = shutil.which(cc)
    if path is None:
        raise NativeBuildError(f"actuator-bench needs a C compiler for its MuJoCo passive-force callback: "
                               f"{cc!r} (from $CC, default cc) is not on PATH; install gcc or clang, or set CC")
    return path


def library_path() -> Path:
    """The compiled library (built on first use into the cache directory)."""
    if sys.platform.startswith("win"):
        raise NativeBuildError("actuator-bench: building the native passive-force callback is not supported on Windows")
    cc_name = os.environ.get("CC", "cc")
    include = Path(mujoco.__file__).resolve().parent / "include"
    source = _SOURCE.read_bytes()
    key = hashlib.sha256(b"\0".join([source, cc_name.encode(), mujoco.__version__.encode(), " ".join(_FLAGS).encode(),
                                     sys.platform.encode()])).hexdigest()[:16]
    cache = Path(os.environ.get("ACTUATOR_BENCH_CACHE") or Path.home() / ".cache" / "actuator_bench")
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    lib = cache / f"passive-{key}{suffix}"
    if lib.is_file():
        return lib
    cc = _compiler()
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError:   # no writable home (CI sandboxes, read-only accounts): the temporary directory
        cache = Path(tempfile.gettempdir()) / f"actuator_bench-{os.getuid()}"
        cache.mkdir(parents=True, exist_ok=True)
        lib = cache / lib.name
        if lib.is_file():
            return lib
    fd, tmp = tempfile.mkstemp(prefix=lib.stem + ".", suffix=suffix, dir=cache)
    os.close(fd)
    cmd = [cc, *_FLAGS, "-I", str(include), "-o", tmp, str(_SOURCE), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            first = next((ln for ln in proc.stderr.splitlines() if "error" in ln), proc.stderr.strip()[:300])
            raise NativeBuildError(f"actuator-bench: compiling {_SOURCE.name} failed ({' '.join(cmd)}): {first}")
        os.replace(tmp, lib)   # atomic: a parallel build of the same key writes the same bytes
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return lib


class CallbackConflict(NativeBuildError):
    """A MuJoCo callback slot the plant needs is held by someone else (a host application), or was
    taken over during a run; the message is one line and says which slot."""


#: the process-wide MuJoCo callback slots the plant uses: (name, getter, setter, key in _INSTALLED)
_SLOTS = (("mjcb_passive", "get_mjcb_passive", "set_mjcb_passive", "passive"),
          ("mjcb_sensor", "get_mjcb_sensor", "set_mjcb_sensor", "sensor"),
          ("mjcb_act_dyn", "get_mjcb_act_dyn", "set_mjcb_act_dyn", "act_dyn"))


def install() -> ctypes.CDLL:
    """Build (once) and install the callbacks as MuJoCo's ``mjcb_passive``, ``mjcb_sensor`` and ``mjcb_act_dyn``.

    Idempotent. MuJoCo has one slot of each per process: a slot another part of the process has set
    (a host application's own callback) is never overwritten - :class:`CallbackConflict` names it.
    The plant calls this when it is built (never at model build time) and :func:`verify` after a run.
    """
    with _LOCK:
        return _install()


def _install() -> ctypes.CDLL:
    lib = _INSTALLED.get("lib")
    if lib is None:
        path = library_path()
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise NativeBuildError(f"actuator-bench: cannot load {path}: {exc}") from None
        passive_t = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
        sensor_t = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int)
        act_t = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int)
        # kept alive here: MuJoCo holds the raw pointers
        _INSTALLED.update(lib=lib, passive=passive_t(("ab_passive", lib)), sensor=sensor_t(("ab_sensor", lib)),
                          act_dyn=act_t(("ab_act_dyn", lib)))
    foreign = [name for name, get, _, key in _SLOTS
               if getattr(mujoco, get)() is not None and getattr(mujoco, get)() is not _INSTALLED[key]]
    if foreign:
        raise CallbackConflict(f"actuator-bench: MuJoCo's {', '.join(foreign)} is already set by the host application; "
                               f"the plant needs it (Stribeck/LuGre force, force record): set it to None "
                               f"(mujoco.set_{foreign[0]}(None)) or run actuator-bench in its own process")
    for _, get, put, key in _SLOTS:
        if getattr(mujoco, get)() is not _INSTALLED[key]:
            getattr(mujoco, put)(_INSTALLED[key])
    return lib


def verify() -> None:
    """Raise :class:`CallbackConflict` if a callback slot no longer holds the plant's callback (something
    replaced it during the run: the physics of that run is not the model's)."""
    lost = [name for name, get, _, key in _SLOTS if "lib" not in _INSTALLED or getattr(mujoco, get)() is not _INSTALLED[key]]
    if lost:
        raise CallbackConflict(f"actuator-bench: MuJoCo's {', '.join(lost)} was replaced during the run (by the host "
                               f"application?): the run did not simulate the model; keep the callbacks in place "
                               f"or run actuator-bench in its own process")


def add_to_spec(spec: mujoco.MjSpec) -> None:
    """Declare what the callbacks need in a spec: the two numerics (values set by :func:`configure`
    on the compiled model), ``nuserdata`` slots and the user sensor at the acceleration stage."""
    spec.add_numeric(name=NUMERIC_STRIBECK, data=[-1.0, 0.0, 0.0])
    spec.add_numeric(name=NUMERIC_RECORD, data=[-1.0, -1.0])
    spec.add_numeric(name=NUMERIC_LUGRE, data=[-1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    spec.add_numeric(name=NUMERIC_WEAR, data=[-1.0, -1.0, 0.0])
    spec.nuserdata = max(spec.nuserdata, NUSERDATA)
    spec.add_sensor(name=SENSOR_NAME, type=mujoco.mjtSensor.mjSENS_USER, dim=1,
                    needstage=mujoco.mjtStage.mjSTAGE_ACC, datatype=mujoco.mjtDataType.mjDATATYPE_REAL)


def wear_completed(userdata: Any, time: Any) -> Any:
    """Half-width growth [rad] over the physics steps completed by ``time`` [s], from ``userdata``
    (one simulation's row: floats; or a batch's (nsim, nuserdata) array with time (nsim,)).

    The sensor callback samples each step's increment at its start and commits it at the next
    step, so a repeated mj_forward at one time changes nothing (see csrc/passive.c).
    """
    if isinstance(time, float):
        return userdata.item(_WEAR) + (userdata.item(_WEAR_STEP) if time >= userdata.item(_WEAR_NEXT) else 0.0)
    return userdata[:, _WEAR] + np.where(time >= userdata[:, _WEAR_NEXT], userdata[:, _WEAR_STEP], 0.0)


def add_lugre_state(spec: mujoco.MjSpec, joint: str) -> None:
    """Add the actuator whose activation holds the LuGre bristle state z [rad] on ``joint``.

    Dynamics type ``user`` (the rate comes from the ``mjcb_act_dyn`` callback), gain and bias 0:
    it applies no force (the bristle force is the passive callback's) and its control is unused.
    Add it after every controlled actuator, so that the others keep ctrl index = actuator id.
    """
    act = spec.add_actuator(name=LUGRE_ACTUATOR, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.dyntype = mujoco.mjtDyn.mjDYN_USER
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_NONE
    act.gainprm = [0.0] * len(act.gainprm)
    act.biasprm = [0.0] * len(act.biasprm)
    act.dynprm = [0.0] * len(act.dynprm)
    act.actdim = 1
    act.ctrllimited = False


def configure(model: mujoco.MjModel, dof_reducer: int, dof_slack: int, stribeck: tuple[float, float] | None,
              lugre: LugreParams | None = None, wear_rate: float = 0.0) -> None:
    """Write the callbacks' parameters and dofs into a compiled model.

    ``stribeck`` = (alpha1 [N*m], beta [s/rad]) of eq (2)'s Stribeck term, or None (off);
    ``lugre`` = :data:`LugreParams` (the state-holding actuator :data:`LUGRE_ACTUATOR` must exist),
    or None (off); ``wear_rate`` = k_w [rad/(N*m*rad)] of the wear integral (0: off).
    """
    s = model.numeric(NUMERIC_STRIBECK)
    s.data[:] = [float(dof_reducer), *stribeck] if stribeck is not None else [-1.0, 0.0, 0.0]
    r = model.numeric(NUMERIC_RECORD)
    r.data[:] = [float(dof_reducer), float(dof_slack)]
    lg = model.numeric(NUMERIC_LUGRE)
    if lugre is not None:
        lg.data[:] = [float(dof_reducer), float(model.actuator(LUGRE_ACTUATOR).id), *map(float, lugre)]
    else:
        lg.data[:] = [-1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    w = model.numeric(NUMERIC_WEAR)
    w.data[:] = [float(dof_reducer), float(dof_slack), float(wear_rate)]


def add_chopper(spec: mujoco.MjSpec, count: int) -> int:
    """Declare the voltage drive's current limit for ``count`` motors (after every actuator and after
    ``nuserdata`` is set for the force record): the numeric :data:`NUMERIC_CHOPPER` and
    :data:`CHOPPER_SLOTS` userdata slots per motor. Returns the first slot; the parameters are
    written by :func:`configure_chopper` on the compiled model."""
    first = int(spec.nuserdata)
    spec.nuserdata = first + CHOPPER_SLOTS * count
    spec.add_numeric(name=NUMERIC_CHOPPER, data=[float(first), float(count)] + [-1.0, 0.0] * count)
    return first


def configure_chopper(model: mujoco.MjModel, first: int, actuator_ids: Any, current_limits: Any) -> None:
    """Write the chopper's parameters: each motor's actuator id and its current limit in MuJoCo's
    current units (the winding's limit [A] times Kt/Ke: MuJoCo's current of the equivalent circuit,
    :func:`actuator_bench.plant.drives.dcmotor_parameters`)."""
    ids, lims = list(actuator_ids), [float(x) for x in current_limits]
    data = [float(first), float(len(ids))]
    for a, lim in zip(ids, lims, strict=True):
        data += [float(a), lim]
    model.numeric(NUMERIC_CHOPPER).data[:] = data
