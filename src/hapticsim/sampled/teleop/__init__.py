"""Teleoperation's sampled side: the two computers (master's and slave's), the channel between
them (:mod:`.channel`) and the registry of bilateral methods (``--po`` for ``system:
teleoperation``). Pure: no MuJoCo; each computer sees only its own device's encoder counts and
motors and the packets that arrive over the channel.

A method is one module of this package with a class decorated :func:`register`: ``name``,
``description``, ``Settings`` (None or a :func:`hapticsim.settings.section`; scenario keys
``teleop.methods.<name>.<key>``) and two classes, ``Master`` and ``Slave`` (subclasses of
:class:`Side`), one a computer, which share no state: what one knows of the other is the packets
it received. A side's ``step(x, packet)`` takes its sampled position x(k) [m] (a 3-vector of
:mod:`hapticsim.vec`: a triple of floats) and the newest packet arrived (None before the first)
and returns the motor force [N] to hold over [t_k, t_k+1) (a triple, saturated with
:meth:`Side.saturate`) and the packet to send. Vectors are triples, as on the haptic side (a
sample's arithmetic on floats costs a tenth of the same on (3,) arrays; each dot product is
summed x, y, z in order, the same floats on every machine). A variant of a
published method (one change, named by it: ``tdpa_capped``, ``wave_filtered``) is registered in
its method's module, sharing its sides (a module importing another method's module at import
time would recurse through the registry's discovery).

Sign conventions (SI): ``tau`` is the motor force on the device along +x, +y, +z; the power
into the sampled two-port (controllers plus channel) at a device's motor is ``-tau . v``, so
the energy a computer books at its port over sample k is ``-tau(k-1) . (x(k) - x(k-1))`` (the
held force times the displacement, the seed paper's eq. 8 on this port), positive into the
network.

The couplings shared by ``none`` and ``tdpa`` (:class:`Coupling`; gains assumed, see the
``teleop`` section): the slave tracks the master by a PD on the delayed master position and
velocity, ``tau_s = Kp (x_m,d - x_s) + Kd (v_m,d - v_s)`` (velocities: backward differences);
``position_force`` sends back that force and the master applies ``tau_m = -tau_s,d``;
``position_position`` sends back the slave's position and velocity and the master applies the
mirror PD, ``tau_m = Kp (x_s,d - x_m) + Kd (v_s,d - v_m)``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from ...vec import SCALAR, Vec, dot, sub
from ..encoder import Encoder
from ..registry import Registry
from .channel import Channel

ZERO = (0.0, 0.0, 0.0)

NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Coupling:
    """The PD coupling across the channel: ``architecture`` (position_force or
    position_position), ``kp`` [N/m], ``kd`` [N·s/m]."""

    architecture: str
    kp: float
    kd: float


@dataclass(frozen=True)
class SideContext:
    """What a side is built with: the sample period ``T`` [s], the motor limit [N], the
    coupling, the method's settings (None if it has none), its ``role`` (master or slave)."""

    T: float
    force_limit: float
    coupling: Coupling
    settings: Any = None
    role: str = "master"


class Side:
    """One computer's half of a method (see the module docstring). ``observers``: energies [J]
    (or other scalars) it records, ``{name: a few words}``; after each step, :meth:`observed`
    gives their values."""

    observers: ClassVar[Mapping[str, str]] = {}

    def __init__(self, ctx: SideContext):
        self.ctx = ctx
        self.T = ctx.T
        self.settings = ctx.settings

    def reset(self, x0: Vec) -> None:
        """Power-up at the first reading ``x0`` [m] (so the first displacement is 0)."""
        self.x = triple(x0)

    def velocity(self, x: Vec) -> tuple:
        """The backward difference (x(k) - x(k-1)) / T [m/s]; remembers x(k)."""
        T, p = self.T, self.x
        v = ((x[0] - p[0]) / T, (x[1] - p[1]) / T, (x[2] - p[2]) / T)
        self.x = triple(x)
        return v

    def saturate(self, tau: Vec) -> tuple:
        """``tau`` [N] clipped at the motor limit."""
        return clip(tau, self.ctx.force_limit)

    def step(self, x: Vec, packet: Any) -> tuple[tuple, Any]:  # pragma: no cover
        raise NotImplementedError

    def observed(self) -> dict[str, float]:
        return dict(zip(self.observers, self.observed_values(), strict=True))

    def observed_values(self) -> tuple:
        """The observers' values after the last step, in the order of ``observers``."""
        if not self.observers:
            return ()
        return tuple([float(getattr(self, name)) for name in self.observers])


def triple(x: Vec) -> tuple:
    """A 3-vector as a triple of floats (what a side keeps: immutable, no copy needed)."""
    return (float(x[0]), float(x[1]), float(x[2]))


