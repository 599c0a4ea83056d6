"""Teleoperation's metrics, from a run's arrays (:class:`~hapticsim.results.TeleopResult`):
passivity by the continuous-time truth, the drift, the force tracking and the stiffness and
impedance the hand feels; and the impedance wave variables should render in free space. SI
units; energies as :mod:`hapticsim.continuous.teleop_plant` defines them.
"""

from __future__ import annotations

import cmath
import math
from typing import Any

import numpy as np

PASSIVE_TOL = 1e-3
"""J: a teleoperator that generated no more than this (min of E_hand - E_env >= -1 mJ) is
passive by truth (the issue's threshold; it is above the trapezoid rule's error)."""
SETTLE = 0.05
"""s: the window averaged for a steady value."""


def _mean_before(r: Any, a: np.ndarray, t: float) -> np.ndarray:
    sel = (r.t > t - SETTLE) & (r.t <= t)
    return a[sel].mean(axis=0)


def felt_stiffness(r: Any, t1: float, t2: float, axis: int = 2) -> float:
    """The stiffness the hand feels [N/m]: the change of the hand's steady force on the master
    over the change of the master's steady position between two holds ending at ``t1`` and
    ``t2`` [s] (each averaged over the :data:`SETTLE` before it), along ``axis``. Pushing
    into the remote wall the force is negative and the displacement too: the ratio is
    positive."""
    dF = _mean_before(r, r.F_hand[:, axis], t2) - _mean_before(r, r.F_hand[:, axis], t1)
    dx = _mean_before(r, r.x_m[:, axis], t2) - _mean_before(r, r.x_m[:, axis], t1)
    return float(dF / dx)


def felt_mass(r: Any, t1: float, t2: float, axis: int = 2) -> tuple[float, float, float]:
    """The mass the hand feels in free motion [kg], with the damping [N·s/m] and the Coulomb
    level [N] beside it: the least-squares fit ``F_hand = m a + b v + f_c sign(v) + c`` of the
    grasp's force on the master's handle (hand -> device: to accelerate the handle along +z
    the hand pushes along +z) over the samples from ``t1`` to ``t2`` [s] along ``axis`` (v and
    a: central differences of the master's true position). Meant for the shipped script's
    set-point moves in free space, where the hand accelerates and stops the teleoperator: the
    low-frequency part of what it feels, a mass, a damper and the devices' friction."""
    keep = (r.t >= t1) & (r.t <= t2)
    T = float(r.t[1] - r.t[0])
    x = r.x_m[:, axis]
    v = np.gradient(x, T)
    a = np.gradient(v, T)
    A = np.column_stack([a[keep], v[keep], np.sign(v[keep]), np.ones(int(keep.sum()))])
    m, b, fc, _ = np.linalg.lstsq(A, r.F_hand[keep, axis], rcond=None)[0]
    return float(m), float(b), float(fc)


def felt_impedance(r: Any, frequency: float, start: float, axis: int = 2) -> complex:
    """The impedance the hand feels at ``frequency`` [Hz], Z = F_hand / v_m [N·s/m] along
    ``axis``: the phasors of the grasp's force on the master's handle and of the handle's
    position fitted by least squares (sine, cosine, offset, linear trend) over the samples from
    ``start`` [s] to the end (meant: whole periods of a steady sinusoidal motion), v = jω x.
    A mass m is felt as Z = jωm, a damper b as Z = b."""
    w = 2.0 * math.pi * frequency
    keep = r.t >= start
    t = r.t[keep]
    A = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones(t.size), t - t[0]])

    def phasor(y: np.ndarray) -> complex:
        c = np.linalg.lstsq(A, y, rcond=None)[0]
        # c_sin + j c_cos = j P for y = Re(P e^{jωt}): the factor j cancels in the ratio
        return complex(c[0], c[1])

    return phasor(r.F_hand[keep, axis]) / (1j * w * phasor(r.x_m[keep, axis]))


