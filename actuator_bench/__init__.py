"""actuator-bench: a MuJoCo testbench for friction- and backlash-compensating control of an
electrical actuator (after "Adaptive Control of an Electrical Actuator").

Rooms (one concept each; data flows one way): ``scenario`` -> ``model`` -> ``plant`` ->
``sensors`` -> ``controllers`` -> ``runner`` -> ``recorder``/``metrics`` -> files. ``laws``,
``sensors`` and ``controllers`` import no MuJoCo.
"""

__version__ = "0.1.0"
