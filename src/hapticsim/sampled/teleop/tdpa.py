"""``tdpa``: the time-domain passivity approach for teleoperation, energy flows sent over the
channel, a passivity observer at each port of the two-port and a series (impedance-type) PC
at each port (Ryu, Artigas & Preusche, Mechatronics 20(7), 2010; Artigas et al.), with no cap
on the PC's damping, as published. ``tdpa_capped`` (below) is the same with the damping capped.

What was read: not the paper (its text was not found); the PO and PC of a public TDPA
library (Fabian Jakob, TUM MIRMI, "Controller-in-Cloud: Time Domain Passivity Approach", a C++
template ``TDPA<DOF>``, found by the code search; its ``PassivityObserver`` and
``PassivityController``): at each port the power ``P = flow . effort`` is split into ``E_in
+= T P`` (P > 0) and ``E_out -= T P`` (P < 0), the observer is ``E_PC = E_in,remote - E_out +
E_diss`` with ``E_in,remote`` the other port's input energy as last received, and while
``E_PC < 0`` (and |flow|² > 1e-6) the PC adds a damper ``beta = -E_PC / (T |flow|²)`` to the
effort, ``effort += beta flow``, booking ``E_diss += T beta |flow|²`` (no cap on beta there).
The principle (recalled): the two-port is passive if the energy out of each port never exceeds
the energy that entered at the other, ``E_out^S(k) <= E_in^M(k - D_f)`` and ``E_out^M(k) <=
E_in^S(k - D_b)``; since the energies are monotone, a late or lost packet only makes the check
more conservative (held: an older, smaller E_in), whatever the delay's variation.

Here (equations):

- the two-port is everything sampled between the two motors (both controllers of
  :class:`~hapticsim.sampled.teleop.Coupling`, the channel); at each motor the flow is the
  device's displacement and the effort ``-tau``, so the energy into the two-port over sample
  k is ``p(k) = -tau(k-1) . Δx(k)`` with the force actually held (eq. 8 of the seed paper on
  this port), split by sign into ``E_in`` and ``E_out`` [J];
- ``W(k) = E_in,remote - E_out(k)`` (the observers ``PO_m``, ``PO_s``);
- if ``W(k) < 0`` and ``Δx(k) != 0``: ``alpha = -W(k) T / |Δx(k)|²`` [N·s/m] and ``tau(k) =
  tau_c(k) - alpha Δx(k) / T``, saturated at the motor limit (the limit is the device's, not
  the method's). In position_force the force sent back is the PD's, ``tau_c``, without the PC.

How this differs from the library, and why each is the published method's, not a variant: (1)
the energy is booked with the held force over the sample (``tau(k-1) . Δx(k)``), not
``flow(k) . effort(k)`` at one instant, so the PC's dissipation is not booked in advance (no
``E_diss``): it enters ``E_in``/``E_out`` when it has happened. That is the discretisation of
the same energy integral the seed paper (Ryu, Kim & Hannaford 2004, eq. 8, read) gives for a
ZOH force; the two agree while the velocity is constant and the PC does not reverse the sign
of a port's power (tests/test_teleop_methods.py checks it against a port of the library); (2)
the PC acts on any nonzero displacement (one encoder count): the library acts only above
|flow|² = 1e-6 m²/s² (1 mm/s), a threshold of that implementation that the PC's equation (as
read there and as recalled from the paper) does not have;
(3) the PCs are impedance-type at both ports because the slave's port here is its motor (the
slave's PD is inside the two-port); Ryu, Artigas & Preusche passivate the channel alone, with
an admittance-type PC on the slave's velocity command (recalled), which causes position drift.
With a force-controlled slave the motor port is the one the published PO/PC can act on.

Measured, uncapped (docs/teleoperation.md): a deficit met with one encoder count of motion
asks for ~1e6 N·s/m, the motors saturate and reverse the device inside the sample, and the
held force then generates energy; ``tdpa_capped`` (below) is the variant that bounds it.

``tdpa_capped``: ``tdpa`` (the time-domain passivity approach as published) with each
passivity controller's damping capped, a variant of this project, not of the paper or the
library read (neither caps the damper, above).

The change (one equation): ``alpha = min(-W(k) T / |Δx(k)|², max_damping)`` [N·s/m]; while
the cap binds, the PC dissipates less than the deficit and the rest waits in the observer
(W stays negative until motion lets the PC take it out). Why: uncapped, a deficit met with one
encoder count of motion asks for ~1e6 N·s/m, the motors saturate and reverse the device inside
the sample, and the held force then generates energy (measured on the shipped scenario:
docs/teleoperation.md). The cap gives up TDPA's guarantee (the observer may stay below zero)
for a PC that cannot drive the motors bang-bang.
"""

