"""Plug-in controllers: a controller kind that names Python code outside the package.

``controller.kind`` may be, besides a registered kind (:data:`actuator_bench.control.registry.REGISTRY`):

* an **import path** ``package.module:Name`` (the module importable from ``sys.path``; ``Name`` may
  be dotted, ``module:Outer.Inner``);
* a **file path** ``path/to/file.py:Name`` (relative paths are taken from the current directory and
  recorded absolute in the resolved scenario): the file is imported as a module of its own;
* the name of an **entry point** of group :data:`GROUP` (``actuator_bench.controllers``) of an
  installed distribution (a built-in name always means the built-in).

``Name`` is called with one :class:`~actuator_bench.control.base.ControllerContext` (``params``: the
free-form mapping under ``controller.params``; ``nominal``; ``control_period`` [s];
``gear_ratio`` [-]; ``motor_count`` [-]; ``torque_limit`` [N*m, output shaft]) and returns an object
with ``update(measurement) -> float`` (the output-shaft torque [N*m] for the coming control period)
and optionally ``signals() -> dict`` (internal signals recorded as traces). :class:`PluginController`
wraps that object: it checks what the plug-in returns and turns any failure into one
:class:`PluginError` line naming the plug-in. The user's guide is ``docs/api.md``.

A plug-in is a kind too, :data:`PLUGIN_KIND`: it reads ``controller.params`` only and has no linear model.
This module imports nothing of the package but :mod:`actuator_bench.errors` and :mod:`actuator_bench.control.base`
(the scenario validates kinds with it, the registry builds plug-ins with it).

Example
-------
>>> is_import_path("my_pkg.ctrl:Mine"), is_import_path("my_kind")
(True, False)
>>> try:
...     canonical_kind("not a module:Name")
... except PluginError as exc:
...     print(exc.expected[:50])
'not a module' is neither a dotted module name (pa
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import math
import numbers
import os
import re
import sys
from collections.abc import Callable, Mapping
from typing import Any

from ..errors import ScenarioError, did_you_mean
from .base import Kind, NoLinearModel

#: the entry-point group installed distributions register controllers under
GROUP = "actuator_bench.controllers"
#: the name of the plug-in kind (:data:`PLUGIN_KIND`): what the refusals say reads ``controller.params``
PLUGIN = "plug-in"
#: what a plug-in signal (trace) name must look like
SIGNAL_NAME = re.compile(r"^[a-z][a-z0-9_]{0,63}$")

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class PluginError(ScenarioError):
    """A plug-in controller cannot be loaded, built or run: one line naming it (exit status 2 in the CLI).

    A :class:`~actuator_bench.errors.ScenarioError` whose ``key`` is ``controller.kind``, ``value`` the
    plug-in's kind and ``expected`` what went wrong.

    Parameters
    ----------
    plugin : str
        The plug-in's kind (``package.module:Name``, ``path/to/file.py:Name`` or an entry point).
    problem : str
        What went wrong (the import, the factory, ``update`` or ``signals``, at which time).

    Examples
    --------
    >>> str(PluginError("x.py:C", "update() raised ZeroDivisionError: division by zero at t=0.001 s"))
    "controller.kind 'x.py:C': update() raised ZeroDivisionError: division by zero at t=0.001 s"
    """

    def __init__(self, plugin: str, problem: str) -> None:
        self.key = "controller.kind"
        self.value = plugin
        self.expected = problem
        ValueError.__init__(self, f"controller.kind {plugin!r}: {problem}")


def is_import_path(kind: str) -> bool:
    """``kind`` has the import-path or file-path form (``left:Name``); nothing is imported."""
    return ":" in kind


def entry_point_names() -> list[str]:
    """Names of the installed entry points of group :data:`GROUP`, sorted."""
    return sorted({ep.name for ep in importlib.metadata.entry_points(group=GROUP)})


def is_plugin_kind(kind: str) -> bool:
    """``kind`` names a plug-in: an import or file path, or an installed entry point (nothing is imported)."""
    return is_import_path(kind) or kind in entry_point_names()


def _split(kind: str) -> tuple[str, str, bool]:
    """(module or file, attribute path, is a file) of an import-path kind; syntax errors raise PluginError."""
    left, _, attr = kind.rpartition(":")
    left = left.strip()
    attr = attr.strip()
    if not attr or not all(_IDENT.match(p) for p in attr.split(".")):
        raise PluginError(kind, f"{attr!r} after the last ':' is not a (dotted) Python name")
    is_file = left.endswith(".py") or "/" in left or os.sep in left
    if not is_file and not all(_IDENT.match(p) for p in left.split(".")):
        raise PluginError(kind, f"{left!r} is neither a dotted module name (package.module:Name) nor a file path "
                                "ending in .py (path/to/file.py:Name)")
    if is_file and not left.endswith(".py"):
        raise PluginError(kind, f"the file {left!r} does not end in .py (path/to/file.py:Name)")
    return left, attr, is_file


def canonical_kind(kind: str) -> str:
    """``kind`` with a file path made absolute (from the current directory); other kinds unchanged."""
    if not is_import_path(kind):
        return kind
    left, attr, is_file = _split(kind)
    return f"{os.path.abspath(left)}:{attr}" if is_file else f"{left}:{attr}"


_FILE_MODULES: dict[tuple[str, int], Any] = {}


def _import_file(kind: str, path: str) -> Any:
    """Import the file at ``path`` as a module of its own (cached by path and modification time)."""
    if not os.path.isfile(path):
        raise PluginError(kind, f"no such file {path!r}")
    stamp = (path, os.stat(path).st_mtime_ns)
    if stamp in _FILE_MODULES:
        return _FILE_MODULES[stamp]
    stem = re.sub(r"\W", "_", os.path.splitext(os.path.basename(path))[0])
    name = f"_actuator_bench_plugin_{hashlib.sha1(path.encode()).hexdigest()[:12]}_{stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(kind, f"cannot import the file {path!r} as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module          # (dataclasses and pickling inside the module look it up)
    # the modules beside the file are importable from it, as beside a script run with python (appended, not
    # prepended: a file named like an installed module does not shadow it)
    folder = os.path.dirname(path)
    if folder not in sys.path:
        sys.path.append(folder)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        sys.modules.pop(name, None)
        raise PluginError(kind, f"importing {path!r} raised {_exc_text(exc)}") from exc
    _FILE_MODULES[stamp] = module
    return module


def _exc_text(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def resolve(kind: str) -> Callable[..., Any]:
    """The factory a plug-in kind names (imported now); any failure raises :class:`PluginError`."""
    if is_import_path(kind):
        left, attr, is_file = _split(kind)
        if is_file:
            module = _import_file(kind, os.path.abspath(left))
        else:
            try:
                module = importlib.import_module(left)
            except Exception as exc:
                raise PluginError(kind, f"cannot import module {left!r} ({_exc_text(exc)})") from exc
        obj: Any = module
        for part in attr.split("."):
            try:
                obj = getattr(obj, part)
            except AttributeError:
                hint = did_you_mean(part, [n for n in dir(obj) if not n.startswith("_")])
                raise PluginError(kind, f"{left!r} has no attribute {attr!r}" + (f"; {hint}" if hint else "")) from None
    else:
        eps = [ep for ep in importlib.metadata.entry_points(group=GROUP) if ep.name == kind]
        if not eps:
            raise PluginError(kind, f"no entry point {kind!r} in group {GROUP} (installed: "
                                    f"{', '.join(entry_point_names()) or 'none'})")
        if len({ep.value for ep in eps}) > 1:
            raise PluginError(kind, f"{len(eps)} installed distributions register entry point {kind!r} in group {GROUP}: "
                                    + ", ".join(sorted({ep.value for ep in eps})))
        try:
            obj = eps[0].load()
        except Exception as exc:
            raise PluginError(kind, f"loading entry point {eps[0].value!r} raised {_exc_text(exc)}") from exc
    if not callable(obj):
        raise PluginError(kind, f"{type(obj).__name__} object is not callable: expected a class or a factory called "
                                "with the controller context")
    return obj


def build(kind: str, factory: Callable[..., Any], ctx: Any) -> PluginController:
    """``factory(ctx)`` wrapped as a :class:`PluginController`; a factory that raises, or an object
    without ``update``, raises :class:`PluginError` naming ``kind``."""
    try:
        obj = factory(ctx)
    except PluginError:
        raise
    except Exception as exc:
        raise PluginError(kind, f"building it (called with the controller context) raised {_exc_text(exc)}") from exc
    return PluginController(kind, obj)


def _real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


class PluginController:
    """A plug-in's controller object seen through the interface the runner uses (see
    :class:`actuator_bench.control.base.Controller`), with its results checked.

    ``SIGNAL_NAMES`` are the keys of one ``signals()`` call made right after the plug-in is built
    (none without ``signals``): every later call must return exactly these keys, each a real number.
    ``update`` must return a finite real number (a numpy scalar or size-1 array counts as its
    element). Any exception of the plug-in, or a value that breaks these rules, raises
    :class:`PluginError` with the time of the control step.
    """

    __slots__ = ("kind", "obj", "SIGNAL_NAMES", "_update", "_signals", "_time")

    def __init__(self, kind: str, obj: Any) -> None:
        self.kind = kind
        self.obj = obj
        self._time = float("nan")
        update = getattr(obj, "update", None)
        if not callable(update):
            raise PluginError(kind, f"the {type(obj).__name__} object its factory returned has no update(measurement) "
                                    "method")
        self._update = update
        signals = getattr(obj, "signals", None)
        if signals is not None and not callable(signals):
            raise PluginError(kind, f"{type(obj).__name__}.signals is not a method (expected signals() -> dict)")
        self._signals = signals
        self.SIGNAL_NAMES: tuple[str, ...] = ()
        if signals is not None:
            first = self._call_signals("right after it was built")
            for name in first:
                if not isinstance(name, str) or not SIGNAL_NAME.match(name):
                    raise PluginError(kind, f"signal name {name!r}: expected lower-case letters, digits and '_' "
                                            "(a letter first, at most 64 characters)")
            self.SIGNAL_NAMES = tuple(first)

    def _call_signals(self, when: str) -> Mapping[Any, Any]:
        try:
            out = self._signals()   # type: ignore[misc]
        except Exception as exc:
            raise PluginError(self.kind, f"signals() raised {_exc_text(exc)} {when}") from exc
        if not isinstance(out, Mapping):
            raise PluginError(self.kind, f"signals() returned a {type(out).__name__} {when}: expected a dict "
                                         "{name: value}")
        return out

    def update(self, meas: Any) -> float:
        """The plug-in's command [N*m, output shaft] for ``meas``, checked to be a finite real number."""
        t = meas.time
        self._time = t
        try:
            u = self._update(meas)
        except Exception as exc:
            raise PluginError(self.kind, f"update() raised {_exc_text(exc)} at t={t:.6g} s") from exc
        if type(u).__module__ == "numpy" and getattr(u, "size", 0) == 1 and hasattr(u, "item"):
            u = u.item()          # a numpy scalar or size-1 array: its element
        if not _real(u):
            raise PluginError(self.kind, f"update() returned {u!r} at t={t:.6g} s: expected a real number (the "
                                         "output-shaft torque [N*m])")
        u = float(u)
        if not math.isfinite(u):
            raise PluginError(self.kind, f"update() returned {u!r} at t={t:.6g} s: expected a finite torque [N*m]")
        return u

    def signal_values(self) -> tuple[float, ...]:
        """The plug-in's signals in ``SIGNAL_NAMES`` order (checked)."""
        if not self.SIGNAL_NAMES:
            return ()
        when = f"at t={self._time:.6g} s"
        d = self._call_signals(when)
        if len(d) != len(self.SIGNAL_NAMES) or any(n not in d for n in self.SIGNAL_NAMES):
            raise PluginError(self.kind, f"signals() returned the keys {sorted(map(str, d))} {when}: expected "
                                         f"{sorted(self.SIGNAL_NAMES)} (those of its first call)")
        out = []
        for n in self.SIGNAL_NAMES:
            v = d[n]
            if not _real(v):
                raise PluginError(self.kind, f"signals()[{n!r}] = {v!r} {when}: expected a real number")
            out.append(float(v))
        return tuple(out)

    def signals(self) -> dict[str, float]:
        """The plug-in's signals as a dict (checked)."""
        return dict(zip(self.SIGNAL_NAMES, self.signal_values()))


def _no_linear_model(ctx: Any) -> NoLinearModel:
    return NoLinearModel("a built-in kind for analyze (a plug-in has no linear model)")


#: every plug-in is this kind: it reads ``controller.params`` (its own, free-form) and nothing else of the
#: controller section; it has no linear model; the kind string names its class (:func:`resolve`)
PLUGIN_KIND = Kind(name=PLUGIN, controller=None, law="your own controller (docs/api.md)", family="plug-in",
                   reads=("params",), linear=_no_linear_model)
