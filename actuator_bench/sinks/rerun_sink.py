"""Stream a run to rerun: live traces, an ``.rrd`` recording and a blueprint laid out like the paper.

:class:`RerunSink` is a :class:`~actuator_bench.runner.RunObserver`. Every chunk of rows the runner
hands it is sent with ``rr.send_columns`` (one call per trace, never one ``rr.log`` per sample) on
the duration timeline ``sim_time``. The rerun calls run in a worker process (one per process,
shared by every sink; ``background=False`` runs them inline): the run's thread only queues numpy
blocks, every ``min_interval_s`` of wall time, so on two cores recording costs the run little.
One entity per trace, named like the trace
(``/tracking/theta_ref``, ``/friction/friction_true``, ``/control/u`` ...). Derived estimation errors
(``/estimation_error/*``), a 3D view of the actuator posed at ``pose_rate_hz`` of simulated time,
the scenario and the metrics are sent too. The blueprint has one view per paper figure.

Modes (any combination)

``save``     write ``OUT_DIR/recording.rrd`` (open it with ``rerun OUT_DIR/recording.rrd``);
``spawn``    start a viewer and stream to it (needs a display);
``serve``    host a gRPC server on 127.0.0.1 (``serve_port``, 9876 if free) that viewers connect to
             with ``rerun rerun+http://127.0.0.1:9876/proxy``; the data stays buffered in memory
             while the process lives (see :func:`hold_servers`);
``connect``  stream to a running viewer / server at ``connect_url``.

Call :func:`check_rerun_modes` before the run: it raises :class:`RerunDisplayError` for ``spawn``
without a display and :class:`RerunConnectError` within ``timeout`` seconds when nothing listens at
the ``connect`` URL, so a run is never started (and lost) for a sink that cannot work.

In a compare, give each variant its own sink with the same ``application_id`` and its own
``recording_id``/``recording_name`` (e.g. the variant name): the viewer lists them side by side and
shares the blueprint between them.

Example
-------
>>> import tempfile, pathlib
>>> from actuator_bench.scenario import load_scenario
>>> from actuator_bench.runner import run_scenario
>>> out = pathlib.Path(tempfile.mkdtemp())
>>> check_rerun_modes({"save"})
>>> sink = RerunSink({"save"}, out, recording_name="pd")
>>> res = run_scenario(load_scenario("paper_simulation", ["sim.duration=0.2"]), observers=[sink])
>>> sink.rrd_path.name, sink.rows_sent
('recording.rrd', 200)
"""

from __future__ import annotations

import json
import math
import os
import shutil
import socket
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping
from urllib.parse import urlsplit

import numpy as np

from . import RERUN_MODES

DEFAULT_APPLICATION_ID = "actuator_bench"
DEFAULT_PORT = 9876
DEFAULT_CONNECT_URL = f"rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy"
TIMELINE = "sim_time"


class RerunModeError(RuntimeError):
    """A ``--rerun`` mode cannot work here; the message is one line and says what to do instead."""


class RerunDisplayError(RerunModeError):
    """``spawn`` asked for, but there is no display to open the viewer on."""


class RerunConnectError(RerunModeError):
    """``connect`` asked for, but nothing listens at the URL (or the URL is malformed)."""


# --------------------------------------------------------------------------------------------------
# checks, done before a run starts


