"""MuJoCo's warnings: into the run's messages, never into a file in the working directory.

MuJoCo's default log handler prints every warning on the console and appends it to
``MUJOCO_LOG.TXT`` in the *current working directory* (``mjLogConfig.logfile``), which a command
must not write to (only ``--out`` is). :func:`install` (called when :mod:`actuator_bench.plant.builder`,
:mod:`actuator_bench.plant.stepper` or :mod:`actuator_bench.plant.batch` is imported, so in every process
that builds or steps a model, Dask workers included) turns the default handler's file off (``mujoco.MjLogConfig``: ``logto_file``
false) and installs a warning handler (``mujoco.set_mju_user_warning``) that keeps the text of
each warning, one line, in one process-wide buffer (``mujoco.batch`` raises its simulations'
warnings in its own threads). The plant that stopped on a warning takes the texts (:func:`take`)
into its divergence reason, so the one-line report and ``metrics.json``'s ``diverged_reason`` say
what MuJoCo said (:func:`warning_text` writes that reason from the MjData's counters and the texts).
Which run stopped, when and on which warning comes from that run's own MjData
counters; only the quoted text is shared, so with several plants stepping at once in one process
(threads) a reason may quote another's text. A handler the host process installed
before is left in place (its warnings go where it sends them; the file stays off).

Example
-------
>>> import mujoco
>>> install()
>>> m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><joint/><geom size="1"/></body></worldbody></mujoco>')
>>> d = mujoco.MjData(m)
>>> d.qvel[0] = float("nan")
>>> mujoco.mj_step(m, d)
>>> take()
['Nan, Inf or huge value in QVEL at DOF 0. The simulation is unstable. Time = 0.0000.']
>>> take()
[]
"""

from __future__ import annotations

import collections
import threading
from collections.abc import Sequence
from typing import Any

import mujoco

__all__ = ["install", "take", "warning_text", "MAX_KEPT", "MAX_QUOTED_WARNINGS"]

#: most warning texts kept between two :func:`take` (the newest; MuJoCo raises only the first of each
#: kind per MjData, a batch of many simulations one per simulation)
MAX_KEPT = 64

#: most of MuJoCo's own warning texts quoted in a divergence reason
MAX_QUOTED_WARNINGS = 3

_messages: collections.deque[str] = collections.deque(maxlen=MAX_KEPT)
_lock = threading.Lock()
_installed = False


def _collect(message: str) -> None:
    """The warning handler (any thread): keep ``message`` on one line."""
    with _lock:
        _messages.append(" ".join(str(message).split()))


def install() -> None:
    """Turn MuJoCo's log file off and route its warnings to :func:`take` (idempotent, process-wide)."""
    global _installed
    with _lock:
        if _installed:
            return
        config = mujoco.MjLogConfig.get()
        config.logto_file = False
        mujoco.MjLogConfig.set(config)
        if mujoco.get_mju_user_warning() is None:
            mujoco.set_mju_user_warning(_collect)
        _installed = True


def take() -> list[str]:
    """The warning texts MuJoCo raised since the last call (oldest first), and forget them."""
    with _lock:
        out = list(_messages)
        _messages.clear()
    return out


def warning_text(counts: Any, infos: Any = None, messages: Sequence[str] = ()) -> str:
    """'mjWARN_BADQACC x1 (info 0)' for each warning counted (``counts``: an MjData's warning counters,
    ``infos`` their last info), then MuJoCo's own text of them (``messages``, distinct, at most
    :data:`MAX_QUOTED_WARNINGS`), e.g. '...: MuJoCo: Nan, Inf or huge value in QACC at DOF 0. ...'."""
    out = []
    for i in range(len(counts)):
        if counts[i]:
            info = f" (info {int(infos[i])})" if infos is not None else ""
            out.append(f"{mujoco.mjtWarning(i).name} x{int(counts[i])}{info}")
    text = ", ".join(out)
    if counts[int(mujoco.mjtWarning.mjWARN_BADCTRL)]:
        text += (f" (a motor control NaN, inf or above mjMAXVAL = {mujoco.mjMAXVAL:g}: the controller's command "
                 "overflowed, or the drive's limit is beyond MuJoCo's range)")
    distinct = list(dict.fromkeys(messages))
    if distinct:
        more = f" (+{len(distinct) - MAX_QUOTED_WARNINGS} more)" if len(distinct) > MAX_QUOTED_WARNINGS else ""
        text += ": MuJoCo: " + " | ".join(distinct[:MAX_QUOTED_WARNINGS]) + more
    return text
