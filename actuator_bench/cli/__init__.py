"""The ``actuator-bench`` command: argparse sub-commands, one module each, and one exit-status mapping.

The top layer: may import everything; nothing but :mod:`actuator_bench.__main__` imports it. The console
script is ``actuator_bench.cli:entry``.

* :mod:`.app` - :func:`main` (argv -> exit status) and :func:`entry` (the console script);
* :mod:`.parser` - the parser: ``--version`` and a sub-parser per command, made by the command's module;
* :mod:`.exits` - the exit statuses (0 success, 2 bad input, 3 diverged, 130/143 SIGINT/SIGTERM) and the
  one place where a command's outcome or exception becomes one;
* :mod:`.options` - the option groups several commands share (SCENARIO/``--set``/``--nominal``, ``--out``,
  ``--rerun``..., ``--quiet``), and what they need before a command runs;
* :mod:`.argparsing` - the parser class (a usage error is one line, exit 2, with a did-you-mean);
* :mod:`.common`, :mod:`.live`, :mod:`.progress` - what the handlers share: the scenario, ``--set``
  refusals, the stop lines; ``--rerun``'s sinks; the one progress reporter;
* one module per command: :mod:`.run`, :mod:`.compare`, :mod:`.sweep`, :mod:`.suite`, :mod:`.analyze`,
  :mod:`.figures`, :mod:`.identify`, :mod:`.probe`, :mod:`.check`, :mod:`.reproduce`, :mod:`.bench` (``register``: its sub-parser;
  ``handle``: the command).

Examples::

    actuator-bench run paper_simulation --out runs/paper
    actuator-bench run my.yaml --set plant.backlash.half_width=0.02 --set controller.kp=20
    actuator-bench compare paper_simulation --variants pd,paper --out runs/cmp
    actuator-bench run paper_simulation --set controller.kind=my_ctrl.py:Mine --set controller.params.gain=3
    actuator-bench suite --kinds pd,pid_ff,dob --out runs/suite
    actuator-bench probe friction paper_simulation --out runs/probe
    actuator-bench probe backlash paper_simulation --out runs/probe
    actuator-bench probe motor paper_simulation --set plant.motors.drive=voltage
    actuator-bench probe presliding paper_simulation --set plant.friction.model=lugre
    actuator-bench identify paper_experiment --set plant.friction.coulomb=6.5 --out runs/id
    actuator-bench compare paper_experiment --nominal runs/id/nominal.yaml --variants coulomb_ff,pid_ff
    actuator-bench reproduce lugre1995 --out runs/lugre1995
    actuator-bench bench --json
"""

from .app import entry, main

__all__ = ["entry", "main"]