def has_display() -> bool:
    """True when a GUI window can be opened: always on macOS/Windows, DISPLAY or WAYLAND_DISPLAY on Linux."""
    if sys.platform == "darwin" or sys.platform.startswith("win"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def normalize_url(url: str | None) -> str:
    """A gRPC URL rerun accepts: ``host:port`` -> ``rerun+http://host:port/proxy``; None -> the default."""
    if not url:
        return DEFAULT_CONNECT_URL
    if "://" not in url:
        url = f"rerun+http://{url}"
    parts = urlsplit(url)
    if parts.scheme not in ("rerun", "rerun+http", "rerun+https"):
        raise RerunConnectError(f"--rerun connect: expected a URL like {DEFAULT_CONNECT_URL}, got {url!r}")
    path = parts.path if parts.path not in ("", "/") else "/proxy"
    return f"{parts.scheme}://{parts.netloc}{path}"


def _host_port(url: str) -> tuple[str, int]:
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        raise RerunConnectError(f"--rerun connect: bad port in {url!r}") from None
    if port is None:
        port = 443 if parts.scheme == "rerun+https" else DEFAULT_PORT
    return parts.hostname or "127.0.0.1", port


_H2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"  # + empty SETTINGS


def probe_url(url: str | None, timeout: float = 2.0) -> None:
    """Raise :class:`RerunConnectError` unless a gRPC (HTTP/2) server answers at the URL within ``timeout`` s.

    A TCP connect alone is not enough (a proxy or another program may accept it): for
    ``rerun+http`` the HTTP/2 preface is sent and the server's SETTINGS frame awaited.
    """
    url = normalize_url(url)
    host, port = _host_port(url)
    deadline = time.monotonic() + timeout
    hint = (f"start one with `rerun` (it listens on port {DEFAULT_PORT}), or use --rerun save and open "
            "DIR/recording.rrd later")
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except OSError as exc:
        reason = "timed out" if isinstance(exc, (socket.timeout, TimeoutError)) else (exc.strerror or type(exc).__name__)
        raise RerunConnectError(f"--rerun connect: no rerun viewer listening at {url} ({reason}); {hint}") from None
    head = b""
    with sock:
        if urlsplit(url).scheme == "rerun+https":
            return
        try:
            sock.settimeout(max(0.05, deadline - time.monotonic()))
            sock.sendall(_H2_PREFACE)
            while len(head) < 9:
                part = sock.recv(9 - len(head))
                if not part:
                    break
                head += part
        except OSError:
            pass
    if len(head) < 9 or head[3] != 0x04:
        raise RerunConnectError(f"--rerun connect: {host}:{port} accepts connections but does not answer as a rerun "
                                f"gRPC server within {timeout:g} s ({url}); {hint}")


def check_rerun_modes(modes: Iterable[str], connect_url: str | None = None, *, timeout: float = 2.0) -> None:
    """Fail fast, before a run, when a mode cannot work here (no display, nothing listening, ...).

    Raises :class:`RerunDisplayError`, :class:`RerunConnectError` or :class:`RerunModeError`
    (all ``RuntimeError``) with a one-line message.
    """
    modes = set(modes)
    unknown = sorted(modes - set(RERUN_MODES))
    if unknown:
        raise RerunModeError(f"--rerun: unknown mode(s) {', '.join(unknown)}; expected off or any of {', '.join(RERUN_MODES)}")
    if "spawn" in modes:
        if not has_display():
            raise RerunDisplayError(
                "--rerun spawn: no display (DISPLAY and WAYLAND_DISPLAY are unset), the rerun viewer cannot open a "
                "window here; use --rerun save and open DIR/recording.rrd with `rerun` where there is a display "
                "(or --rerun serve and connect a viewer to it)")
        if shutil.which("rerun") is None:
            raise RerunModeError("--rerun spawn: the `rerun` viewer executable is not on PATH "
                                 "(pip install rerun-sdk provides it); use --rerun save instead")
    if "connect" in modes:
        probe_url(connect_url, timeout)


# --------------------------------------------------------------------------------------------------
# serving: one gRPC server per port for the whole process, shared by every sink (compare variants)

_HUBS: dict[int, tuple[Any, str]] = {}
#: URLs served for this process's sinks (by this process or by its rerun worker)
_SERVED_URLS: set[str] = set()


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _serve_hub(port: int, application_id: str) -> str:
    """URL of this process's gRPC server on ``port`` (started on first use; a busy port -> a free one)."""
    import rerun as rr

    if port in _HUBS:
        return _HUBS[port][1]
    actual = port if _port_free(port) else _free_port()
    if actual in _HUBS:
        return _HUBS[actual][1]
    hub = rr.RecordingStream(application_id, recording_id=f"serve-hub-{uuid.uuid4()}", send_properties=False)
    server = rr.GrpcServerSink("127.0.0.1", actual)
    hub.set_sinks(server)
    url = f"rerun+http://127.0.0.1:{actual}/proxy"
    for _ in range(100):  # the server binds asynchronously: wait until it accepts connections
        try:
            with socket.create_connection(("127.0.0.1", actual), timeout=0.2):
                break
        except OSError:
            time.sleep(0.02)
    else:
        raise RerunModeError(f"--rerun serve: the gRPC server did not start on 127.0.0.1:{actual}")
    _HUBS[port] = _HUBS[actual] = (hub, url)
    return url


def served_urls() -> list[str]:
    """URLs of the gRPC servers this process's sinks serve (``serve`` mode)."""
    return sorted(_SERVED_URLS | {url for _, url in _HUBS.values()})


def hold_servers(stream: Any = None, poll: float = 0.5, max_seconds: float | None = None) -> None:
    """Keep the process (and so the ``serve`` gRPC servers and their buffered data) alive until Ctrl-C.

    Returns at once when nothing is served; ``max_seconds`` bounds the wait (tests).
    """
    urls = served_urls()
    if not urls:
        return
    out = stream if stream is not None else sys.stderr
    print(f"rerun: serving {', '.join(urls)} - connect with `rerun {urls[0]}`; Ctrl-C to stop", file=out, flush=True)
    t0 = time.monotonic()
    try:
        while max_seconds is None or time.monotonic() - t0 < max_seconds:
            time.sleep(poll)
    except KeyboardInterrupt:
        pass


# --------------------------------------------------------------------------------------------------
# how each trace is shown

RGB = tuple[int, int, int]
_BLACK, _GREY = (20, 20, 20), (130, 130, 130)
_BLUE, _ORANGE, _GREEN, _RED, _PURPLE, _BROWN, _PINK, _CYAN, _OLIVE = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (23, 190, 207), (188, 189, 34))

#: trace -> (entity folder, label shown in the viewer, colour)
TRACE_STYLE: dict[str, tuple[str, str, RGB]] = {
    "theta_ref": ("tracking", "θd reference [rad]", _BLACK),
    "theta_load": ("tracking", "θ load (output) [rad]", _BLUE),
    "theta_reducer": ("reducer", "N·θe reducer output, gear side (input of the backlash) [rad]", _ORANGE),
    "theta_motor": ("reducer", "θe motor shaft [rad]", _PURPLE),
    "omega_ref": ("velocity", "θ̇d reference [rad/s]", _BLACK),
    "omega_load": ("velocity", "θ̇ load, true [rad/s]", _BLUE),
    "omega_load_est": ("velocity", "θ̇ load, from the encoder [rad/s]", _GREEN),
    "omega_reducer": ("velocity", "N·θ̇e reducer output [rad/s]", _ORANGE),
    "alpha_ref": ("acceleration", "θ̈d reference [rad/s²]", _BLACK),
    "delta_theta": ("backlash", "δθ = θ − N·θe [rad]", _BLUE),
    "delta_omega": ("backlash", "δθ̇ [rad/s]", _CYAN),
    "j_hat": ("backlash", "ĵ dead-zone magnitude estimate [rad]", _ORANGE),
    "theta_load_meas": ("sensors", "load encoder [rad]", _GREEN),
    "theta_motor_meas": ("sensors", "motor encoder [rad]", _OLIVE),
    "error": ("error", "e = θ − θd, true [rad]", _RED),
    "error_meas": ("error", "e as measured [rad]", _PINK),
    "u_command": ("control", "U commanded [N·m]", _BLACK),
    "u": ("control", "U applied (after motor limits) [N·m]", _BLUE),
    "u_pd": ("control", "−Kp·e − Kd·ė [N·m]", _GREEN),
    "u_friction": ("control", "+F̂ term [N·m]", _ORANGE),
    "u_w": ("control", "−ŵ term [N·m]", _PURPLE),
    "u_ff": ("control", "I·θ̈d term [N·m]", _BROWN),
    "friction_true": ("friction", "F true, eq (2) [N·m]", _BLUE),
    "friction_hat": ("friction", "F̂ estimate [N·m]", _ORANGE),
    "mu_hat": ("friction", "μ̂ [-]", _PURPLE),
    "torque_transmitted": ("transmitted", "C transmitted torque, true [N·m]", _BLUE),
    "w_true": ("transmitted", "w true [N·m]", _CYAN),
    "w_hat": ("transmitted", "ŵ estimate [N·m]", _ORANGE),
}

