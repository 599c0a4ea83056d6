"""What a stabilizing method may know about the device: per-axis damping, mass and friction.

The methods that credit the device's own dissipation (energy and force bounding) or design
against its dynamics (virtual coupling) take these numbers from the model card (what MuJoCo
compiled, see ``hapticsim.continuous.model.model_card``; :attr:`MethodContext.device`), never
from the continuous side at run time: on a real device they would come from identification,
and a wrong value is a failure mode the benchmark must be able to show.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...vec import Vec, ops_for

Triple = tuple[float, float, float]


@dataclass(frozen=True)
class DeviceInfo:
    """Per-axis (x, y, z) device parameters, SI units: three floats each, or for a batch three
    (B,) arrays (one value per copy; the :mod:`hapticsim.vec` convention).

    Attributes:
        damping: viscous damping b of each axis [N·s/m], >= 0.
        mass: apparent mass of each axis [kg], > 0 (stages carried plus armature).
        friction: Coulomb friction level of each axis [N], >= 0.
    """

    damping: Vec
    mass: Vec
    friction: Vec = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("damping", "mass", "friction"):
            values = getattr(self, name)
            ok = len(values) == 3 and all(
                np.all(np.isfinite(v)) and np.all(np.asarray(v) >= 0) for v in values
            )
            if not ok:
                raise ValueError(f"DeviceInfo.{name} = {values!r}: need 3 finite values >= 0")
        if not all(np.all(np.asarray(m) > 0) for m in self.mass):
            raise ValueError(f"DeviceInfo.mass = {self.mass!r}: masses must be > 0")

    @property
    def min_damping(self) -> Any:
        """The least-damped axis's b [N·s/m] (per copy for a batch): what an isotropic bound
        may rely on."""
        d = self.damping
        ops = ops_for(d[0])
        return ops.minimum(ops.minimum(d[0], d[1]), d[2])

    @classmethod
    def from_axis_cards(cls, cards: Any) -> DeviceInfo:
        """From the model card's three axis entries (anything with ``damping``,
        ``apparent_mass`` and ``frictionloss`` attributes, in x, y, z order)."""
        cards = tuple(cards)
        if len(cards) != 3:
            raise ValueError(f"DeviceInfo.from_axis_cards: need 3 axes, got {len(cards)}")
        return cls(
            damping=tuple(float(c.damping) for c in cards),
            mass=tuple(float(c.apparent_mass) for c in cards),
            friction=tuple(float(c.frictionloss) for c in cards),
        )