from __future__ import annotations

from typing import Any, ClassVar

from ...settings import DAMPING_MAX, F, key, section
from ...vec import Vec, dot, sub
from . import ZERO, Side, TeleopMethod, clip, register, triple
from .none import Master as PDMaster
from .none import Slave as PDSlave


class Port:
    """The PO and the series PC at one port, testable alone: ``observe(dx, E_in_remote) -> W``
    then ``control(tau_c, dx) -> tau``; the applied force is kept for the next booking.
    ``max_damping`` [N·s/m]: None (the published PC) or ``tdpa_capped`` (below)'s cap."""

    def __init__(self, T: float, max_damping: float | None, force_limit: float):
        self.T, self.cap, self.limit = T, max_damping, force_limit
        self.reset()

    def reset(self) -> None:
        self.E_in = self.E_out = self.W = 0.0
        self.tau = ZERO

    def observe(self, dx: Vec, E_in_remote: float) -> float:
        p = -dot(self.tau, dx)
        if p > 0.0:
            self.E_in += p
        else:
            self.E_out -= p
        self.W = E_in_remote - self.E_out
        return self.W

    def control(self, tau_c: Vec, dx: Vec) -> tuple:
        n2 = dot(dx, dx)
        tau = tau_c
        if self.W < 0.0 and n2 > 0.0:
            alpha = -self.W * self.T / n2
            if self.cap is not None:
                alpha = min(alpha, self.cap)
            T = self.T
            tau = (
                tau_c[0] - alpha * dx[0] / T,
                tau_c[1] - alpha * dx[1] / T,
                tau_c[2] - alpha * dx[2] / T,
            )
        self.tau = clip(tau, self.limit)
        return self.tau


class _TdpaSide(Side):
    inner: type[Side]

    def __init__(self, ctx: Any):
        super().__init__(ctx)
        self._inner = self.inner(ctx)
        cap = getattr(ctx.settings, "max_damping", None)  # tdpa_capped's; tdpa has none
        self.port = Port(ctx.T, cap, ctx.force_limit)

    def reset(self, x0: Vec) -> None:
        super().reset(x0)
        self._inner.reset(x0)
        self.port.reset()
        self._publish()

    def step(self, x: Vec, packet: Any) -> tuple[tuple, Any]:
        dx = sub(x, self.x)
        self.x = triple(x)
        inner, remote = (None, 0.0) if packet is None else packet
        port = self.port
        port.observe(dx, remote)
        tau_c, out = self._inner.step(x, inner)
        tau = port.control(tau_c, dx)
        self._publish()
        return tau, (out, port.E_in)


class Master(_TdpaSide):
    inner = PDMaster
    observers: ClassVar[dict[str, str]] = {
        "PO_m": "TDPA master PO: E_in slave - E_out master",
        "E_in_m": "energy into the two-port at the master's motor",
        "E_out_m": "energy out of the two-port at the master's motor",
    }

    def _publish(self) -> None:
        p = self.port
        self.PO_m, self.E_in_m, self.E_out_m = p.W, p.E_in, p.E_out


class Slave(_TdpaSide):
    inner = PDSlave
    observers: ClassVar[dict[str, str]] = {
        "PO_s": "TDPA slave PO: E_in master - E_out slave",
        "E_in_s": "energy into the two-port at the slave's motor",
        "E_out_s": "energy out of the two-port at the slave's motor",
    }

    def _publish(self) -> None:
        p = self.port
        self.PO_s, self.E_in_s, self.E_out_s = p.W, p.E_in, p.E_out


@register
class Tdpa(TeleopMethod):
    name = "tdpa"
    description = "TDPA: energy over the channel, PO and PC at each port (as published, uncapped)"
    Settings = None
    Master = Master
    Slave = Slave


@section
class TdpaCappedSettings:
    """TDPA with the PC's damping capped (teleop.methods.tdpa_capped)."""

    max_damping: F = key(
        300.0,
        "N·s/m",
        "cap on each PC's damping alpha (300 N·s/m as the seed PC's passivity.max_damping, "
        "assumed); while it binds the deficit waits in the observer",
        gt=0,
        le=DAMPING_MAX,
    )


@register
class TdpaCapped(TeleopMethod):
    name = "tdpa_capped"
    description = "TDPA with each PC's damping capped (a variant: max_damping)"
    Settings = TdpaCappedSettings
    Master = Master
    Slave = Slave
