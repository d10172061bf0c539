"""actuator-bench: a MuJoCo testbench for friction- and backlash-compensating control of an
electrical actuator (after "Adaptive Control of an Electrical Actuator").

Layers, bottom up (data flows one way; docs/architecture.md, the contracts in pyproject.toml):
``errors`` -> ``config`` (the scenario) / ``control`` (ops, laws, observers, sensors, controllers) ->
``plant`` (MJCF builder, native callbacks, drives, stepper) -> ``judge`` (metrics, analysis) ->
``outputs`` (files, figures, rerun) -> ``runs`` (step loop, recorder, batch, compare, sweep) ->
``studies`` (probes, identify, check, bench) -> ``api``, ``env`` -> ``cli``. ``control`` imports no MuJoCo.

The public API (``docs/api.md``): :func:`load_scenario`, :func:`run`, :func:`compare`,
:func:`sweep` (:mod:`actuator_bench.api`), the controller's :class:`ControllerContext` (of a
scenario: :func:`context_of`) and :class:`Measurement`, and the errors :class:`ScenarioError`,
:class:`PluginError`. They are imported on first use, so ``import actuator_bench.config.scenario`` stays
light. ``actuator_bench.compare`` and ``actuator_bench.sweep`` are the API *functions*; the modules
behind them are :mod:`actuator_bench.runs.compare` and :mod:`actuator_bench.runs.sweep`.
"""

from __future__ import annotations

from typing import Any

#: the package version: the one source of truth (pyproject.toml reads it into the distribution's metadata, which
#: ``actuator-bench --version`` prints)
__version__ = "0.1.0"

#: public name -> the module defining it (imported on first attribute access)
_EXPORTS: dict[str, str] = {
    "load_scenario": "api", "run": "api", "compare": "api", "sweep": "api",
    "Result": "api", "CompareResult": "api", "SweepResult": "api",
    "ControllerContext": "control.base", "context_of": "config.context", "Measurement": "control.sensors",
    "Scenario": "config.scenario", "ScenarioError": "errors", "PluginError": "control.plugins",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_EXPORTS))