#: derived series: name -> (label, colour, estimate column, true column or None, constant true value key)
_DERIVED: dict[str, tuple[str, RGB, str, str | None]] = {
    "friction": ("F̂ − F [N·m]", _ORANGE, "friction_hat", "friction_true"),
    "transmitted": ("ŵ − w [N·m]", _PURPLE, "w_hat", "w_true"),
    "dead_zone": ("ĵ − j0 [rad]", _GREEN, "j_hat", None),
}


def entity_path(trace: str, prefix: str = "") -> str:
    """Entity of a trace: ``/folder/trace`` (unknown traces under ``/signals``), below ``prefix``."""
    folder = TRACE_STYLE.get(trace, ("signals",))[0]
    return f"{prefix}/{folder}/{trace}"


def _figure_views(present: set[str], prefix: str, has_3d: bool) -> Any:
    """The blueprint: one view per paper figure, then the other traces."""
    import rerun.blueprint as rrb

    def view(name: str, traces: Iterable[str], extra: Iterable[str] = ()) -> Any:
        contents = [entity_path(t, prefix) for t in traces if t in present] + list(extra)
        return rrb.TimeSeriesView(name=name, origin="/", contents=contents or [f"{prefix}/none"])

    derived = [f"{prefix}/estimation_error/{d}" for d in _derived_names(present)]
    figures = [
        view("Fig 7 - tracking θd, θ [rad]", ["theta_ref", "theta_load"]),
        view("Fig 8 - reducer input N·θe / output θ [rad]", ["theta_reducer", "theta_load"]),
        view("Fig 9 - velocity [rad/s]", ["omega_ref", "omega_load", "omega_load_est"]),
        view("Fig 10 - transmitted torque [N·m]", ["torque_transmitted", "w_true", "w_hat"]),
        view("Fig 11 left - dead zone ĵ, δθ [rad]", ["j_hat", "delta_theta"]),
        view("Fig 11 right - friction F, F̂ [N·m]", ["friction_true", "friction_hat"]),
        view("Control torque U and its terms [N·m]", ["u_command", "u", "u_pd", "u_friction", "u_w", "u_ff"]),
        view("Estimation errors", ["error"], derived),
    ]
    if has_3d:
        figures.append(rrb.Spatial3DView(name="Actuator (3D)", origin=f"{prefix}/actuator"))
    shown = {"theta_ref", "theta_load", "theta_reducer", "omega_ref", "omega_load", "omega_load_est",
             "torque_transmitted", "w_true", "w_hat", "j_hat", "delta_theta", "friction_true", "friction_hat",
             "u_command", "u", "u_pd", "u_friction", "u_w", "u_ff", "error"}
    others: dict[str, list[str]] = {}
    for t in sorted(present - shown):
        others.setdefault(TRACE_STYLE.get(t, ("signals",))[0], []).append(t)
    other_views = [view(f"/{folder}", traces) for folder, traces in sorted(others.items())]
    tabs = [rrb.Grid(*figures, name="Paper figures")]
    if other_views:
        tabs.append(rrb.Grid(*other_views, name="Other traces"))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(state="collapsed"), collapse_panels=False)


def _deferred_errors(columns: Iterable[str]) -> list[str]:
    """Derived errors whose true trace is not among the streamed columns (sent by finish, from the traces)."""
    cols = set(columns)
    return [d for d in _derived_names(cols - {"time"}) if _DERIVED[d][3] is not None and _DERIVED[d][3] not in cols]


def _derived_names(present: set[str]) -> list[str]:
    out = []
    for name, (_, _, est, true) in _DERIVED.items():
        # w_true is derived by the runner after the loop: its error is sent by finish()
        if est in present and (true is None or true in present or name == "transmitted"):
            out.append(name)
    return out


# --------------------------------------------------------------------------------------------------
# cheap column sending (duck-typed TimeColumnLike / ComponentColumn for rr.send_columns)


class _Times:
    """A prebuilt ``sim_time`` duration column (nanoseconds), shared by every trace of a chunk."""

    __slots__ = ("arr",)

    def __init__(self, ns: np.ndarray) -> None:
        import pyarrow as pa
        self.arr = pa.array(ns.astype("timedelta64[ns]"), pa.duration("ns"))

    def timeline_name(self) -> str:
        return TIMELINE

    def as_arrow_array(self) -> Any:
        return self.arr


class _Column:
    """A prebuilt component column: a list array of one item per row (``values``: the items)."""

    __slots__ = ("desc", "arr")

    def __init__(self, desc: Any, offsets: Any, values: Any, list_type: Any = None) -> None:
        import pyarrow as pa
        if isinstance(values, np.ndarray):
            values = pa.array(values, pa.float64())
        self.desc = desc
        self.arr = pa.ListArray.from_arrays(offsets, values, type=list_type)

    def component_descriptor(self) -> Any:
        return self.desc

    def as_arrow_array(self) -> Any:
        return self.arr


