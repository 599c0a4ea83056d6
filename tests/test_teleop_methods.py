"""The bilateral methods (hapticsim.sampled.teleop) on hand-made sequences: the PD couplings'
laws, the wave port's losslessness, wave variables' transparency over a delayed channel
against its closed form (a rigid remote end felt as b / D), and the cross-checks against ports
of the public implementations (OSim-Telerehab's wave controller, a TDPA library's PO/PC)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hapticsim.sampled import teleop
from hapticsim.sampled.encoder import Encoder
from hapticsim.sampled.teleop import Coupling, SideContext, TeleopComputer
from hapticsim.sampled.teleop import tdpa as tdpa_module
from hapticsim.sampled.teleop import wave as wave_module
from hapticsim.sampled.teleop.channel import Channel, ChannelSettings

from .osim_wave_port import OSimWave
from .tdpa_library_port import LibraryTDPA

T = 1e-3


def _ctx(architecture="position_force", settings=None, kp=2000.0, kd=20.0):
    return SideContext(T, 200.0, Coupling(architecture, kp, kd), settings)


def test_the_registry_lists_none_first_and_the_others():
    assert teleop.names()[0] == "none"
    assert {"none", "tdpa", "tdpa_capped", "wave", "wave_filtered", "tank", "tank_surplus"} <= set(
        teleop.names()
    )


def test_the_plain_names_are_the_published_methods_and_the_variants_say_how():
    """The naming rule: ``tdpa`` has no damping cap (none in the library read), ``wave`` no
    filter and no drift correction; the variants carry the change in their names."""
    ms = teleop.methods()
    assert ms["tdpa"].Settings is None
    assert ms["tdpa_capped"].Settings().max_damping == 300.0
    assert ms["wave"].Settings().filter_bandwidth is None
    assert ms["wave"].Settings().drift_gain == 0.0
    assert ms["wave_filtered"].Settings().filter_bandwidth == 0.1
    assert ms["wave_filtered"].Master is ms["wave"].Master  # one implementation of the port
    assert ms["tdpa_capped"].Master is ms["tdpa"].Master


@pytest.mark.parametrize("architecture", ["position_force", "position_position"])
def test_pd_coupling_laws(architecture):
    none = teleop.methods()["none"]
    m, s = none.Master(_ctx(architecture)), none.Slave(_ctx(architecture))
    z = np.zeros(3)
    m.reset(z)
    s.reset(z)
    xm, xs = np.array([0.0, 0.0, -0.002]), np.array([0.0, 0.0, 0.001])
    # slave: Kp (x_m - x_s) + Kd (v_m - v_s), v from the packet and its own backward difference
    tau_s, back = s.step(xs, (xm, np.array([0.0, 0.0, -0.1])))
    tau_s = np.asarray(tau_s)  # the sides' vectors are triples of floats
    v_s = xs / T
    assert tau_s == pytest.approx(2000.0 * (xm - xs) + 20.0 * (np.array([0, 0, -0.1]) - v_s))
    tau_m, _ = m.step(xm, back)
    if architecture == "position_force":
        assert tau_m == pytest.approx(-tau_s)
    else:
        assert tau_m == pytest.approx(2000.0 * (xs - xm) + 20.0 * (v_s - xm / T))


def test_wave_port_is_lossless():
    rng = np.random.default_rng(0)
    port = wave_module.Port(80.0, None, 0.0)
    for _ in range(100):
        v, w = rng.normal(size=3), rng.normal(size=3)
        tau, u = map(np.asarray, port.step(np.zeros(3), v, w, np.zeros(3)))
        assert float(-tau @ v) == pytest.approx(0.5 * float(u @ u - w @ w), rel=1e-12)


def test_wave_matches_the_osim_telerehab_port_with_filter_and_drift_correction():
    """Same sequence through both: OSim's one bandwidth δ = 0.5 is its filter's ω_c T and its
    drift gain (0.5 in 1/s here: the two settings hapticsim keeps apart)."""
    b, delta = 60.0, 0.5
    ours = wave_module.Port(b, delta, delta)
    ref = OSimWave(b, delta)
    rng = np.random.default_rng(3)
    corrected = 0
    for _ in range(400):
        x, v, w, xr = rng.normal(0, [0.01, 0.1, 1.0, 0.01])
        ref.pre_process(xr, w)
        f_ref = ref.process(x, v)
        u_ref = ref.post_process()
        tau, u = ours.step(np.array([x, 0, 0]), np.array([v, 0, 0]), np.array([w, 0, 0]),
                           np.array([xr, 0, 0]))  # fmt: skip
        assert tau[0] == pytest.approx(f_ref, rel=1e-12, abs=1e-12)
        assert u[0] == pytest.approx(u_ref, rel=1e-12, abs=1e-12)
        corrected += (x - xr) * ref.wf >= 0
    assert corrected > 100  # the correction branch was exercised


def _rigid_remote(method, settings, delay, f_hz, amplitude=0.01, seconds=4.0):
    """The master moved along z as amplitude sin(2 pi f t); the slave held still (a rigid remote
    end). Returns (t, x_m, tau_m)."""
    K = int(seconds / T) + 1
    ch = Channel.of(ChannelSettings(delay=delay), T, K)
    comp = TeleopComputer(method, _ctx(settings=settings), ch, Encoder(0.0), Encoder(0.0))
    t = np.arange(K) * T
    x = amplitude * np.sin(2 * math.pi * f_hz * t)
    comp.reset(((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    tau = np.empty(K)
    for k in range(K):
        (tm, _), _ = comp.step(((0.0, 0.0, x[k]), (0.0, 0.0, 0.0)))
        tau[k] = tm[2]
    return t, x, tau


@pytest.mark.parametrize("delta", [None, 0.1])
@pytest.mark.parametrize("delay", [0.02, 0.05])
def test_wave_variables_render_a_rigid_remote_end_as_b_over_d(delay, delta):
    """Niemeyer & Slotine: a rigid remote end is felt as b s coth(s D), b / D at low frequency
    (D the one-way delay, here n T samples): the in-phase part of the master's force over its
    displacement at 0.2 Hz within 5% of -b / D. With the wave filter (ω_c = δ / T) each pass
    through a first-order low-pass adds 1/ω_c of delay at low frequency, one on each side per
    round trip: b / (D + 1/ω_c) (derived from the equations; 10 ms at δ = 0.1)."""
    b = 100.0
    s = wave_module.WaveSettings(impedance=b, filter_bandwidth=delta)
    t, x, tau = _rigid_remote(teleop.methods()["wave"], s, delay, 0.2)
    keep = t > 1.0
    A = np.column_stack([x[keep], np.gradient(x, T)[keep], np.ones(keep.sum())])
    k_felt = -np.linalg.lstsq(A, tau[keep], rcond=None)[0][0]
    D = round(delay / T) * T + (0.0 if delta is None else T / delta)
    assert k_felt == pytest.approx(b / D, rel=0.05)


def _free_remote(b: float, delay: float, f_hz: float, amplitude=0.01, seconds=12.0):
    """Wave variables (unfiltered) with the master moved along z as amplitude sin(2 pi f t),
    faded in over the first 2 s, and a free remote end: the slave's position is advanced each
    sample by the velocity that makes its wave port's force zero, v_s = sqrt(2/b) w (then u_s =
    w: the wave comes back unchanged), a massless slave in free space. The sides are stepped as
    TeleopComputer steps them (master, then slave; a packet read one sample after it was sent
    at the earliest). Returns (t, x_m, tau_m, max |tau_s|)."""
    method = teleop.methods()["wave"]
    ctx = _ctx(settings=wave_module.WaveSettings(impedance=b))
    master = method.Master(ctx)
    slave = method.Slave(SideContext(**{**ctx.__dict__, "role": "slave"}))
    K = int(seconds / T) + 1
    ch = Channel.of(ChannelSettings(delay=delay), T, K)
    t = np.arange(K) * T
    fade = np.where(t < 2.0, 0.5 * (1 - np.cos(np.pi * np.minimum(t, 2.0) / 2.0)), 1.0)
    x = amplitude * fade * np.sin(2 * math.pi * f_hz * t)
    z = np.zeros(3)
    master.reset(z)
    slave.reset(z)
    xs = z.copy()
    tau = np.empty(K)
    worst = 0.0
    for k in range(K):
        tm, out = master.step(np.array([0.0, 0.0, x[k]]), ch.backward.receive(k))
        ch.forward.send(out)
        pkt = ch.forward.receive(k)
        w = np.zeros(3) if pkt is None else np.asarray(pkt[1])
        xs = xs + T * math.sqrt(2.0 / b) * w
        ts, back = slave.step(xs, pkt)
        ch.backward.send(back)
        tau[k] = tm[2]
        worst = max(worst, float(np.abs(ts).max()))
    return t, x, tau, worst


@pytest.mark.parametrize("delay", [0.02, 0.05])
def test_wave_variables_render_free_space_as_the_mass_b_d(delay):
    """Niemeyer & Slotine (the issue's statement; derived in wave.py): a free remote end is felt
    as b s tanh(s D), the mass b D at low frequency. From the port's equations with the
    channel's n = D/T samples each way and the backward-difference velocity, the force the hand
    must apply to a massless master, -tau_m, over its displacement x is exactly (z = e^{jωT})

        H(z) = b (1 - z^-2n) / (1 + z^-2n) (1 - z^-1) / T,

    (derived here, not from the code), which tends to -(b D) ω² at low frequency. Measured: the
    response at 0.2 Hz fitted over whole periods after the fade-in, against H within 0.1%; its
    mass, -Re H / ω², against b D within 5% (the issue's check; measured +0.03% and +0.14%)."""
    b, f = 100.0, 0.2
    t, x, tau, worst = _free_remote(b, delay, f)
    assert worst < 1e-9  # the harness keeps the slave's force at zero: a free end
    w = 2 * math.pi * f
    keep = t >= 2.0  # 2 whole periods at 0.2 Hz from 2 s to 12 s
    A = np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep]), np.ones(keep.sum())])
    (fs, fc, _), *_ = np.linalg.lstsq(A, -tau[keep], rcond=None)
    (xs_, xc, _), *_ = np.linalg.lstsq(A, x[keep], rcond=None)
    measured = complex(fs, fc) / complex(xs_, xc)  # phasors of sin and cos alike
    n = round(delay / T)
    zi = np.exp(-1j * w * T)
    exact = b * (1 - zi ** (2 * n)) / (1 + zi ** (2 * n)) * (1 - zi) / T
    assert abs(measured - exact) <= 1e-3 * abs(exact)  # measured: 0.009%
    mass = -measured.real / w**2
    assert mass == pytest.approx(b * n * T, rel=0.05)


