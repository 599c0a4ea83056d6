"""``tank``: the two-layer approach with energy tanks (Franken, Stramigioli, Misra, Secchi &
Macchelli, "Bilateral telemanipulation with time delays: a two-layer approach combining
passivity and transparency", IEEE T-RO 27(4):741-756, 2011), in the form of the two public
implementations found (read); ``tank_surplus``: this project's earlier variant, kept.

What was read (the search record, 2026-12): the paper's text was not found (its abstract only:
research.utwente.nl's and manuscript.isc.ac's records; the author's thesis "Control of haptic
interaction: an energy-based approach", U. Twente 2011, on scribd, its opening pages only).
Two public Simulink implementations of a course on physical human-robot interaction (U. Verona)
were read whole, the MATLAB functions in their ``.slx`` and the wiring of their diagrams:
creminem94/pHRI (commit 77f15273, ``simulink_models/tank_based_force_pos.slx`` and
``tank_based_pos_pos.slx``: functions ``tank``, ``tauPL``, ``tauTLC``) and
nicolamarchiotto/Physical-Human-Body-Interaction (commit 3ada719c, ``hw7/tank_based_fv`` and
``tank_based_vv``: ``passivity_layer_master``, ``passivity_layer_slave``), whose report
(``docs/Physical Human Robot Interaction.zip``, ``hw5.tex``) restates the tank's equations in
the paper's notation (H+, H-, H_D, beta, alpha, "tank level controller") with an
architecture figure that looks like the paper's (``tau_TL(k-1)`` into the passivity layer,
``q(k)`` in, ``tau(k̄)`` out; both implementations, and this module, pass the transparency
layer's force of the same sample). Searched and not found: the paper's equations in any
restating text (the search tool's page, code and issue corpora: the title, "two-layer
approach", "energy tank teleoperation", "tank level controller", Franken's Mechatronics 2012
paper, whose stored page holds its abstract only) and any other public code of it (ROS or
C++ energy-tank teleoperation code: the code corpus returned papers' summaries and tanks for
other uses, e.g. a MATLAB tank for Kronander & Billard's DS control; the TUM TDPA template
that tests/tdpa_library_port.py ports has a PO and a PC only).
``tests/tank_port.py`` ports both; ``tests/test_teleop_tank.py`` drives this module and the
ports on the same hand-made sequences.

``tank``, each side, sample k (energies [J], forces [N], displacements [m]; ``tau`` is the
motor force on the device, :mod:`hapticsim.sampled.teleop`'s convention):

1. ``H(k) = H(k-1) + H+(k) - tau(k-1) . Δx(k)``: the energy the held force put into the
   device over the last sample leaves the tank (the seed's eq. 8 on this port); ``H+`` is the
   energy in the packet that arrived (``ΔH_I(k) = tau(k̄) Δq(k)``, ``hw5.tex``);
2. ``H-(k) = beta H(k)`` goes into the packet to the other side and leaves the tank, the
   "simple" exchange: a fixed fraction ``transfer`` of the level each sample;
3. the passivity layer: ``tau_PL = tau_TL min(1, H / |tau_TL . Δx|)`` (0 if ``H <= 0``): the
   transparency layer's force (the PD couplings of :mod:`hapticsim.sampled.teleop`, the
   ``teleop`` section's architecture and gains), scaled so that the energy it would exchange
   over the next sample at the last velocity (either way) is at most what the tank holds;
4. at the master only, the tank level controller: below ``desired_level`` (H_D) a damper
   ``tau_TLC = -alpha (H_D - H) v`` (v the backward difference) lets the user refill the tank;
   ``tau = tau_PL + tau_TLC``, saturated at the motor limit.

Each tank starts at ``initial_level``. Where this differs from the implementations read, and
why:

- the ports are one axis; the limiter's 3-D form here bounds the predicted work
  ``|tau . Δx|`` (the ports' ``|tau| <= |H / (v T)|`` is that bound on one axis, and the test
  checks it there); a force across the motion is not limited (it does no work);
- a tank below zero (the one-sample prediction misses) sends nothing: creminem94 sends
  ``beta H`` also when negative (a negative packet; over a lossy channel a lost one would
  create its debt's worth of energy) and nicolamarchiotto resets the tank to 0 (which creates
  energy); here the debt stays in the tank until the device or the other side repays it;
- the booking uses the force actually held, ``tau(k-1)`` including the TLC's damper, as
  nicolamarchiotto's both sides and creminem94's slave do (creminem94's master books the
  force of the same sample, an algebraic loop in its diagram); in both diagrams the master
  device receives ``f_h - tau_m``, the opposite of what its functions book, a wiring sign the
  port does not copy;
- the channel here can lose, hold and reorder packets (the ports' is a pure delay): a
  packet's energy is added once, when first used; a lost or overtaken packet's energy is lost
  (dissipated: passive);
- the motor limit saturates the sum (the ports have none);
- nicolamarchiotto's ``tank_based_fv`` caps the limit at 1e3 when |v| < 1e-3 (per second;
  commented out in its ``tank_based_vv``, absent in creminem94): not taken.

Whether the paper's own exchange rule, limiter and TLC are these is not known (not read); the
two implementations agree on them, and the report's equations are theirs. ``transfer``'s
default 0.5 is one of their scripts' values: at 0.1 the shipped scenario's slave ended off the
wall (docs/teleoperation.md, measured).

``tank_surplus`` (this project's first form, before the implementations above were found;
bit-identical to the former ``tank``): the tank is booked the same way, but each side sends
``transfer`` of its level above ``desired_level`` only, a level above ``max_level`` is
dissipated (a cap), the passivity layer removes only the excess of the predicted drain along
the last displacement (``tau = tau_d - c Δx / |Δx|²``, ``c = q - (H - H_min)`` when
``q = tau_d . Δx > H - H_min``; a force feeding the tank is untouched), it keeps the tank above
``min_level``, there is no TLC, and the tank sends after the limiter. Each a choice of this
project, none read in a source.
"""

