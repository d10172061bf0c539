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
    (tested in tests/test_vectorised.py). The scalar call costs ~0.5 us (math.exp: 0.1 us), the
    array call ~1.4 us for 64 elements (math.exp mapped over them: ~16 us).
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
from typing import Any, Callable

import numpy as np

__all__ = ["Ops", "FLOAT", "ARRAY", "of", "Batchable", "stack"]

_ndarray = np.ndarray
_float = np.float64


class Ops:
    """A namespace of elementwise operations (see the module docstring); :data:`FLOAT` and :data:`ARRAY` are the two."""

    __slots__ = ("name", "where", "where2", "sign", "sign_or", "clip", "exp", "tanh", "floor", "copysign")

    def __init__(self, name: str, **fns: Callable[..., Any]) -> None:
        self.name = name
        for k in self.__slots__[1:]:
            setattr(self, k, fns[k])

    def __repr__(self) -> str:
        return f"ops.{self.name}"

    def __reduce__(self) -> str:  # pickled by reference (module-level singletons)
        return self.name


# ---------------------------------------------------------------------------- floats (one simulation)

def _f_where(cond: Any, a: Any, b: Any) -> Any:
    return a if cond else b


def _f_where2(cond: Any, a1: Any, b1: Any, a2: Any, b2: Any) -> tuple[Any, Any]:
    return (a1, a2) if cond else (b1, b2)


def _f_sign(x: float) -> float:
    # numpy.sign's values: +0.0 for +-0.0, NaN for NaN
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


def _f_sign_or(x: float, default: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else default)


def _f_clip(x: float, lo: float, hi: float) -> float:
    return hi if x > hi else (lo if x < lo else x)


def _f_exp(x: float) -> float:
    return float(_np_exp(x))


def _f_tanh(x: float) -> float:
    return float(_np_tanh(x))


_np_exp, _np_tanh = np.exp, np.tanh

FLOAT = Ops("FLOAT", where=_f_where, where2=_f_where2, sign=_f_sign, sign_or=_f_sign_or, clip=_f_clip,
            exp=_f_exp, tanh=_f_tanh, floor=math.floor, copysign=math.copysign)


# ---------------------------------------------------------------------------- arrays (a batch)

def _libm(fn: Callable[[float], float]) -> Callable[[Any], np.ndarray]:
    """Elementwise ``fn`` (a :mod:`math` function) over an array: the bits of the scalar path."""

    def apply(x: Any) -> np.ndarray:
        x = np.asarray(x, dtype=_float)
        return np.fromiter(map(fn, x.ravel().tolist()), _float, x.size).reshape(x.shape)

    apply.__name__ = fn.__name__
    apply.__doc__ = f"math.{fn.__name__} applied elementwise (bit-identical to the float path)."
    return apply


def _a_where(cond: Any, a: Any, b: Any) -> np.ndarray:
    return np.where(cond, a, b)


def _a_where2(cond: Any, a1: Any, b1: Any, a2: Any, b2: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.where(cond, a1, b1), np.where(cond, a2, b2)



def _a_sign_or(x: np.ndarray, default: Any) -> np.ndarray:
    return np.where(x > 0.0, 1.0, np.where(x < 0.0, -1.0, default))


def _a_clip(x: np.ndarray, lo: Any, hi: Any) -> np.ndarray:
    return np.where(x > hi, hi, np.where(x < lo, lo, x))


ARRAY = Ops("ARRAY", where=_a_where, where2=_a_where2, sign=np.sign, sign_or=_a_sign_or, clip=_a_clip,
            exp=np.exp, tanh=np.tanh, floor=np.floor, copysign=np.copysign)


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
    ``_DERIVED``
        values computed from the parameters by :meth:`_derive` (e.g. "does any element need this
        branch?"), recomputed after stacking.
    everything else
        a number (float or int: a parameter or a state, becomes a float64 array of shape (nsim,))
        or another :class:`Batchable` (stacked recursively).
    """

    __slots__ = ("op",)
    _STRUCT: tuple[str, ...] = ()
    _DERIVED: tuple[str, ...] = ()

    def _derive(self) -> None:
        """(Re)compute the ``_DERIVED`` attributes from the parameters; works on floats and arrays."""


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
        raise ValueError(f"stack: {where}: instances of different classes ({', '.join(kinds)}) cannot be stacked")
    if not isinstance(objs[0], Batchable):
        raise TypeError(f"stack: {where}: {cls.__name__} is not Batchable")
    out = cls.__new__(cls)
    for name in _slot_names(cls):
        path = f"{where}.{name}"
        if name == "op":
            out.op = ARRAY
            continue
        if name in cls._DERIVED:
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
    out._derive()
    return out