def wave_line_impedance(
    frequency: float,
    b: float,
    delay_samples: int,
    T: float,
    master: tuple[float, float],
    slave: tuple[float, ...],
    filter_bandwidth: float | None = None,
) -> complex:
    """The impedance [N·s/m] the hand should feel at ``frequency`` [Hz] through wave variables
    (:mod:`hapticsim.sampled.teleop.wave`'s equations, both devices velocity sources):
    ``master`` = (apparent mass [kg], viscous damping [N·s/m]) of the master along the axis,
    ``slave`` = (mass, damping[, stiffness [N/m]]) of the slave and what it touches (free
    space: its own; on a Kelvin-Voigt wall: its damping plus the wall's, the wall's stiffness),
    one-way delay ``D = delay_samples T``, each side's received wave optionally low-passed by
    the method's Tustin filter (ω_c T = ``filter_bandwidth``).

    Derived here (continuous time, s = jω; the sampling's own O(ωT) effects left out): the
    slave, Z_s = m_s s + b_s + k_s / s driven by tau_s = sqrt(2b) w_s - b v_s, reflects the wave
    it receives as u_s = Γ w_s with Γ = (b - Z_s)/(b + Z_s); each pass is G = e^{-sD} F (F the
    filter, 1 without), so the master's port force is -tau_m = b (1 - G²Γ)/(1 + G²Γ) v_m and the
    hand feels Z = m_m s + b_m + b (1 - G²Γ)/(1 + G²Γ). With massless devices and no filter
    that is b tanh(sD) in free space and b coth(sD) on a rigid end (a lossless line, recalled):
    the mass b D and the stiffness b / D at low frequency, the issue's checks; with the devices
    it is m_m + m_s + b D in free space at low frequency."""
    s = 1j * 2.0 * math.pi * frequency
    F = 1.0
    if filter_bandwidth is not None:
        d, zi = filter_bandwidth, cmath.exp(-s * T)  # the filter's z^-1
        F = d * (1.0 + zi) / ((2.0 + d) - (2.0 - d) * zi)
    G = cmath.exp(-s * delay_samples * T) * F
    m, c, *k = slave
    Zs = m * s + c + (k[0] / s if k else 0.0)
    gamma = (b - Zs) / (b + Zs)
    return master[0] * s + master[1] + b * (1.0 - G * G * gamma) / (1.0 + G * G * gamma)


def run_line_impedance(
    s: Any, variant: str, frequency: float, master: tuple, slave: tuple
) -> complex:
    """:func:`wave_line_impedance` for a scenario's run (its channel's one-way delay in samples,
    the method's impedance and filter; on the wall the slave's damping plus the wall's stated
    damping and its stated stiffness), ``master``/``slave`` as :func:`transparency_run` gives
    them."""
    from ..sampled.teleop.channel import delay_samples

    w = s.teleop_method_settings(variant)
    n = int(delay_samples(s.teleop.channel.delay, s.sample_period))
    wall = s.teleop.remote
    far = slave if wall.type != "wall" else (slave[0], slave[1] + wall.damping, wall.stiffness)
    return wave_line_impedance(
        frequency, w.impedance, n, s.sample_period, master, far, w.filter_bandwidth
    )


TRANSPARENCY = {
    "free": {"hold": 0.0, "amplitude": 0.01, "start": 0.0},
    "wall": {"hold": -0.028, "amplitude": 0.002, "start": 2.0},
}
"""The transparency runs (:func:`transparency_run`), per remote end: the arm's set-point holds
at ``hold`` [m] along z (reached over 0.2-0.8 s as the shipped script does: on the wall the
slave then rests on it, pressed ~5 N) and oscillates with ``amplitude`` [m] from ``start``
[s], after a raised-cosine onset of :data:`RAMP`; the impedance is fitted from :data:`FIT` to
:data:`DURATION` (whole periods at 0.5 Hz and 1 Hz; assumed long enough for the onset's
transient to decay through the devices' damping). On the wall the amplitude keeps the contact
(the force on the wall stays between about 4 and 5 N, measured)."""
RAMP, FIT, DURATION = 2.0, 4.0, 10.0


