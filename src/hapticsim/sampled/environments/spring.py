"""The bilateral spring-damper to an anchor."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from ...settings import F, Position, key, section
from ...vec import Vec, dot, sub
from . import EnvironmentSettings, register


@dataclass(frozen=True)
class Spring:
    """Bilateral spring-damper to ``anchor``: ``f2 = K (x - anchor) + B Δx / T`` [N].

    This is the sampled wall of Colgate & Schenkel's passivity condition ``b > K T/2 + |B|``.
    """

    anchor: Vec
    stiffness: Any
    damping: Any
    sample_period: float

    def reset(self, like: Vec) -> None:
        """A run starts (this VE keeps no state)."""

    def force(self, x: Vec, dx: Vec) -> tuple:
        """f2(k) [N]."""
        a = self.anchor
        k, b = self.stiffness, self.damping / self.sample_period
        return (
            k * (x[0] - a[0]) + b * dx[0],
            k * (x[1] - a[1]) + b * dx[1],
            k * (x[2] - a[2]) + b * dx[2],
        )

    force_at = force  # no state: the force at another point is the same function

    def stored_energy(self, x: Vec) -> Any:
        """½ K |x - anchor|² [J] (the damper stores none)."""
        d = sub(x, self.anchor)
        return 0.5 * self.stiffness * dot(d, d)


@register
@section
class SpringSettings(EnvironmentSettings):
    """A bilateral spring-damper to an anchor (environment.type spring); no contact surface
    (views plot along z)."""

    type: Literal["spring"] = key("spring", "-", "the environment type")
    stiffness: F = key(120_000.0, "N/m", "K", ge=0, le=1e8)
    damping: F = key(
        0.0, "N·s/m", "B; may be negative to probe the Colgate-Schenkel |B| term", ge=-1e5, le=1e5
    )
    anchor: tuple[Position, Position, Position] = key((0.0, 0.0, 0.0), "m", "the spring's anchor")

    BATCHABLE = ("stiffness", "damping")

    @classmethod
    def build(cls, cfg: Any, sample_period: float) -> Spring:
        return Spring(tuple(cfg.anchor), cfg.stiffness, cfg.damping, sample_period)
