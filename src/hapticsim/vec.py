"""Three-vectors as component triples, so every equation is written once for both a single run
and a batch of runs.

A vector is anything indexable with three components ``v[0], v[1], v[2]``:

- in a single run, a tuple of three Python floats (fast: about 1 µs a VE tick, against about
  13 µs for the same arithmetic on small NumPy arrays);
- in a batch of ``B`` runs, a NumPy array of shape ``(3, B)``, whose components are ``(B,)``.

Elementwise choices (``where``, ``minimum``, ...) go through an *ops* namespace picked from the
type of a component, :data:`SCALAR` or :data:`ARRAY`, in the manner of the array-API ``xp``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

Vec = Any
"""A 3-vector: a tuple of floats, or an array of shape (3, B)."""


def dot(a: Vec, b: Vec) -> Any:
    """Dot product a·b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def add(a: Vec, b: Vec) -> tuple:
    """a + b."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec, b: Vec) -> tuple:
    """a - b."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(s: Any, a: Vec) -> tuple:
    """s a, for a scalar (or a (B,) batch of scalars) s."""
    return (s * a[0], s * a[1], s * a[2])


class _ScalarOps:
    """Elementwise operations on Python floats."""

    @staticmethod
    def where(cond: bool, a: float, b: float) -> float:
        return a if cond else b

    minimum = staticmethod(min)
    maximum = staticmethod(max)
    sqrt = staticmethod(math.sqrt)
    floor = staticmethod(math.floor)

    @staticmethod
    def clip(v: float, lo: float, hi: float) -> float:
        return lo if v < lo else hi if v > hi else v


class _ArrayOps:
    """The same operations on NumPy arrays (one batch axis)."""

    where = staticmethod(np.where)
    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)
    sqrt = staticmethod(np.sqrt)
    floor = staticmethod(np.floor)
    clip = staticmethod(np.clip)


SCALAR = _ScalarOps()
ARRAY = _ArrayOps()


def ops_for(component: Any) -> _ScalarOps | _ArrayOps:
    """The ops namespace for a vector component or scalar: ARRAY for NumPy arrays, else SCALAR."""
    return ARRAY if isinstance(component, np.ndarray) else SCALAR
