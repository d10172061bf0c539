"""The field helper every scenario section is written with, and the numeric limits its bounds name.

A scenario section is a frozen dataclass whose fields are made by :func:`param`: a default, the unit
(SI), one line of meaning (it becomes the YAML comment of the key in a written ``scenario.yaml``) and
the allowed range, which the loader checks (:mod:`actuator_bench.config.validation`). The sections
live in the room that uses them (the sensors', the reference's, the nominal model's and each
controller kind's in :mod:`actuator_bench.control`; the plant's, the time base's and the judge's in
:mod:`actuator_bench.config.sections`); this module sits below both, beside :mod:`actuator_bench.errors`.

Example
-------
>>> from dataclasses import dataclass, fields
>>> @dataclass(frozen=True)
... class Gains:
...     kp: float = param(10.0, "N*m/rad", "proportional gain", ge=0)
>>> f = fields(Gains)[0]
>>> f.default, f.metadata["unit"], f.metadata["ge"]
(10.0, 'N*m/rad', 0)
"""

from __future__ import annotations

import copy
from dataclasses import field
from typing import Any

__all__ = ["param", "BOUNDS", "MJ_MINVAL", "MJ_MAXVAL", "DBL_MAX", "SQRT_DBL_MAX", "DBL_MIN"]

#: MuJoCo's ``mjMINVAL`` (mjtype.h; tests check it against ``mujoco.mjMINVAL``): the smallest value it
#: allows "in any denominator": its compiler refuses a body inertia at or below it, and a smaller
#: time step, resistance, inductance or motor constant it would clamp (silently) or divide by
MJ_MINVAL = 1.0e-15
#: MuJoCo's ``mjMAXVAL``: the largest |qpos|, |qvel|, |qacc| and |ctrl| it accepts; a larger value is
#: reported as an instability (mjWARN_BAD*) and the state reset
MJ_MAXVAL = 1.0e10
#: the largest double, and the largest whose square is one (sys.float_info.max, its square root)
DBL_MAX = 1.7976931348623157e308
SQRT_DBL_MAX = 1.3407807929942596e154
#: the smallest positive normal double (sys.float_info.min)
DBL_MIN = 2.2250738585072014e-308

#: the bound names a field may carry (exclusive gt/lt, inclusive ge/le)
BOUNDS = ("gt", "ge", "lt", "le")


def param(default: Any, unit: str, doc: str, *, gt: float | None = None, ge: float | None = None,
          le: float | None = None, lt: float | None = None, choices: tuple[str, ...] | None = None,
          optional: bool = False) -> Any:
    """A scenario field: default, unit, meaning and the allowed range (checked by the loader).

    Parameters
    ----------
    default : object
        The value when the key is not given (a dict default, a free-form mapping, is copied for each instance).
    unit : str
        SI unit of the value (``"-"``: none).
    doc : str
        One line: what the key means (the comment of the key in a written scenario).
    gt, ge, le, lt : float, optional
        Bounds: greater than, greater or equal, less or equal, less than.
    choices : tuple of str, optional
        The allowed strings.
    optional : bool
        null is allowed (an absent feature, or "the default rule").

    Returns
    -------
    dataclasses.Field
        The field, its metadata holding ``unit``, ``doc``, the bounds, ``choices`` and ``optional``.

    Which controller kinds read a ``controller.*`` key is not a field's business: each kind declares
    the keys it reads (:class:`actuator_bench.control.base.Kind`).
    """
    meta = dict(unit=unit, doc=doc, gt=gt, ge=ge, le=le, lt=lt, choices=choices, optional=optional)
    if isinstance(default, dict):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)
