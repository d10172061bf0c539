"""``python -m actuator_bench`` = the ``actuator-bench`` command."""

from .cli import entry

entry()