def _vec_items(rows: np.ndarray, item_type: Any) -> Any:
    """(n x k) float array -> arrow fixed_size_list<float32>[k] array of ``item_type``."""
    import pyarrow as pa
    flat = pa.array(np.ascontiguousarray(rows, dtype=np.float32).ravel(), item_type.value_type)
    return pa.FixedSizeListArray.from_arrays(flat, type=item_type)


# --------------------------------------------------------------------------------------------------
# the writer: everything that talks to rerun for one recording (in the worker process, or inline)


@dataclass(frozen=True)
class _RunInfo:
    """What a writer needs of the scenario (picklable, sent to the worker process)."""

    name: str                 # recording name shown in the viewer
    scenario_json: str        # the scenario, logged as a text document
    control_period: float     # [s] one row per control period
    half_width: float         # [rad] j0, for the dead-zone estimation error


@dataclass(frozen=True)
class _WriterConfig:
    modes: frozenset[str]
    rrd_path: Path | None
    urls: tuple[str, ...]     # gRPC sinks (spawned viewer, served hub, connect URL)
    application_id: str
    recording_id: str
    prefix: str
    spawn_port: int
    pose_rate_hz: float


class _Writer:
    """One recording: opens its sinks, logs styles/blueprint/3D in :meth:`start`, one
    ``send_columns`` per trace per :meth:`send`, late traces and metrics in :meth:`finish`."""

    def __init__(self, cfg: _WriterConfig) -> None:
        self.cfg = cfg
        self.prefix = cfg.prefix
        self.rows_sent = 0
        self._rec: Any = None
        self._closed = False

    def start(self, info: _RunInfo, model: Any, columns: tuple[str, ...]) -> None:
        import rerun as rr

        cfg = self.cfg
        rec = rr.RecordingStream(cfg.application_id, recording_id=cfg.recording_id)
        self._rec = rec
        sinks: list[Any] = []
        if cfg.rrd_path is not None:
            cfg.rrd_path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(cfg.rrd_path)))
        if "spawn" in cfg.modes:
            try:
                rr.spawn(port=cfg.spawn_port, connect=False)
            except Exception as exc:  # noqa: BLE001 - the binding raises plain exceptions
                raise RerunModeError(f"--rerun spawn: could not start the rerun viewer ({exc}); use --rerun save") from None
        for url in dict.fromkeys(cfg.urls):
            sinks.append(rr.GrpcSink(url))
        rec.set_sinks(*sinks)

        rec.send_recording_name(info.name)
        self._columns = tuple(columns)
        present = set(columns) - {"time"}
        self._time_col = columns.index("time") if "time" in columns else None
        self._dt = float(info.control_period)
        self._series = [(i, entity_path(c, self.prefix)) for i, c in enumerate(columns) if c != "time"]
        col_idx = {c: i for i, c in enumerate(columns)}
        self._derived: list[tuple[str, int, int | None, float]] = []
        self._deferred = _deferred_errors(columns)  # their true trace only exists after the run
        for d in _derived_names(present):
            _, _, est, true = _DERIVED[d]
            if d in self._deferred:
                continue
            j0 = float(info.half_width) if d == "dead_zone" else 0.0
            self._derived.append((f"{self.prefix}/estimation_error/{d}", col_idx[est],
                                  col_idx[true] if true is not None else None, j0))
        self._desc = next(iter(rr.Scalars.columns(scalars=[0.0]))).component_descriptor()
        self._pose_desc = [(c.component_descriptor(), c.as_arrow_array().type) for c in
                           rr.Transform3D.columns(translation=np.zeros((1, 3)), quaternion=np.array([[0.0, 0.0, 0.0, 1.0]]))]
        self._offsets: dict[int, Any] = {}

        # static styling: one SeriesLines per entity
        for c in columns:
            if c == "time":
                continue
            _, label, color = TRACE_STYLE.get(c, ("signals", c, _GREY))
            rec.log(entity_path(c, self.prefix), rr.SeriesLines(colors=[color], names=[label], widths=[1.5]), static=True)
        for d in [p.rsplit("/", 1)[1] for p, *_ in self._derived] + self._deferred:
            label, color, _, _ = _DERIVED[d]
            rec.log(f"{self.prefix}/estimation_error/{d}", rr.SeriesLines(colors=[color], names=[label], widths=[1.5]),
                    static=True)
        rec.log(f"{self.prefix}/scenario", rr.TextDocument(info.scenario_json, media_type="text/plain"), static=True)

        pose = cfg.pose_rate_hz > 0 and model is not None
        self._bodies = self._log_actuator(rec, model, col_idx) if pose else []
        stride = 1.0 / (cfg.pose_rate_hz * self._dt) if pose else 1.0
        self._pose_stride = max(1, int(round(stride)))
        shown = present | ({"w_true"} if "transmitted" in self._deferred else set())
        rec.send_blueprint(_figure_views(shown, self.prefix, bool(self._bodies)), make_active=True, make_default=True)

    def send(self, rows: np.ndarray, first_row: int) -> None:
        """Send rows ``first_row ...`` of the run (one row per control period), one call per trace."""
        import rerun as rr

        n = rows.shape[0]
        if n == 0:
            return
        rec = self._rec
        cols = np.ascontiguousarray(rows.T)
        if self._time_col is not None:
            t = cols[self._time_col]
        else:
            t = (first_row + np.arange(n)) * self._dt
        times = _Times(np.rint(t * 1e9).astype(np.int64))
        offsets = self._unit_offsets(n)
        desc = self._desc
        send = rr.send_columns
        for i, path in self._series:
            send(path, indexes=[times], columns=[_Column(desc, offsets, cols[i])], recording=rec)
        for path, est, true, const in self._derived:
            err = cols[est] - (cols[true] if true is not None else const)
            send(path, indexes=[times], columns=[_Column(desc, offsets, err)], recording=rec)
        if self._bodies:
            k = first_row + np.arange(n)
            sel = np.flatnonzero(k % self._pose_stride == 0)
            if sel.size:
                pose_times = _Times(np.rint(t[sel] * 1e9).astype(np.int64))
                poff = self._unit_offsets(sel.size)
                (d_tr, ty_tr), (d_q, ty_q) = self._pose_desc
                for path, col, trans, axis, qbody in self._bodies:
                    q = _quat_mul(qbody, _axis_angle_quat(axis, cols[col][sel]))
                    tr = np.broadcast_to(trans, (sel.size, 3))
                    send(path, indexes=[pose_times],
                         columns=[_Column(d_tr, poff, _vec_items(tr, ty_tr.value_type), ty_tr),
                                  _Column(d_q, poff, _vec_items(q, ty_q.value_type), ty_q)],
                         recording=rec)
        self.rows_sent += n

    def _unit_offsets(self, n: int) -> Any:
        offsets = self._offsets.get(n)
        if offsets is None:
            import pyarrow as pa
            offsets = self._offsets[n] = pa.array(np.arange(n + 1, dtype=np.int32))
        return offsets

    def finish(self, late: Mapping[str, np.ndarray], metrics_text: str) -> int:
        """Send the late traces and the metrics, flush and close; returns the rows sent."""
        import rerun as rr

        self._send_late(late)
        self._rec.log(f"{self.prefix}/metrics", rr.TextDocument(metrics_text, media_type="text/plain"), static=True)
        self.close()
        return self.rows_sent

    def _send_late(self, traces: Mapping[str, np.ndarray]) -> None:
        """Traces the runner derives after the loop (e.g. ``w_true``) and the errors that need them."""
        import rerun as rr

        t = traces.get("time")
        late = [k for k in traces if k != "time" and k not in self._columns]
        if t is None or t.size == 0 or not (late or self._deferred):
            return
        times = _Times(np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64))
        offsets = self._unit_offsets(t.size)
        rec = self._rec

        def send(path: str, values: np.ndarray) -> None:
            values = np.ascontiguousarray(values, dtype=np.float64)
            if values.shape == (t.size,):
                rr.send_columns(path, indexes=[times], columns=[_Column(self._desc, offsets, values)], recording=rec)

        for k in late:
            _, label, color = TRACE_STYLE.get(k, ("signals", k, _GREY))
            rec.log(entity_path(k, self.prefix), rr.SeriesLines(colors=[color], names=[label], widths=[1.5]), static=True)
            send(entity_path(k, self.prefix), traces[k])
        for d in self._deferred:
            _, _, est, true = _DERIVED[d]
            if est in traces and true in traces:
                send(f"{self.prefix}/estimation_error/{d}", np.asarray(traces[est]) - np.asarray(traces[true]))

    def close(self) -> None:
        """Flush everything and close the file and connections (the ``serve`` server stays up)."""
        if self._rec is None or self._closed:
            return
        self._closed = True
        self._rec.flush(timeout_sec=30.0)
        self._rec.disconnect()

    # ---------------------------------------------------------------- 3D

    def _log_actuator(self, rec: Any, model: Any, col_idx: Mapping[str, int]) -> list[tuple[str, int, np.ndarray, np.ndarray, np.ndarray]]:
        """Log the MJCF's geoms (of the compiled ``MjModel``) as static shapes; return the bodies to
        pose (path, trace column, pos, axis, quat)."""
        import mujoco
        import rerun as rr

        root = f"{self.prefix}/actuator"
        rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        joint_trace = {"reducer": "theta_reducer", "slack": "delta_theta"}

        def body_path(b: int) -> str:
            names = []
            while b != 0:
                names.append(model.body(b).name or f"body{b}")
                b = int(model.body_parentid[b])
            return "/".join([root] + names[::-1])

        bodies = []
        for b in range(1, model.nbody):
            quat = model.body_quat[b]
            qbody = np.array([quat[1], quat[2], quat[3], quat[0]])
            pos = np.array(model.body_pos[b], dtype=float)
            col, axis = None, np.array([0.0, 0.0, 1.0])
            if model.body_jntnum[b] == 1:
                j = int(model.body_jntadr[b])
                trace = joint_trace.get(model.joint(j).name)
                if trace in col_idx and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                    col, axis = col_idx[trace], np.array(model.jnt_axis[j], dtype=float)
            if col is not None:
                bodies.append((body_path(b), col, pos, axis, qbody))
            else:  # fixed (or unknown) joint: static pose
                rec.log(body_path(b), rr.Transform3D(translation=pos, quaternion=qbody), static=True)

        # one entity per body and shape kind (the six motor stators are one batch of six cylinders)
        groups: dict[tuple[int, int, str], list[int]] = {}
        for g in range(model.ngeom):
            stem = (model.geom(g).name or f"geom{g}").rstrip("_0123456789") or "geom"
            groups.setdefault((int(model.geom_bodyid[g]), int(model.geom_type[g]), stem), []).append(g)
        for (b, gtype, stem), geoms in groups.items():
            parent = root if b == 0 else body_path(b)
            names = [model.geom(g).name or f"geom{g}" for g in geoms]
            name = names[0] if len(names) == 1 else stem + "s"
            colors = []
            for g in geoms:
                mat = int(model.geom_matid[g])
                rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
                colors.append([int(round(255 * c)) for c in rgba])
            quats = [[model.geom_quat[g][1], model.geom_quat[g][2], model.geom_quat[g][3], model.geom_quat[g][0]] for g in geoms]
            centers = [list(model.geom_pos[g]) for g in geoms]
            sizes = [model.geom_size[g] for g in geoms]
            if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
                shape = rr.Cylinders3D(lengths=[2 * z[1] for z in sizes], radii=[z[0] for z in sizes], centers=centers,
                                       quaternions=quats, colors=colors, labels=names, show_labels=False, fill_mode="solid")
            elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
                shape = rr.Boxes3D(half_sizes=[list(z) for z in sizes], centers=centers, quaternions=quats, colors=colors,
                                   labels=names, show_labels=False, fill_mode="solid")
            elif gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
                shape = rr.Ellipsoids3D(half_sizes=[[z[0]] * 3 for z in sizes], centers=centers, colors=colors,
                                        labels=names, show_labels=False, fill_mode="solid")
            elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
                shape = rr.Capsules3D(lengths=[2 * z[1] for z in sizes], radii=[z[0] for z in sizes], translations=centers,
                                      quaternions=quats, colors=colors, labels=names, show_labels=False)
            else:
                continue
            rec.log(f"{parent}/{name}", shape, static=True)
        return bodies