def test_tdpa_observer_books_as_the_library_while_the_pc_is_idle():
    """With the force held over the sample and the flow its mean velocity over that sample,
    ``Port`` books the same E_in, E_out and observer as the library's PassivityObserver."""
    rng = np.random.default_rng(5)
    ours = tdpa_module.Port(T, None, 1e9)
    lib = LibraryTDPA()
    remote = 0.0
    tau_prev = np.zeros(3)
    for _ in range(300):
        dx = rng.normal(0, 1e-5, 3)
        remote += abs(rng.normal(0, 1e-4))  # the remote input energy only grows
        W = ours.observe(dx, remote + 10.0)  # enough energy that no PC acts
        lib.observer(dx / T, -tau_prev, remote + 10.0, T)
        assert lib.passive and W >= 0
        assert ours.E_in == pytest.approx(lib.E_in, rel=1e-12, abs=1e-15)
        assert ours.E_out == pytest.approx(lib.E_out, rel=1e-12, abs=1e-15)
        assert W == pytest.approx(lib.E_PC, rel=1e-12)
        tau_prev = np.asarray(ours.control(rng.normal(0, 5.0, 3), dx))


def test_tdpa_pc_applies_the_library_damper():
    """Given the same observer deficit and motion, the series PC's force equals the library's
    effort change beta flow (effort = -tau at a motor)."""
    ours = tdpa_module.Port(T, None, 1e9)
    lib = LibraryTDPA()
    dx = np.array([2e-6, -1e-6, 3e-6])
    ours.W = -4e-4
    lib.E_PC, lib.passive, lib.n2 = -4e-4, False, float((dx / T) @ (dx / T))
    tau_c = np.array([1.0, -2.0, 0.5])
    tau = np.asarray(ours.control(tau_c, dx))
    effort = lib.controller(dx / T, -tau_c, T)
    assert -tau == pytest.approx(effort, rel=1e-12)
    # the damper dissipates the deficit over a sample at the same velocity
    assert float(-(tau - tau_c) @ dx) == pytest.approx(4e-4, rel=1e-12)


