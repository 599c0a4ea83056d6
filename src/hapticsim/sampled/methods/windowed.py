"""Windowed passivity observer (PO) with the eq. (9) passivity controller (PC), after
sai2-primitives.

Source [V], read in its public code: sai2-primitives, ``src/POPCBilateralTeleoperation.cpp``
(``computePOPCForce``): every cycle the energy increment is pushed on a queue and added to the
observer; when the PC is not triggered, while the queue holds more than ``window_size`` (30)
increments and the observer is above the oldest one, the oldest is dropped, and subtracted from
the observer only if it is positive ("only forget dissipated energy"; "do not reset if it would
make your system think it is going to be active").

Sign convention as in the seed (``hapticsim.passivity``): ``f`` is the force the device exerts
on the VE, ``f·Δx > 0`` is energy into the VE. Equations as implemented, at sample k::

    e(k)    = f(k-1)·Δx(k)                              booked increment [J] (eq. 5's term,
                                                        with the applied, saturated force)
    W_N(k)  = W_N(k-1) + e(k) - (forgotten at k-1)      windowed observer [J]
    W_c(k)  = W_N(k) + f2(k)·Δx(k)                      one-step prediction (eq. 7) [J]
    f_PC(k) = -W_c Δx/|Δx|^2 if W_c < 0 else 0          eq. (9), damping |f_PC| T/|Δx| capped
    f(k)    = sat(f2(k) + f_PC(k))                      per-axis motor saturation
    forgetting, only when W_c(k) >= 0 (the PC idle): while more than N increments are held and
    W_N > e_oldest: W_N -= e_oldest if e_oldest > 0; drop e_oldest.

What follows from it (tested): only positive increments are ever forgotten, so
``W_N(k) <= W(k)``, the full-memory sampled energy (eq. 8) of the same run: ``W_N >= 0`` implies
``W >= 0``, the window is never less conservative than the seed's observer. Energy generated
earlier is never forgotten. What the window changes is the reserve: after a long dissipative
phase the full-memory observer lets the VE generate all the energy dissipated since the start
before its PC acts, the windowed one at most ``W_N(k) <= sum of the held positive increments``
(the dissipation of the last N samples while forgetting is not blocked): that bound is the
"leak" per window, the energy the VE may generate with the PC idle. Forgetting goes on while
the VE generates, so the reserve drains at the generation plus the forgotten dissipation: after
a long phase dissipating e a sample, a VE generating e a sample gets N/2 + 1 samples (tested).

Deviations from sai2-primitives, all stated:

- It books power ``v·F dt`` from the device's velocity estimate and its last commanded force;
  here the exact sampled energy increment ``f(k-1)·Δx(k)`` (eq. 5) with the applied force.
- Its PC triggers on the observer plus its teleoperation controller's stored energy and acts
  along the velocity with ``|v|^2`` floored at 1e-4 (m/s)^2; here on the one-step prediction, as
  the seed's predictive PO/PC, along Δx, with no floor (Δx = 0: no force, the deficit waits).
- It corrects its observer in the same cycle by the PC's predicted dissipation ``dt v·f_PC``;
  here the PC's actual dissipation is booked exactly one sample later, in ``e(k+1)``.
- Its damping cap is 0.9 x the device's maximum damping; here the ``max_damping`` setting
  (default 300 N·s/m, the seed PC's cap on the shipped scenario, so that a comparison with the
  seed's predictive PO/PC differs in the window only).
- It resets the observer when the haptic control mode changes; here only at :meth:`reset`.

The held increments live in a ring buffer that grows while forgetting is blocked (the PC
acting, or the observer not above the oldest increment), as sai2's queue does. One
implementation for a single run (floats) and a batch ((3, B) arrays, see ``hapticsim.vec``).
Registered as ``windowed`` (settings ``methods.windowed.*``); in a run it books the force the
port actually held (the ledger's, a link's held force where the device reports one).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ...settings import F, Int, key, section
from ...vec import Vec, add, dot, scale
from ..passivity import damping_gain, max_damping_key, pc_force, saturate
from . import EngineMethod, register
from .device_info import DeviceInfo


@section
class WindowedSettings:
    """The windowed PO/PC (methods.windowed): sai2-primitives' one-sided window."""

    window: Int = key(
        30,
        "samples",
        "N, how many of the latest energy increments are never forgotten (sai2-primitives: 30 "
        "at its 1 kHz loop, 250 in its force-control PO)",
        ge=1,
        le=100_000,
    )
    max_damping: F | None = max_damping_key()


