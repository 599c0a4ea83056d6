"""``none``: the PD couplings across the channel as they are, with no passivity control: the
baseline that delay makes active (see :mod:`hapticsim.sampled.teleop` for the two
architectures' equations; they are the textbook position-force and position-position
teleoperators, recalled, not read from a source).

Packets: master -> slave ``(x_m, v_m)`` [m, m/s]; slave -> master ``(tau_s, x_s, v_s)`` [N, m,
m/s] (position-force uses the force, position-position the position and velocity). Before the
first packet arrives a side couples to the other's power-up position, its own at rest (both
devices start at home).
"""

from __future__ import annotations

from typing import Any

from ...vec import Vec
from . import ZERO, Side, TeleopMethod, register


class Master(Side):
    """The master's computer: sends its position and velocity; applies the slave's force
    reversed (position_force) or the mirror PD (position_position)."""

    def reset(self, x0: Vec) -> None:
        super().reset(x0)
        self.x0 = self.x

    def law(self, x: Vec, v: Vec, packet: Any) -> tuple:
        c = self.ctx.coupling
        if packet is None:
            tau_s, xs, vs = ZERO, self.x0, ZERO
        else:
            tau_s, xs, vs = packet
        if c.architecture == "position_force":
            return (-tau_s[0], -tau_s[1], -tau_s[2])
        return pd(c.kp, c.kd, xs, x, vs, v)

    def step(self, x: Vec, packet: Any) -> tuple[tuple, Any]:
        v = self.velocity(x)
        tau = self.saturate(self.law(x, v, packet))
        return tau, (self.x, v)


class Slave(Side):
    """The slave's computer: a PD on the delayed master position and velocity; sends its force,
    position and velocity."""

    def reset(self, x0: Vec) -> None:
        super().reset(x0)
        self.x0 = self.x

    def law(self, x: Vec, v: Vec, packet: Any) -> tuple:
        c = self.ctx.coupling
        xm, vm = (self.x0, ZERO) if packet is None else packet
        return pd(c.kp, c.kd, xm, x, vm, v)

    def step(self, x: Vec, packet: Any) -> tuple[tuple, Any]:
        v = self.velocity(x)
        tau = self.saturate(self.law(x, v, packet))
        return tau, (tau, self.x, v)


def pd(kp: float, kd: float, x_ref: Vec, x: Vec, v_ref: Vec, v: Vec) -> tuple:
    """The PD coupling's force ``Kp (x_ref - x) + Kd (v_ref - v)`` [N] per axis."""
    return (
        kp * (x_ref[0] - x[0]) + kd * (v_ref[0] - v[0]),
        kp * (x_ref[1] - x[1]) + kd * (v_ref[1] - v[1]),
        kp * (x_ref[2] - x[2]) + kd * (v_ref[2] - v[2]),
    )


@register
class NoControl(TeleopMethod):
    name = "none"
    description = "PD coupling, no passivity control"
    Master = Master
    Slave = Slave
