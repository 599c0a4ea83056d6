"""Free space: no VE force."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from ...settings import key, section
from ...vec import Vec, dot, scale
from . import EnvironmentSettings, register


@dataclass(frozen=True)
class FreeSpace:
    """No VE force at all."""

    sample_period: float

    def reset(self, like: Vec) -> None:
        """A run starts (this VE keeps no state)."""

    def force(self, x: Vec, dx: Vec) -> tuple:
        """f2(k) = 0."""
        return scale(0.0, x)

    force_at = force  # no state: the force at another point is the same function

    def stored_energy(self, x: Vec) -> Any:
        """0 J."""
        zero = scale(0.0, x)
        return dot(zero, zero)


@register
@section
class FreeSettings(EnvironmentSettings):
    """Free space (environment.type free): no VE force, no contact surface."""

    type: Literal["free"] = key("free", "-", "the environment type")

    @classmethod
    def build(cls, cfg: Any, sample_period: float) -> FreeSpace:
        return FreeSpace(sample_period)