from __future__ import annotations

from typing import Any, ClassVar

from ...settings import F, key, section
from ...vec import Vec, dot, scale, sub
from . import ZERO, Side, TeleopMethod, clip, register, triple
from .none import Master as PDMaster
from .none import Slave as PDSlave

LEVEL_MAX = 1e3  # J: a bound on every level key (no device stores a kJ)


INITIAL_LEVEL = key(
    0.0005,
    "J",
    "each tank's energy at t = 0 (assumed; the two together are the 1 mJ the teleoperator may "
    "then give out and still count as passive by truth)",
    ge=0,
    le=LEVEL_MAX,
)


@section
class TankSettings:
    """Energy tanks, two-layer, as implemented publicly (teleop.methods.tank); levels in J."""

    initial_level: F = INITIAL_LEVEL
    transfer: F = key(
        0.5,
        "-",
        "beta: the fraction of its level each tank sends the other side each sample (0.5 as "
        "nicolamarchiotto's hw7_main_fv.m; the implementations read use 0.01-0.5)",
        ge=0,
        le=1,
    )
    desired_level: F = key(
        0.0005,
        "J",
        "H_D: below it the master's tank level controller damps the device (assumed: the "
        "initial level)",
        ge=0,
        le=LEVEL_MAX,
    )
    tlc_gain: F = key(
        2e4,
        "N·s/(m·J)",
        "alpha: the TLC's damping per joule below desired_level (assumed: an empty tank damps "
        "at 10 N·s/m with the default desired_level); 0 turns the TLC off",
        ge=0,
        le=1e9,
    )


class Tank:
    """One side's tank and its passivity layer (``tank``), testable alone: ``book(dx)``,
    ``receive(seq, energy)``, ``send() -> energy``, ``limit(tau_TL, dx) -> tau``. ``tlc``: this
    side runs the tank level controller (the master)."""

    def __init__(self, s: Any, T: float, force_limit: float, tlc: bool = False):
        self.s, self.T, self.limit_force, self.tlc = s, T, force_limit, tlc
        self.reset()

    def reset(self) -> None:
        self.H = float(self.s.initial_level)
        self.tau = ZERO
        self.last_seq = -1
        self.dissipated = 0.0
        self.sent = self.received = 0.0

    def book(self, dx: Vec) -> None:
        self.H -= dot(self.tau, dx)

    def receive(self, seq: int, energy: float) -> None:
        if seq > self.last_seq:
            self.last_seq = seq
            self.H += energy
            self.received += energy

    def send(self) -> float:
        e = self.s.transfer * max(self.H, 0.0)  # a tank in debt sends nothing (see module)
        self.H -= e
        self.sent += e
        return e

    def limit(self, tau_tl: Vec, dx: Vec) -> tuple:
        H = self.H
        if H <= 0.0:
            tau = ZERO
        else:
            q = abs(dot(tau_tl, dx))  # the work over the next sample at this velocity
            tau = scale(H / q, tau_tl) if q > H else tau_tl
        if self.tlc and H < self.s.desired_level:
            g, T = self.s.tlc_gain * (self.s.desired_level - H), self.T
            tau = (tau[0] - g * (dx[0] / T), tau[1] - g * (dx[1] / T), tau[2] - g * (dx[2] / T))
        self.tau = clip(tau, self.limit_force)
        return self.tau