def _axis_angle_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w), one per angle, of rotations by ``angle`` about unit ``axis``."""
    axis = axis / (np.linalg.norm(axis) or 1.0)
    h = 0.5 * angle
    s = np.sin(h)
    return np.column_stack([axis[0] * s, axis[1] * s, axis[2] * s, np.cos(h)])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a*b of one quaternion ``a`` (x, y, z, w) and rows ``b`` (n x 4)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b.T
    return np.column_stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])



# --------------------------------------------------------------------------------------------------
# where the writers run: inline (this thread) or in one worker process shared by every sink


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if isinstance(exc, RerunModeError) else f"{type(exc).__name__}: {text}"


class _InlineBackend:
    """Runs the writers in the calling thread. A writer that fails is dropped and its error kept
    for :meth:`finish`, so a broken sink never stops a run."""

    def __init__(self) -> None:
        self._writers: dict[str, _Writer] = {}
        self._failed: dict[str, str] = {}

    def serve(self, port: int, application_id: str) -> str:
        return _serve_hub(port, application_id)

    def start(self, rid: str, cfg: _WriterConfig, info: _RunInfo, model: Any, columns: tuple[str, ...]) -> None:
        self._failed.pop(rid, None)
        w = self._writers[rid] = _Writer(cfg)
        try:
            w.start(info, model, columns)
        except Exception as exc:  # noqa: BLE001 - kept and reported by finish()
            self._fail(rid, exc)

    def send(self, rid: str, rows: np.ndarray, first_row: int) -> None:
        w = self._writers.get(rid)
        if w is None:
            return
        try:
            w.send(rows, first_row)
        except Exception as exc:  # noqa: BLE001
            self._fail(rid, exc)

    def finish(self, rid: str, late: Mapping[str, np.ndarray], metrics_text: str) -> int:
        """Rows the recording received; raises :class:`RerunModeError` if it failed at any point."""
        w = self._writers.pop(rid, None)
        if rid in self._failed:
            raise RerunModeError(self._failed.pop(rid))
        if w is None:
            raise RerunModeError(f"no recording {rid!r} was started")
        try:
            return w.finish(late, metrics_text)
        except Exception as exc:  # noqa: BLE001
            raise RerunModeError(_one_line(exc)) from None

    def finish_start(self, rid: str, late: Mapping[str, np.ndarray], metrics_text: str) -> Any:
        """Finish now (inline: nothing runs in the background); the ticket holds the outcome."""
        try:
            return ("ok", self.finish(rid, late, metrics_text))
        except RerunModeError as exc:
            return ("error", str(exc))

    def finish_wait(self, ticket: Any, timeout: float = 300.0) -> int:
        status, value = ticket
        if status != "ok":
            raise RerunModeError(value)
        return int(value)

    def _fail(self, rid: str, exc: BaseException) -> None:
        self._failed[rid] = _one_line(exc)
        w = self._writers.pop(rid, None)
        if w is not None:
            try:
                w.close()
            except Exception:  # noqa: BLE001 - already failing; the first error is the one reported
                pass


def _worker_main(requests: Any, replies: Any) -> None:
    """The worker process: runs an :class:`_InlineBackend` on the requests, in order, until None.
    Requests with a sequence number (``serve``, ``finish``) get a ``(seq, "ok"|"error", value)`` reply."""
    # below the run's priority, for this thread and the ones rerun starts from it: the simulation
    # keeps its core, the recording uses what is idle (SCHED_IDLE where Linux has it, else nice 19)
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        try:
            os.nice(19)
        except (AttributeError, OSError):
            pass
    backend = _InlineBackend()
    while True:
        msg = requests.get()
        if msg is None:
            return
        op, seq, args = msg
        try:
            value, status = getattr(backend, op)(*args), "ok"
        except Exception as exc:  # noqa: BLE001 - sent back as one line
            value, status = _one_line(exc), "error"
        if seq is not None:
            replies.put((seq, status, value))


def _start_without_main(proc: Any) -> None:
    """Start a spawn-context process without re-running the parent's ``__main__`` in it.

    multiprocessing's spawn re-imports the main script in the child (to find functions defined
    there), which runs any unguarded top-level code of that script a second time: a user's script
    that makes a sink at top level would start workers recursively. The worker needs nothing from
    ``__main__`` (its target lives in this module), so the main module's ``__spec__``/``__file__``
    are hidden while the child is prepared, and restored at once.
    """
    main = sys.modules.get("__main__")
    hidden: dict[str, Any] = {}
    if main is not None:
        for attr in ("__spec__", "__file__"):
            if attr in vars(main):
                hidden[attr] = vars(main)[attr]
        if "__spec__" in hidden:
            main.__spec__ = None
        if "__file__" in hidden:
            del main.__file__
    try:
        proc.start()
    finally:
        for attr, value in hidden.items():
            setattr(main, attr, value)


class _WorkerBackend:
    """The :class:`_InlineBackend` API, run by a separate process (``multiprocessing`` spawn).

    The run's thread only queues rows (a pickled numpy block every ``min_interval_s``); the worker
    builds the arrow columns, calls ``send_columns`` and runs rerun's encoders on the other core.
    ``serve`` and ``finish`` wait for the worker's answer, checking that it is alive, so a dead
    worker is a :class:`RerunModeError` within a fraction of a second, not a hang.
    """

    def __init__(self) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        self._requests = ctx.Queue()
        self._replies = ctx.Queue()
        self._requests.cancel_join_thread()   # never block interpreter exit on a dead worker
        self._proc = ctx.Process(target=_worker_main, args=(self._requests, self._replies),
                                 name="actuator-bench-rerun", daemon=True)
        _start_without_main(self._proc)
        self._seq = 0
        self._answers: dict[int, tuple[str, Any]] = {}

    def alive(self) -> bool:
        return self._proc.is_alive()

    @property
    def pid(self) -> int | None:
        return self._proc.pid

    def _post(self, op: str, *args: Any) -> int:
        self._seq += 1
        self._requests.put((op, self._seq, args))
        return self._seq

    def _wait(self, seq: int, op: str, timeout: float) -> Any:
        import queue

        deadline = time.monotonic() + timeout
        while seq not in self._answers:
            try:
                got, status, value = self._replies.get(timeout=0.1)
            except queue.Empty:
                if not self._proc.is_alive():
                    raise RerunModeError(f"the rerun worker process ended (exit code {self._proc.exitcode}) "
                                         f"before answering {op!r}") from None
                if time.monotonic() > deadline:
                    raise RerunModeError(f"the rerun worker did not answer {op!r} within {timeout:g} s") from None
                continue
            self._answers[got] = (status, value)   # answers come in request order, possibly for another sink
        status, value = self._answers.pop(seq)
        if status != "ok":
            raise RerunModeError(value)
        return value

    def serve(self, port: int, application_id: str) -> str:
        return self._wait(self._post("serve", port, application_id), "serve", 60.0)

    def start(self, rid: str, cfg: _WriterConfig, info: _RunInfo, model: Any, columns: tuple[str, ...]) -> None:
        self._requests.put(("start", None, (rid, cfg, info, model, columns)))

    def send(self, rid: str, rows: np.ndarray, first_row: int) -> None:
        self._requests.put(("send", None, (rid, rows, first_row)))

    def finish_start(self, rid: str, late: Mapping[str, np.ndarray], metrics_text: str) -> Any:
        """Queue the finish; the worker flushes the recording while the caller goes on."""
        return self._post("finish", rid, late, metrics_text)

    def finish_wait(self, ticket: Any, timeout: float = 300.0) -> int:
        return int(self._wait(ticket, "finish", timeout))


_INLINE = _InlineBackend()
_WORKER: _WorkerBackend | None = None


def _worker() -> _WorkerBackend:
    """The process's rerun worker (started on first use, restarted if it died)."""
    global _WORKER
    if _WORKER is None or not _WORKER.alive():
        _WORKER = _WorkerBackend()
    return _WORKER