def _tank_settings(**kw):
    """``tank_surplus``'s (this project's variant; ``tank`` is in test_teleop_tank.py)."""
    from hapticsim.sampled.teleop.tank import SurplusTankSettings

    return SurplusTankSettings(**kw)


def test_tank_surplus_adds_a_packets_energy_once_and_books_the_held_force():
    from hapticsim.sampled.teleop.tank import SurplusTank as Tank

    tank = Tank(_tank_settings(initial_level=0.01), T, 200.0)
    tank.receive(0, 0.002)
    tank.receive(0, 0.002)  # the same packet, held: nothing more
    tank.receive(2, 0.001)
    tank.receive(1, 0.005)  # overtaken: older than the one in use
    assert tank.H == pytest.approx(0.013)
    tank.tau = np.array([0.0, 0.0, -5.0])
    tank.book(np.array([0.0, 0.0, -1e-4]))  # the held force did 0.5 mJ on the device
    assert tank.H == pytest.approx(0.0125)


def test_tank_surplus_limits_the_force_to_what_it_holds():
    from hapticsim.sampled.teleop.tank import SurplusTank as Tank

    tank = Tank(_tank_settings(initial_level=1e-4), T, 200.0)
    dx = np.array([1e-5, 0.0, -2e-5])
    tau_d = np.array([50.0, 3.0, -80.0])  # would take 2.1 mJ over a sample at this motion
    tau = tank.limit(tau_d, dx)
    assert float(tau @ dx) == pytest.approx(1e-4, rel=1e-12)  # the whole tank, no more
    assert tau[1] == 3.0  # only the component along the motion changes
    # a force that feeds the tank is not touched
    assert np.array_equal(tank.limit(-tau_d, dx), -tau_d)


def test_tank_surplus_cap_dissipates_the_excess():
    from hapticsim.sampled.teleop.tank import SurplusTank as Tank

    tank = Tank(_tank_settings(initial_level=0.05, desired_level=0.01, max_level=0.02), T, 200.0)
    e = tank.send()  # 10% of the 0.04 J surplus goes out, then the cap takes the rest above it
    assert e == pytest.approx(0.004)
    assert tank.H == 0.02 and tank.dissipated == pytest.approx(0.026)
