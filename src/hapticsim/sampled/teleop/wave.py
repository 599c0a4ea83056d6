"""``wave``: wave variables (Niemeyer & Slotine; IJRR 2004 "Telemanipulation with time
delays", and their 1991 scattering form), in the symmetric form of the OSim-Telerehab
simulator's ``wave_position_controller.py`` (AeroTechLab/OSim-Telerehab-Simulator, read at
commit 237c853e; ported in tests/osim_wave_port.py and compared there), with wave filtering
and drift correction available and both off by default (the issue and the OSim code have them
as options; the plain wave transformation is the method). ``wave_filtered`` (below) is the same
with the filter on by default.

Each side is a wave port with its device as the velocity source (equations read in the OSim
code; the wave transformation itself recalled from Niemeyer & Slotine): with wave impedance
``b`` [N·s/m], the device's velocity ``v`` (backward difference) and the wave ``w`` received
(after filtering and correction, ``w_f``) [sqrt(W)],

- motor force ``tau = sqrt(2 b) w_f - b v`` [N];
- wave sent ``u = (b v - tau) / sqrt(2 b) = sqrt(2 b) v - w_f``, with the side's position x [m]
  for the drift correction.

The port is lossless: ``-tau . v = (|u|² - |w_f|²) / 2``. Over a channel of constant one-way
delay D a rigid remote end (v = 0: w returns as -u) is felt as ``b s coth(s D)``, a spring of
``b / D`` at low frequency, and free space (tau = 0) as ``b s tanh(s D)``, a mass ``b D``
(derived from the equations above; the issue's statement). Here D counts the sampling:
``D = n T`` with n the channel's delay in samples (:mod:`.channel`).

Wave filtering (``filter_bandwidth`` = ω_c T, dimensionless; off by default, null): the
received wave is low-passed by the first-order Tustin filter of the OSim code, ``w_f(k) = ((2 -
δ) w_f(k-1) + δ (w(k) + w(k-1))) / (2 + δ)``, whose gain never exceeds 1 (passive). The sampled
ports are not lossless: each books the wave's power with v(k) while its force is held over the
next sample, and the line's resonances (b s coth(s D) is infinite at w = n pi / D) absorb none
of that error; unfiltered, the shipped scenario's teleoperator generated energy below a 100 ms
round trip (measured; the strict xfail in tests/test_teleop_run.py), which the filter removes
(``wave_filtered`` (below)).

Drift correction (``drift_gain`` λ [1/s]; off when 0): per axis, with e = x - x_remote (the
position in the last packet), the filtered wave is changed by ``c = -sqrt(2 b) λ e``, only when
it reduces |w_f| and never past 0 (``e w_f >= 0``, ``|c| <= |w_f|``): the correction only takes
energy out of the incoming wave. The corrected wave is the filter's state (as in OSim).
The correction's form is OSim's (read), off by default; Niemeyer & Slotine's own position
tracking (recalled: sending the wave integrals alongside the waves) is not implemented.
Deviation: OSim uses its one ``bandwidth`` number both as the filter's δ (dimensionless) and as
this gain (which needs 1/s: ``sqrt(2 b) e`` is in sqrt(N·s·m), a wave times seconds); here they
are two settings, λ in 1/s. OSim also sends its last *remote* position in the outgoing packet;
here each side sends its own (the drift correction compares the two).

``wave_filtered``: ``wave`` (wave variables, Niemeyer & Slotine) with the received wave
low-passed by default: the OSim code's first-order Tustin filter at ``filter_bandwidth`` =
ω_c T = 0.1 (16 Hz at 1 kHz, assumed), the equations and the port of ``wave``.

Why a variant: a filter changes what is felt, an apparent extra delay of 1/ω_c a pass at low
frequency (10 ms at 0.1, one each side: a rigid remote end felt as b / (D + 1/ω_c) instead of
b / D; tests/test_teleop_methods.py), and it is what makes the sampled ports passive at short
delays on the shipped scenario (unfiltered: 34 J generated at a 2 ms round trip, 2.5 J at 20
ms, 0.57 J at 50 ms; measured, docs/teleoperation.md).
"""

from __future__ import annotations

import math
from typing import Any

