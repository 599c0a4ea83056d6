"""The seed paper's PO/PC variants (Ryu, Kim & Hannaford 2004) as registered methods: the
series PC of eq. (9) driven by one of the seed's observers, or no PC at all.

- ``none``: every observer, no PC;
- ``old``: the 2002 PO/PC, W_old(k-1) + f2(k)·Δx(k) (eq. 6);
- ``sampled``: the sampled-time passivity measure W(k) itself (eq. 5/8): acts after the fact;
- ``predictive``: the new PO, W(k) + f2(k)·Δx(k) (eq. 7), steps 4-5 of the paper's algorithm.

The observer that drives the PC is :data:`~hapticsim.sampled.passivity.PC_VARIANTS`'s; the
caps ``passivity.max_damping`` and ``passivity.max_force`` are the scenario's (deviations from
eq. 9, stated there). None of them records an observer of its own: the seed's three are the
ledger's, booked in every run.
"""

from __future__ import annotations

import math

from ...vec import Vec, add, scale
from ..passivity import PC_VARIANTS, damping_gain, pc_force, saturate
from . import Method, MethodContext, register


class SeedPC(Method):
    """Eq. (9) on the observer named by the variant; f = sat(f2 + f_PC)."""

    def __init__(self, context: MethodContext):
        super().__init__(context)
        pc = context.pc
        self._trigger = PC_VARIANTS[self.name]
        self._ledger = context.ledger
        self._limit = pc.force_limit
        self._max_gain = damping_gain(pc.max_damping, pc.sample_period)
        self._max_force = math.inf if pc.max_force is None else pc.max_force

    def step(self, dx: Vec, f2: Vec) -> tuple[tuple, tuple]:
        if self._trigger is None:
            f_pc = scale(0.0, dx)
        else:
            led = self._ledger
            W_c = self._trigger(led.W_old, led.W, f2, dx)
            f_pc = pc_force(W_c, dx, self._max_gain, self._max_force)
        return saturate(add(f2, f_pc), self._limit), f_pc


@register
class NoPC(SeedPC):
    """Every observer, no PC."""

    name = "none"
    description = "no PO/PC"


@register
class OldPC(SeedPC):
    """The 2002 PO/PC (eq. 6)."""

    name = "old"
    description = "2002 PO/PC (eq. 6)"


@register
class SampledPC(SeedPC):
    """The sampled-time passivity measure as the PO (eq. 5)."""

    name = "sampled"
    description = "sampled-time PO/PC (eq. 5)"


@register
class PredictivePC(SeedPC):
    """The predictive PO and the PC (eqs. 7, 9)."""

    name = "predictive"
    description = "predictive PO/PC (eqs. 7, 9)"