def clip(tau: Vec, lim: float) -> tuple:
    """``tau`` [N] clipped per axis to [-lim, lim] (np.clip's values; a NaN stays NaN)."""
    c, lo = SCALAR.clip, -lim
    return (c(tau[0], lo, lim), c(tau[1], lo, lim), c(tau[2], lo, lim))


class TeleopMethod:
    """A registered bilateral method: ``name``, ``description``, ``Settings``, and its two
    sides' classes ``Master`` and ``Slave``."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    Settings: ClassVar[type | None] = None
    Master: ClassVar[type[Side]]
    Slave: ClassVar[type[Side]]


_REGISTRY = Registry(__name__, __path__, ("none",), "a teleoperation method")


def register(cls: type[TeleopMethod]) -> type[TeleopMethod]:
    """Class decorator: add a bilateral method to the registry."""
    if not NAME.match(cls.name):
        raise ValueError(f"{cls.__name__}: name {cls.name!r} must match {NAME.pattern}")
    for side in (cls.Master, cls.Slave):
        for obs in side.observers:
            if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", obs) or obs in RESERVED:
                raise ValueError(f"{cls.__name__}: observer name {obs!r} is not allowed")
    _REGISTRY.add(cls.name, cls)
    return cls


def methods() -> dict[str, type[TeleopMethod]]:
    """Every registered bilateral method by name (``none`` first, then alphabetical)."""
    return _REGISTRY.classes()  # type: ignore[return-value]


def names() -> list[str]:
    return list(methods())


def with_settings() -> dict[str, type]:
    """The methods that declare settings: name -> their ``Settings`` section."""
    return {n: m.Settings for n, m in methods().items() if m.Settings is not None}


COLUMNS = {
    "x_m_enc": (3,),
    "x_s_enc": (3,),
    "tau_m": (3,),
    "tau_s": (3,),
    "W_m": (),
    "W_s": (),
    "age_fwd": (),
    "age_bwd": (),
}
"""What the computers record each sample besides the method's observers: the sampled
positions [m], the applied motor forces [N], the sampled energy each computer booked into the
network at its motor (eq. 8 on that port) [J], and the age of the packet each side used
[samples] (-1: none yet)."""
RESERVED = frozenset(COLUMNS) | {"t", "scenario", "variant", "diverged", "provenance"}


class TeleopComputer:
    """The master's and the slave's computers and the channel between them, behind the
    computer interface of :mod:`hapticsim.loop`: counts in ((master's, slave's)), commands out
    ((tau_m, tau_s)), once a sample. In a sample the master steps first (reading what has
    arrived from the slave), then the slave; a packet sent at k is read at k + 1 at the
    earliest (:mod:`.channel`)."""

    def __init__(
        self,
        method: type[TeleopMethod],
        ctx: SideContext,
        channel: Channel,
        master_encoder: Encoder,
        slave_encoder: Encoder,
    ):
        self.master = method.Master(ctx)
        self.slave = method.Slave(SideContext(**{**ctx.__dict__, "role": "slave"}))
        self.channel = channel
        self.enc_m, self.enc_s = master_encoder, slave_encoder
        mo = [f"{n}" for n in self.master.observers]
        so = [f"{n}" for n in self.slave.observers]
        if set(mo) & set(so):
            raise ValueError(f"{method.name}: the sides' observers share names")
        self.observers = (*mo, *so)
        self.columns = {**COLUMNS, **{n: () for n in self.observers}}

    def _pos(self, enc: Encoder, counts: Any) -> tuple:
        return triple(enc.position(counts))

    def reset(self, counts: Any) -> None:
        xm, xs = self._pos(self.enc_m, counts[0]), self._pos(self.enc_s, counts[1])
        self.master.reset(xm)
        self.slave.reset(xs)
        self._k = 0
        self._xm, self._xs = xm, xs
        self._tm = self._ts = ZERO
        self._Wm = self._Ws = 0.0

    def step(self, counts: Any, held: Any = None) -> tuple[tuple, tuple]:
        k = self._k
        xm, xs = self._pos(self.enc_m, counts[0]), self._pos(self.enc_s, counts[1])
        # the sampled energy into the network at each motor over the last sample (eq. 8)
        self._Wm -= dot(self._tm, sub(xm, self._xm))
        self._Ws -= dot(self._ts, sub(xs, self._xs))
        fwd, bwd = self.channel.forward, self.channel.backward
        tm, out_m = self.master.step(xm, bwd.receive(k))
        fwd.send(out_m)
        ts, out_s = self.slave.step(xs, fwd.receive(k))
        bwd.send(out_s)
        self._xm, self._xs, self._tm, self._ts = xm, xs, tm, ts
        self._k = k + 1
        row = (
            xm,
            xs,
            tm,
            ts,
            self._Wm,
            self._Ws,
            fwd.age(k),
            bwd.age(k),
            *self.master.observed_values(),
            *self.slave.observed_values(),
        )
        return (tm, ts), row