class _TankSide(Side):
    inner: type[Side]
    tlc: ClassVar[bool] = False
    send_after_limit: ClassVar[bool] = False  # the published order: send, then limit

    def __init__(self, ctx: Any):
        super().__init__(ctx)
        self._inner = self.inner(ctx)
        self.tank = self.make_tank(ctx)

    def make_tank(self, ctx: Any) -> Any:
        return Tank(ctx.settings, ctx.T, ctx.force_limit, self.tlc)

    def reset(self, x0: Vec) -> None:
        super().reset(x0)
        self._inner.reset(x0)
        self.tank.reset()
        self._seq = 0
        self._publish()

    def _publish(self) -> None:  # pragma: no cover
        raise NotImplementedError

    def step(self, x: Vec, packet: Any) -> tuple[tuple, Any]:
        dx = sub(x, self.x)
        self.x = triple(x)
        tank = self.tank
        tank.book(dx)
        inner = None
        if packet is not None:
            inner, seq, energy = packet
            tank.receive(seq, energy)
        e = None if self.send_after_limit else tank.send()
        tau_tl, out = self._inner.step(x, inner)
        tau = tank.limit(tau_tl, dx)
        if self.send_after_limit:
            e = tank.send()
        self._seq += 1
        self._publish()
        return tau, (out, self._seq - 1, e)


class Master(_TankSide):
    inner = PDMaster
    tlc = True
    observers: ClassVar[dict[str, str]] = {"H_m": "the master's energy tank"}

    def _publish(self) -> None:
        self.H_m = self.tank.H


class Slave(_TankSide):
    inner = PDSlave
    observers: ClassVar[dict[str, str]] = {"H_s": "the slave's energy tank"}

    def _publish(self) -> None:
        self.H_s = self.tank.H


@register
class EnergyTank(TeleopMethod):
    name = "tank"
    description = "energy tanks, two-layer (Franken et al.; as the public implementations read)"
    Settings = TankSettings
    Master = Master
    Slave = Slave


# --- tank_surplus: this project's variant (see the module docstring) ---------------------


@section
class SurplusTankSettings:
    """Energy tanks, this project's variant (teleop.methods.tank_surplus); levels in J."""

    initial_level: F = INITIAL_LEVEL
    desired_level: F = key(
        0.0005, "J", "the level above which a tank sends energy to the other side", ge=0, le=1e3
    )
    max_level: F = key(1.0, "J", "a tank's cap: the energy above it is dissipated", gt=0, le=1e3)
    min_level: F = key(0.0, "J", "the passivity layer keeps each tank above it", ge=0, le=1e3)
    transfer: F = key(
        0.1, "-", "the fraction of the surplus above desired_level sent each sample", ge=0, le=1
    )


class SurplusTank(Tank):
    """``tank_surplus``'s tank: the same books; the surplus exchange, the cap and the
    along-motion limiter. ``dissipated``: what the cap took [J] (a lost packet never
    arrives)."""

    def send(self) -> float:
        e = self.s.transfer * max(0.0, self.H - self.s.desired_level)
        self.H -= e
        self.sent += e
        if self.H > self.s.max_level:
            self.dissipated += self.H - self.s.max_level
            self.H = self.s.max_level
        return e

    def limit(self, tau_d: Vec, dx: Vec) -> tuple:
        q = dot(tau_d, dx)
        room = self.H - self.s.min_level
        n2 = dot(dx, dx)
        tau = tau_d
        if q > room and n2 > 0.0:
            c = q - max(room, 0.0)
            tau = (tau_d[0] - c * dx[0] / n2, tau_d[1] - c * dx[1] / n2, tau_d[2] - c * dx[2] / n2)
        self.tau = clip(tau, self.limit_force)
        return self.tau


class _SurplusSide(_TankSide):
    send_after_limit: ClassVar[bool] = True  # this variant: the tank sends after the limiter

    def make_tank(self, ctx: Any) -> Any:
        return SurplusTank(ctx.settings, ctx.T, ctx.force_limit)


class SurplusMaster(_SurplusSide, Master):
    pass


class SurplusSlave(_SurplusSide, Slave):
    pass


@register
class SurplusEnergyTank(TeleopMethod):
    name = "tank_surplus"
    description = "energy tanks, this project's variant: surplus exchange, cap, no TLC"
    Settings = SurplusTankSettings
    Master = SurplusMaster
    Slave = SurplusSlave
