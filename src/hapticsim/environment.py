"""Virtual environments (VEs) rendered by the sampled side: a unilateral wall, a bilateral
spring-damper to an anchor, and free space.

Each VE maps the sampled handle position ``x(k)`` and its last displacement ``Δx(k)`` to
``f2(k)``, the force the device exerts ON the VE (the paper's sign convention, see
:mod:`.passivity`); the VE pushes the device with ``-f2``. Rates are backward differences
``Δx / T``. Positions are in the VE frame (metres from the handle's home, device axes).

Parameters may be floats or, for a batch, arrays of shape (B,): the arithmetic is the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .vec import Vec, dot, ops_for, scale


@dataclass(frozen=True)
class Wall:
    """Half-space wall ``{x : n·x < offset}`` with a spring K and a damper B on penetration.

    Penetration ``δ = offset - n·x`` [m] (> 0 inside), rate ``δ' = -n·Δx / T`` [m/s]. Inside,
    the wall pushes the device out along ``n`` with ``max(K δ + B δ', 0)`` N: a wall can only
    push, so a damper on a withdrawing handle does not pull it back in. Outside, no force.
    ``n`` is the unit outward normal (pointing into free space).
    """

    normal: Vec
    offset: Any
    stiffness: Any
    damping: Any
    sample_period: float

    def force(self, x: Vec, dx: Vec) -> tuple:
        """f2(k) [N], the force on the VE (= minus the force on the device)."""
        ops = ops_for(x[0])
        n = self.normal
        depth = penetration(n, self.offset, x)
        push = self.stiffness * depth - self.damping * dot(n, dx) / self.sample_period
        push = ops.where(depth > 0.0, ops.maximum(push, 0.0), 0.0)
        return scale(-push, n)


def penetration(normal: Vec, offset: Any, x: Vec) -> Any:
    """δ = offset - n·x [m]: depth inside the wall of unit normal n (negative outside)."""
    return offset - dot(normal, x)


@dataclass(frozen=True)
class Spring:
    """Bilateral spring-damper to ``anchor``: ``f2 = K (x - anchor) + B Δx / T`` [N].

    This is the sampled wall of Colgate & Schenkel's passivity condition ``b > K T/2 + |B|``.
    """

    anchor: Vec
    stiffness: Any
    damping: Any
    sample_period: float

    def force(self, x: Vec, dx: Vec) -> tuple:
        """f2(k) [N]."""
        a = self.anchor
        k, b = self.stiffness, self.damping / self.sample_period
        return (
            k * (x[0] - a[0]) + b * dx[0],
            k * (x[1] - a[1]) + b * dx[1],
            k * (x[2] - a[2]) + b * dx[2],
        )


@dataclass(frozen=True)
class FreeSpace:
    """No VE force at all."""

    sample_period: float

    def force(self, x: Vec, dx: Vec) -> tuple:
        """f2(k) = 0."""
        return scale(0.0, x)


Environment = Wall | Spring | FreeSpace


def unit(v: Vec) -> tuple[float, float, float]:
    """v / |v| for a plain 3-vector of floats; raises ValueError for a zero vector."""
    n = math.sqrt(dot(v, v))
    if not n > 0.0:
        raise ValueError("normal must be a non-zero vector")
    return (v[0] / n, v[1] / n, v[2] / n)


def make_environment(cfg: Any, sample_period: float) -> Environment:
    """Build the VE named by ``cfg.type`` (``wall``, ``spring`` or ``free``) from a scenario's
    environment section."""
    if cfg.type == "wall":
        return Wall(unit(cfg.normal), cfg.offset, cfg.stiffness, cfg.damping, sample_period)
    if cfg.type == "spring":
        return Spring(tuple(cfg.anchor), cfg.stiffness, cfg.damping, sample_period)
    return FreeSpace(sample_period)
