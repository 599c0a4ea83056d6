"""The unilateral wall: a half-space with a spring and a damper on penetration."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from ...settings import NORMAL_MIN, WORKSPACE_MAX, Direction, F, bound, key, section
from ...vec import Vec, dot, ops_for, scale
from . import EnvironmentSettings, Surface, register, unit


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

    def reset(self, like: Vec) -> None:
        """A run starts (this VE keeps no state)."""

    def force(self, x: Vec, dx: Vec) -> tuple:
        """f2(k) [N], the force on the VE (= minus the force on the device)."""
        ops = ops_for(x[0])
        n = self.normal
        depth = penetration(n, self.offset, x)
        push = self.stiffness * depth - self.damping * dot(n, dx) / self.sample_period
        push = ops.where(depth > 0.0, ops.maximum(push, 0.0), 0.0)
        return scale(-push, n)

    force_at = force  # no state: the force at another point is the same function

    def stored_energy(self, x: Vec) -> Any:
        """½ K max(δ, 0)² [J]: the spring's energy at x (the damper stores none)."""
        depth = penetration(self.normal, self.offset, x)
        depth = ops_for(depth).maximum(depth, 0.0)
        return 0.5 * self.stiffness * depth * depth


def penetration(normal: Vec, offset: Any, x: Vec) -> Any:
    """δ = offset - n·x [m]: depth inside the wall of unit normal n (negative outside)."""
    return offset - dot(normal, x)


@register
@section
class WallSettings(EnvironmentSettings):
    """A unilateral wall (environment.type wall): the half-space n·x < offset, a spring K and a
    damper B on the penetration; it only pushes."""

    type: Literal["wall"] = key(
        "wall", "-", "the environment type (hapticsim keys lists every type's section)"
    )
    stiffness: F = key(120_000.0, "N/m", "K", ge=0, le=1e8)
    damping: F = key(
        0.0, "N·s/m", "B; may be negative to probe the Colgate-Schenkel |B| term", ge=-1e5, le=1e5
    )
    normal: tuple[Direction, Direction, Direction] = key(
        (0.0, 0.0, 1.0),
        "-",
        "the wall's outward normal, normalised here (its norm must be at least "
        f"{bound(NORMAL_MIN)})",
    )
    offset: F = key(
        0.0, "m", "the wall surface is n·x = offset", ge=-WORKSPACE_MAX, le=WORKSPACE_MAX
    )

    BATCHABLE = ("stiffness", "damping", "offset")

    @classmethod
    def build(cls, cfg: Any, sample_period: float) -> Wall:
        return Wall(unit(cfg.normal), cfg.offset, cfg.stiffness, cfg.damping, sample_period)

    def surface(self) -> Surface:
        return Surface(unit(self.normal), self.offset)

    def problems(self) -> list[tuple[str, str]]:
        norm = math.hypot(*self.normal)
        if norm < NORMAL_MIN:
            return [
                (
                    "normal",
                    f"must be a non-zero vector (norm at least {bound(NORMAL_MIN)}, got "
                    f"{norm:.3g})",
                )
            ]
        return []