class WindowedPO:
    """The windowed PO/PC for one run or a batch; see the module docstring for the equations."""

    name: ClassVar[str] = "windowed"
    observers: ClassVar[tuple[str, ...]] = ("W_window", "W_window_pred", "window_samples")

    def __init__(
        self,
        settings: WindowedSettings,
        sample_period: float,
        force_limit: float,
        device: DeviceInfo | None,
    ) -> None:
        self.settings = settings
        self._limit = force_limit
        self._max_gain = damping_gain(settings.max_damping, sample_period)
        self.reset((0.0, 0.0, 0.0))

    def reset(self, like: Vec) -> None:
        """Empty window, no stored energy, no force; ``like`` gives the run's shape (a float
        triple, or a (3, B) array)."""
        zero = scale(0.0, like)
        self.W: Any = dot(zero, zero)
        self.W_pred: Any = self.W
        self._f = zero
        self._scalar = not isinstance(self.W, np.ndarray)
        batch = 1 if self._scalar else self.W.shape[0]
        self._buf = np.zeros((max(2 * self.settings.window, 64), batch))
        self._n = 0  # increments pushed so far; increment i sits at row i % capacity
        self._head = np.zeros(batch, dtype=np.int64)  # oldest held increment, per run

    def step(
        self, x: Vec, dx: Vec, f2: Vec, force_at: Any, held: Vec | None = None
    ) -> tuple[tuple, tuple]:
        """One sample from ``Δx(k)`` [m] and the VE's force ``f2(k)`` [N]; returns (applied
        force f(k), PC force f_PC(k)), both [N]. ``held``: the force the port held over the
        last sample [N] (None: the last output). ``x`` and ``force_at`` are not used."""
        inc = dot(self._f if held is None else held, dx)
        W = self.W + inc
        self._push(inc)
        W_c = W + dot(f2, dx)
        f_pc = pc_force(W_c, dx, self._max_gain)
        f = saturate(add(f2, f_pc), self._limit)
        self.W = self._forget(W, W_c >= 0.0)
        self.W_pred = W_c
        self._f = f
        return f, f_pc

    def observed(self) -> dict[str, Any]:
        """After a step: the windowed observer W_N(k) after that sample's forgetting [J], its
        prediction W_c(k) [J], and how many increments are held [samples]."""
        held = (self._n - self._head).astype(float)
        return {
            "W_window": self.W,
            "W_window_pred": self.W_pred,
            "window_samples": float(held[0]) if self._scalar else held,
        }

    def _push(self, inc: Any) -> None:
        cap = self._buf.shape[0]
        if self._n - int(self._head.min()) >= cap:
            self._grow()
            cap = self._buf.shape[0]
        self._buf[self._n % cap] = inc
        self._n += 1

    def _grow(self) -> None:
        cap = self._buf.shape[0]
        rows = np.arange(int(self._head.min()), self._n)
        grown = np.zeros((2 * cap, self._buf.shape[1]))
        grown[rows % (2 * cap)] = self._buf[rows % cap]
        self._buf = grown

    def _forget(self, W: Any, allowed: Any) -> Any:
        """sai2's forgetting loop, per run of the batch, on W_N(k)."""
        w = np.array(W, dtype=float, ndmin=1)
        idle = np.array(allowed, dtype=bool, ndmin=1)
        cols = np.arange(w.size)
        cap = self._buf.shape[0]
        while True:
            oldest = self._buf[self._head % cap, cols]
            drop = idle & (self._n - self._head > self.settings.window) & (w > oldest)
            if not drop.any():
                break
            w = np.where(drop & (oldest > 0.0), w - oldest, w)
            self._head += drop
        return float(w[0]) if self._scalar else w


@register
class Windowed(EngineMethod):
    """The windowed PO/PC as a registered method (:class:`WindowedPO`)."""

    name = "windowed"
    description = "windowed PO/PC (sai2-primitives)"
    Settings = WindowedSettings
    observers: ClassVar = {
        "W_window": "windowed PO, after forgetting",
        "W_window_pred": "windowed PO + one-step prediction",
    }
    engine = WindowedPO