def transparency_run(
    delay: float, frequency: float, variant: str, remote: str = "free", mjcf: Any = None
) -> tuple[Any, Any, complex, tuple[float, float], tuple[float, float]]:
    """The shipped teleoperation scenario with ``remote`` (free space or the shipped wall),
    both devices without Coulomb friction (the master by ``device.frictionloss``, the slave by
    ``mjcf``: a copy of the shipped Excalibur MJCF with ``frictionloss`` 0, written to a
    temporary folder if not given; friction would make the felt impedance amplitude-dependent),
    the hand's set-point as :data:`TRANSPARENCY` says at ``frequency`` [Hz], one-way ``delay``
    [s]. Returns the scenario, the result, the impedance felt (:func:`felt_impedance`) and the
    master's and the slave's (apparent mass [kg], viscous damping [N·s/m]) along z as
    compiled."""
    import re
    import tempfile
    from pathlib import Path

    from ..continuous.factory import build_model, build_slave, model_card, models_dir
    from ..loop import simulate
    from ..scenario import load_scenario, shipped_scenario

    c = TRANSPARENCY[remote]
    with tempfile.TemporaryDirectory() as tmp:
        if mjcf is None:
            text = (models_dir() / "excalibur.xml").read_text()
            mjcf = Path(tmp) / "excalibur_frictionless.xml"
            mjcf.write_text(re.sub(r'frictionloss="[^"]*"', 'frictionloss="0"', text))
        h = c["hold"]
        s = load_scenario(
            shipped_scenario("teleop_wall_100ms"),
            [
                f"teleop.remote.type={remote}",
                f"teleop.channel.delay={delay}",
                "device.frictionloss=0",
                f"teleop.slave_model={mjcf}",
                f"duration={DURATION}",
                f"hand.setpoint=[[0, 0, 0, 0], [0.2, 0, 0, 0], [0.8, 0, 0, {h}]]",
                f"hand.excitation.components=[[{frequency}, {c['amplitude']}, 0]]",
                f"hand.excitation.start={c['start']}",
                f"hand.excitation.ramp={RAMP}",
                "hand.excitation.direction=[0, 0, 1]",
            ],
        )
        r = simulate(s, variant)
        axes = [model_card(m, 1).device[2] for m in (build_model(s), build_slave(s))]
    master, slave = ((a.apparent_mass, a.damping) for a in axes)
    return s, r, felt_impedance(r, frequency, FIT), master, slave


def metrics(r: Any, s: Any) -> dict[str, Any]:
    """One run's summary row: ``min_E_net_J`` (the least energy the teleoperator had absorbed;
    below zero it generated that much), ``passive`` (by truth, :data:`PASSIVE_TOL`),
    ``min_E_network_J`` (the same for the sampled two-port alone, at the motors), the sampled
    books' ``min_W_J`` (the computers' own view of that), ``drift_m`` (|x_m - x_s| at the end,
    averaged over the last :data:`SETTLE`), ``force_error_N`` (|F_hand - F_env| likewise),
    ``peak_force_N`` (the largest |F_env|), ``diverged`` (why the run stopped, or None)."""
    E_net = r.E_hand - r.E_env
    E_network = r.E_motor_m + r.E_motor_s
    end = float(r.t[-1]) if len(r.t) else 0.0
    drift = np.linalg.norm(_mean_before(r, r.x_m - r.x_s, end)) if len(r.t) else 0.0
    ferr = np.linalg.norm(_mean_before(r, r.F_hand - r.F_env, end)) if len(r.t) else 0.0
    out: dict[str, Any] = {
        "min_E_net_J": float(E_net.min()),
        "passive": bool(E_net.min() >= -PASSIVE_TOL) and r.diverged is None,
        "min_E_network_J": float(E_network.min()),
        "min_W_J": float((r.W_m + r.W_s).min()),
        "drift_m": float(drift),
        "force_error_N": float(ferr),
        "peak_force_N": float(np.linalg.norm(r.F_env, axis=1).max()),
        "diverged": r.diverged,
    }
    for name, a in r.observers.items():
        out[f"min_{name}_J"] = float(a.min())
    return out