from ...settings import DAMPING_MAX, F, key, section
from ...vec import Vec
from . import ZERO, Side, TeleopMethod, register, triple

IMPEDANCE = key(100.0, "N·s/m", "wave impedance b (assumed)", gt=0, le=DAMPING_MAX)
DRIFT_GAIN = key(0.0, "1/s", "drift correction λ on the received wave; 0: none", ge=0, le=1e4)


@section
class WaveSettings:
    """Wave variables (teleop.methods.wave): impedance, filter, drift correction."""

    impedance: F = IMPEDANCE
    filter_bandwidth: F | None = key(
        None,
        "-",
        "the received wave's first-order low-pass, ω_c T (Tustin), or null: none (the plain "
        "method; wave_filtered has it on)",
        gt=0,
        le=2,
    )
    drift_gain: F = DRIFT_GAIN


class Port:
    """One side's wave transformation, filter and drift correction (the module docstring),
    testable alone: ``step(x, v, w, x_remote) -> (tau, u)``."""

    def __init__(self, b: float, delta: float | None, gain: float):
        self.b, self.delta, self.gain = b, delta, gain
        self.root = math.sqrt(2.0 * b)
        self.reset()

    def reset(self) -> None:
        self.w_prev = ZERO
        self.w_f = ZERO

    def step(self, x: Vec, v: Vec, w: Vec, x_remote: Vec) -> tuple[tuple, tuple]:
        d = self.delta
        if d is None:
            wf = triple(w)
        else:
            a, c, wf0, wp = 2.0 - d, 2.0 + d, self.w_f, self.w_prev
            wf = (
                (a * wf0[0] + d * (w[0] + wp[0])) / c,
                (a * wf0[1] + d * (w[1] + wp[1])) / c,
                (a * wf0[2] + d * (w[2] + wp[2])) / c,
            )
        self.w_prev = triple(w)
        if self.gain > 0.0:
            g = -self.root * self.gain
            out = []
            for i in (0, 1, 2):
                e = x[i] - x_remote[i]
                c = g * e
                if e * wf[i] < 0.0:
                    c = 0.0
                if abs(c) > abs(wf[i]):
                    c = -wf[i]
                out.append(wf[i] + c)
            wf = tuple(out)
        self.w_f = wf
        r, b = self.root, self.b
        tau = (r * wf[0] - b * v[0], r * wf[1] - b * v[1], r * wf[2] - b * v[2])
        u = (r * v[0] - wf[0], r * v[1] - wf[1], r * v[2] - wf[2])
        return tau, u


class _WaveSide(Side):
    def __init__(self, ctx: Any):
        super().__init__(ctx)
        s = ctx.settings
        self.port = Port(s.impedance, s.filter_bandwidth, s.drift_gain)

    def reset(self, x0: Vec) -> None:
        super().reset(x0)
        self.x0 = self.x
        self.port.reset()

    def step(self, x: Vec, packet: Any) -> tuple[tuple, Any]:
        v = self.velocity(x)
        x_rem, w = (self.x0, ZERO) if packet is None else packet
        tau, u = self.port.step(self.x, v, w, x_rem)
        return self.saturate(tau), (self.x, u)


class Master(_WaveSide):
    pass


class Slave(_WaveSide):
    pass


@register
class Wave(TeleopMethod):
    name = "wave"
    description = "wave variables (Niemeyer & Slotine), unfiltered, no drift correction"
    Settings = WaveSettings
    Master = Master
    Slave = Slave


@section
class WaveFilteredSettings:
    """Wave variables with the received wave filtered (teleop.methods.wave_filtered)."""

    impedance: F = IMPEDANCE
    filter_bandwidth: F = key(
        0.1,
        "-",
        "the received wave's first-order low-pass, ω_c T (Tustin; 0.1: 16 Hz at 1 kHz, assumed)",
        gt=0,
        le=2,
    )
    drift_gain: F = DRIFT_GAIN


@register
class WaveFiltered(TeleopMethod):
    name = "wave_filtered"
    description = "wave variables with the received wave low-passed (a variant: ω_c T = 0.1)"
    Settings = WaveFilteredSettings
    Master = Master
    Slave = Slave
