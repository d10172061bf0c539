"""The few elementwise operations the laws need, for one simulation (floats) or a batch (arrays).

Every per-step law, observer and controller of the package is written once, against an *ops
namespace* ``op`` with the functions below, and runs unchanged on

* Python floats with :data:`FLOAT` (``math`` and conditional expressions: one simulation), and
* numpy float64 arrays of shape ``(nsim,)`` with :data:`ARRAY` (a batch of simulations),

giving **bit-identical results element-wise**. Arithmetic (``+ - * /``), comparisons, ``abs()``
and ``&``/``|`` on the comparison results are written as plain operators in the laws: they are
exact IEEE operations in both Python and numpy. What differs between the two worlds is behind
this namespace:

``where(cond, a, b)``
    ``a`` where ``cond`` else ``b`` (both are evaluated: the laws compute every branch).
``where2(cond, a1, b1, a2, b2)``
    ``(where(cond, a1, b1), where(cond, a2, b2))`` in one call (two state variables switched together).
``sign(x)``
    1.0, -1.0, +0.0 for +-0.0, NaN for NaN: ``numpy.sign`` (one ufunc) and its float twin.
``sign_or(x, default)``
    1.0 / -1.0 for x > 0 / x < 0, else ``default`` (x = 0 or NaN).
``clip(x, lo, hi)``
    ``hi`` where x > hi, ``lo`` where x < lo, else x (NaN passes through).
``exp(x)``, ``tanh(x)``
    numpy's ``exp``/``tanh`` in both worlds (a float goes through the same ufunc and comes back as
    a float). numpy's SIMD kernels differ from libm's ``math.exp`` in the last bit for a few
    percent of inputs on AVX-512 machines, so mixing the two would break batch = single-run
    equivalence; numpy's kernel gives the same bits for a scalar as for any element of an array
    (tested in tests/test_vectorised.py). The scalar call is slower than ``math.exp``, the price of
    batch = single-run equivalence.
``copysign(x, y)``
    |x| with the sign bit of y (IEEE, exact in both worlds; -0.0 and +0.0 keep their sign).
``floor(x)``
    ``math.floor`` (an int for floats: exact in arithmetic for |x| < 2**53) / ``numpy.floor``
    (the same values; -0.0 where ``math.floor`` gives the int 0).

Rules the laws follow so that one source line gives the same bits in both worlds: no ``x**n``
(write ``x*x``; numpy's ``power`` is not libm's ``pow``), no fused or reordered operations, no
``not``/``~``/``and``/``or`` on values (use comparisons combined with ``&``/``|``), no in-place
updates of state arrays (``x = x + y``, never ``x += y``), and no Python ``if`` on a state,
measurement or parameter value (only on construction-time structural options).

Example
-------
>>> import numpy as np
>>> x = [-1.5, -0.0, 0.0, 0.25, 3.0]
>>> [FLOAT.sign(v) for v in x] == ARRAY.sign(np.array(x)).tolist()
True
>>> [FLOAT.exp(-v) for v in x] == ARRAY.exp(-np.array(x)).tolist()
True
>>> of(0.5) is FLOAT, of(np.zeros(3)) is ARRAY
(True, True)
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

__all__ = ["Ops", "FLOAT", "ARRAY", "of", "Batchable", "stack"]

_ndarray = np.ndarray
_float = np.float64
_np_exp, _np_tanh = np.exp, np.tanh


class Ops(Protocol):
    """The elementwise operations the laws use (see the module docstring); :data:`FLOAT` and :data:`ARRAY` implement it."""

    name: str

    def where(self, cond: Any, a: Any, b: Any) -> Any: ...

    def where2(self, cond: Any, a1: Any, b1: Any, a2: Any, b2: Any) -> tuple[Any, Any]: ...

    def sign(self, x: Any) -> Any: ...

    def sign_or(self, x: Any, default: Any) -> Any: ...

    def clip(self, x: Any, lo: Any, hi: Any) -> Any: ...

    def exp(self, x: Any) -> Any: ...

    def tanh(self, x: Any) -> Any: ...

    def floor(self, x: Any) -> Any: ...

    def copysign(self, x: Any, y: Any) -> Any: ...


class _FloatOps:
    """:class:`Ops` on Python floats: one simulation."""

    name = "FLOAT"

    @staticmethod
    def where(cond: Any, a: Any, b: Any) -> Any:
        return a if cond else b

    @staticmethod
    def where2(cond: Any, a1: Any, b1: Any, a2: Any, b2: Any) -> tuple[Any, Any]:
        return (a1, a2) if cond else (b1, b2)

    @staticmethod
    def sign(x: float) -> float:
        # numpy.sign's values: +0.0 for +-0.0, NaN for NaN
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))

    @staticmethod
    def sign_or(x: float, default: float) -> float:
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else default)

    @staticmethod
    def clip(x: float, lo: float, hi: float) -> float:
        return hi if x > hi else (lo if x < lo else x)

    @staticmethod
    def exp(x: float) -> float:
        return float(_np_exp(x))

    @staticmethod
    def tanh(x: float) -> float:
        return float(_np_tanh(x))

    floor = staticmethod(math.floor)
    copysign = staticmethod(math.copysign)

    def __repr__(self) -> str:
        return "ops.FLOAT"

    def __reduce__(self) -> str:  # pickled by reference (a module-level singleton)
        return "FLOAT"


class _ArrayOps:
    """:class:`Ops` on numpy float64 arrays of shape (nsim,): a batch."""

    name = "ARRAY"

    @staticmethod
    def where(cond: Any, a: Any, b: Any) -> np.ndarray:
        return np.where(cond, a, b)

    @staticmethod
    def where2(cond: Any, a1: Any, b1: Any, a2: Any, b2: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.where(cond, a1, b1), np.where(cond, a2, b2)

    sign = staticmethod(np.sign)

    @staticmethod
    def sign_or(x: np.ndarray, default: Any) -> np.ndarray:
        return np.where(x > 0.0, 1.0, np.where(x < 0.0, -1.0, default))

    @staticmethod
    def clip(x: np.ndarray, lo: Any, hi: Any) -> np.ndarray:
        return np.where(x > hi, hi, np.where(x < lo, lo, x))

    exp = staticmethod(np.exp)
    tanh = staticmethod(np.tanh)
    floor = staticmethod(np.floor)
    copysign = staticmethod(np.copysign)

    def __repr__(self) -> str:
        return "ops.ARRAY"

    def __reduce__(self) -> str:  # pickled by reference (a module-level singleton)
        return "ARRAY"


FLOAT: Ops = _FloatOps()
ARRAY: Ops = _ArrayOps()


def of(x: Any) -> Ops:
    """:data:`ARRAY` if ``x`` is a numpy array, else :data:`FLOAT` (numpy scalars count as floats)."""
    return ARRAY if isinstance(x, _ndarray) else FLOAT


# ---------------------------------------------------------------------------- batch objects

class Batchable:
    """Base of the stateful law objects (observers, controllers) that :func:`stack` can batch.

    A subclass lists every attribute in ``__slots__``; the slot ``op`` holds its ops namespace
    (:data:`FLOAT` when built, :data:`ARRAY` once stacked). Class attributes classify the others:

    ``_STRUCT``
        construction-time structural options (strings, bools choosing a code path): equal in every
        instance that is stacked, kept as they are.
    ``_STACK_BASE``
        True on a class whose subclasses differ from it only in how they are built (class attributes
        read at construction; no slot, no method of the law): instances of different such subclasses
        stack together as that class (the kinds ``paper``, ``paper_smooth``, ``paper_smooth_w`` are one
        eq (42) law).
    everything else
        a number (float or int: a parameter or a state, becomes a float64 array of shape (nsim,))
        or another :class:`Batchable` (stacked recursively).
    """

    __slots__ = ("op",)
    _STRUCT: tuple[str, ...] = ()
    _STACK_BASE: bool = False


def _stack_class(cls: type) -> type:
    """The class instances of ``cls`` stack as with instances of its siblings: its nearest ``_STACK_BASE`` class."""
    for c in cls.__mro__:
        if c.__dict__.get("_STACK_BASE", False):
            return c
    return cls


def _slot_names(cls: type) -> list[str]:
    names: list[str] = []
    for c in reversed(cls.__mro__):
        for n in c.__dict__.get("__slots__", ()):
            if n not in names:
                names.append(n)
    return names


def stack(objs: list[Any], _path: str = "") -> Any:
    """One object of the same class whose numbers are (nsim,) arrays of ``objs``' values, with :data:`ARRAY` ops.

    All of ``objs`` must be of the same class and agree on every ``_STRUCT`` option (a
    :class:`ValueError` names the first difference); sub-objects are stacked recursively. The
    inputs are not modified and share no state with the result.
    """
    objs = list(objs)
    if not objs:
        raise ValueError("stack: nothing to stack")
    cls = type(objs[0])
    where = _path or cls.__name__
    kinds = sorted({type(o).__name__ for o in objs})
    if len(kinds) > 1:
        bases = {_stack_class(type(o)) for o in objs}
        if len(bases) > 1:
            raise ValueError(f"stack: {where}: instances of different classes ({', '.join(kinds)}) cannot be stacked")
        cls = bases.pop()   # subclasses that differ only in how they are built: one law
    if not isinstance(objs[0], Batchable):
        raise TypeError(f"stack: {where}: {cls.__name__} is not Batchable")
    out = object.__new__(cls)
    for name in _slot_names(cls):
        path = f"{where}.{name}"
        if name == "op":
            out.op = ARRAY
            continue
        vals = [getattr(o, name) for o in objs]
        v0 = vals[0]
        if name in cls._STRUCT:
            for v in vals[1:]:
                if v != v0:
                    raise ValueError(f"stack: {path} differs between instances: {v0!r} vs {v!r}")
            setattr(out, name, v0)
        elif isinstance(v0, Batchable):
            setattr(out, name, stack(vals, path))
        else:
            for v in vals:
                if isinstance(v, bool) or not isinstance(v, (float, int, np.floating, np.integer)):
                    raise TypeError(f"stack: {path}: expected a number in every instance, got {v!r}")
            setattr(out, name, np.array(vals, dtype=_float))
    return out