# --------------------------------------------------------------------------------------------------
# the sink

class RerunSink:
    """A :class:`~actuator_bench.runner.RunObserver` that streams the traces to rerun.

    ``modes``: subset of {"save", "spawn", "serve", "connect"}; ``out_dir``: where ``save`` writes
    ``recording.rrd`` (required for ``save``); ``connect_url``: for ``connect`` (default
    ``rerun+http://127.0.0.1:9876/proxy``); ``application_id``: the same for every run one wants
    to compare; ``recording_id``: a fresh UUID when None; ``recording_name``: shown in the viewer
    (default: the scenario name); ``entity_prefix``: put every entity below it (e.g. ``/pd``) to
    overlay several variants inside ONE recording (same ``recording_id``);
    ``pose_rate_hz``: rate of the 3D poses in simulated time (0 = no 3D view);
    ``min_interval_s``: rows are buffered and sent at most every this many seconds of wall time
    (and at the latest every ``max_batch_rows`` rows): fewer, larger ``send_columns`` calls cost less;
    ``print_fn``: where the ``serve`` URL and a failed recording are announced;
    ``background``: True (default) runs the rerun calls in a worker process shared by every sink
    of this process (started when the first sink is made), so the run's thread only hands over
    numpy blocks; False runs them in the run's thread;
    ``block_on_finish``: True (default) makes ``finish`` wait for the recording's flush; with False
    the caller calls :meth:`wait` later (the flush overlaps whatever it does in between).

    A recording that fails during the run (the viewer cannot be spawned, the worker died, ...)
    never stops the run: :attr:`error` gets the one-line reason, which is also printed.
    """

    def __init__(self, modes: Iterable[str], out_dir: Path | str | None = None, *, connect_url: str | None = None,
                 application_id: str = DEFAULT_APPLICATION_ID, recording_id: str | None = None,
                 recording_name: str | None = None, entity_prefix: str = "", serve_port: int = DEFAULT_PORT,
                 spawn_port: int = DEFAULT_PORT, pose_rate_hz: float = 30.0, min_interval_s: float = 0.05,
                 max_batch_rows: int = 10_000, print_fn: Callable[[str], None] | None = None,
                 background: bool = True, block_on_finish: bool = True) -> None:
        self.modes = frozenset(modes)
        unknown = sorted(self.modes - set(RERUN_MODES))
        if unknown or not self.modes:
            raise RerunModeError(f"RerunSink: modes must be a non-empty subset of {', '.join(RERUN_MODES)}, got {sorted(self.modes)}")
        if "save" in self.modes and out_dir is None:
            raise RerunModeError("RerunSink: mode 'save' needs out_dir (where recording.rrd goes)")
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.connect_url = normalize_url(connect_url) if "connect" in self.modes else None
        self.application_id = application_id
        self.recording_id = recording_id or str(uuid.uuid4())
        self.recording_name = recording_name
        self.prefix = "/" + entity_prefix.strip("/") if entity_prefix.strip("/") else ""
        self.serve_port = serve_port
        self.spawn_port = spawn_port
        self.pose_rate_hz = pose_rate_hz
        self.min_interval_s = min_interval_s
        self.max_batch_rows = max_batch_rows
        self.print_fn = print_fn if print_fn is not None else (lambda s: print(s, file=sys.stderr, flush=True))
        self.background = background
        self.block_on_finish = block_on_finish
        self._ticket: Any = None
        self.served_url: str | None = None
        self.rows_sent = 0       # rows the recording received (known after finish)
        self.send_seconds = 0.0  # wall time of the run's thread inside start/chunk/finish
        self.error: str | None = None
        self._started = False
        self._finished = False
        # start the worker now: its imports overlap the model build of the run
        self._backend: _InlineBackend | _WorkerBackend = _worker() if background else _INLINE

    @property
    def rrd_path(self) -> Path | None:
        """``OUT_DIR/recording.rrd`` in ``save`` mode, else None."""
        return self.out_dir / "recording.rrd" if "save" in self.modes and self.out_dir is not None else None

    # ---------------------------------------------------------------- observer protocol

    def start(self, scenario: Any, built: Any, columns: tuple[str, ...], n_samples: int) -> None:
        """Check the modes (raises before the run when one cannot work), then open the recording."""
        t0 = time.perf_counter()
        check_rerun_modes(self.modes, self.connect_url)
        urls: list[str] = []
        if "spawn" in self.modes:
            urls.append(f"rerun+http://127.0.0.1:{self.spawn_port}/proxy")
        if "serve" in self.modes:
            self.served_url = self._backend.serve(self.serve_port, self.application_id)
            _SERVED_URLS.add(self.served_url)
            self.print_fn(f"rerun: serving on {self.served_url} (connect a viewer: rerun {self.served_url})")
            urls.append(self.served_url)
        if self.connect_url is not None:
            urls.append(self.connect_url)
        cfg = _WriterConfig(self.modes, self.rrd_path, tuple(urls), self.application_id, self.recording_id,
                            self.prefix, self.spawn_port, self.pose_rate_hz)
        info = _RunInfo(self.recording_name or scenario.name, json.dumps(scenario.to_dict(), indent=1),
                        float(scenario.sim.control_period), float(scenario.plant.backlash.half_width))
        self._columns = tuple(columns)
        self._pending: list[np.ndarray] = []
        self._pending_first: int | None = None
        self._pending_rows = 0
        self._last_send = time.perf_counter()
        self._backend.start(self.recording_id, cfg, info, built.model if self.pose_rate_hz > 0 else None,
                            self._columns)
        self._started = True
        self.send_seconds += time.perf_counter() - t0

    def chunk(self, rows: np.ndarray, first_row: int) -> None:
        """Buffer the rows; hand them over once ``min_interval_s`` of wall time passed since the last time.

        The runner's blocks are fresh arrays that it never writes again, so they are kept as they are.
        """
        if rows.shape[0] == 0 or not self._started:
            return
        t0 = time.perf_counter()
        self._pending.append(rows)
        if self._pending_first is None:
            self._pending_first = first_row
        self._pending_rows += rows.shape[0]
        if t0 - self._last_send >= self.min_interval_s or self._pending_rows >= self.max_batch_rows:
            self._hand_over()
            self._last_send = time.perf_counter()
        self.send_seconds += time.perf_counter() - t0

    def _hand_over(self) -> None:
        if not self._pending:
            return
        rows = self._pending[0] if len(self._pending) == 1 else np.concatenate(self._pending)
        first = self._pending_first or 0
        self._pending, self._pending_first, self._pending_rows = [], None, 0
        self._backend.send(self.recording_id, rows, first)

    def finish(self, traces: Mapping[str, np.ndarray], metrics: Mapping[str, Any]) -> None:
        """Send what is left, the late traces and the metrics; wait until the recording is flushed."""
        if not self._started or self._finished:
            return
        self._finished = True
        t0 = time.perf_counter()
        text = json.dumps({k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in metrics.items()},
                          indent=2, sort_keys=True, default=str)
        self._hand_over()
        late = {k: np.asarray(v) for k, v in traces.items() if k not in self._columns}
        needs = {x for d in _deferred_errors(self._columns) for x in _DERIVED[d][2:] if x}
        if late or needs:
            late.update({k: np.asarray(traces[k]) for k in needs | {"time"} if k in traces})
        self._ticket = self._backend.finish_start(self.recording_id, late, text)
        self.send_seconds += time.perf_counter() - t0
        if self.block_on_finish:
            self.wait()

    def wait(self, timeout: float = 300.0) -> None:
        """Wait until the recording is flushed and closed (``finish`` does it itself unless the sink
        was made with ``block_on_finish=False``, for a caller that overlaps the flush with its own
        work, e.g. the CLI writing traces.npz); sets :attr:`rows_sent`, or :attr:`error`."""
        if self._ticket is None:
            return
        t0 = time.perf_counter()
        ticket, self._ticket = self._ticket, None
        try:
            self.rows_sent = self._backend.finish_wait(ticket, timeout)
        except RerunModeError as exc:
            self.error = str(exc)
            where = f" ({self.rrd_path} may be incomplete)" if self.rrd_path is not None else ""
            self.print_fn(f"rerun: the recording failed: {exc}{where}; the run itself is kept")
        self.send_seconds += time.perf_counter() - t0
