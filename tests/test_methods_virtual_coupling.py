"""Virtual coupling (sampled/methods/virtual_coupling.py): the two-port's Llewellyn margins
against their closed form, the stiffest absolutely stable coupling against the known case
(Colgate & Schenkel on the coupling) and against the exact ZOH stability boundary of the
reference model, the coupling and proxy equations on hand-made sequences, and on the
independent reference model the claim: the wall feels no stiffer than the coupling."""

from __future__ import annotations

import numpy as np
import pytest

from hapticsim.sampled.methods.device_info import DeviceInfo
from hapticsim.sampled.methods.virtual_coupling import (
    VirtualCoupling,
    VirtualCouplingSettings,
    absolutely_stable,
    llewellyn_margins,
    stiffest_coupling,
    two_port,
)
from hapticsim.vec import dot, sub

from .method_loops import COLGATE, DEVICE, AxisWall, T, check_interface, closed_loop
from .reference_model import zoh_boundary_stiffness

B = 8.0  # N s/m
INFO = DeviceInfo((B, 9.0, 10.0), (1.7, 2.2, 2.7))  # designed on the least-damped axis


def make(damping: float = 0.0, fraction: float = 0.9, limit: float = 200.0) -> VirtualCoupling:
    method = VirtualCoupling(VirtualCouplingSettings(damping, fraction), T, limit, INFO)
    method.reset((0.0, 0.0, 0.0))
    return method


# --- the two-port -------------------------------------------------------------------------


@pytest.mark.parametrize(("K_c", "B_c"), [(5e3, 0.0), (12e3, 2.0), (3e3, 6.0), (2e4, 1.0)])
def test_margins_have_the_closed_form(K_c, B_c):
    """On the grid, Re z11 = b + B_c cos θ - K_c T/2, Re z22 = B_c + K_c T/2 and
    2 Re z11 Re z22 - Re P - |P| = 2[(Re z11)(Re z22) - B_c^2 cos^2(θ/2)]: the algebra of the
    module's docstring, checked numerically (P = z12 z21)."""
    theta = np.pi * np.arange(1, 513) / 512
    z11, P, z22 = two_port(K_c, B_c, B, T, theta)
    kappa = K_c * T / 2
    re11 = B + B_c * np.cos(theta) - kappa
    assert np.allclose(z11.real, re11, rtol=0, atol=1e-9)
    assert np.allclose(z22.real, B_c + kappa, rtol=0, atol=1e-9)
    third = 2 * z11.real * z22.real - P.real - np.abs(P)
    scale = 1e-12 * np.abs(P)  # Re P and |P| cancel near θ = 0
    assert np.all(
        np.abs(third - 2 * (re11 * (B_c + kappa) - (B_c * np.cos(theta / 2)) ** 2)) <= scale + 1e-9
    )
    margins = llewellyn_margins(K_c, B_c, B, T)
    assert margins[0] == pytest.approx(B - B_c - kappa, abs=1e-9)
    assert margins[1] == pytest.approx(B_c + kappa, abs=1e-9)


@pytest.mark.parametrize(
    ("b", "B_c", "T_s"), [(8.0, 0.0, 1e-3), (8.0, 3.0, 1e-3), (2.0, 0.5, 5e-4)]
)
def test_stiffest_coupling_is_colgate_on_the_coupling(b, B_c, T_s):
    """The known case: absolutely stable iff b >= K_c T/2 + B_c, the Colgate-Schenkel bound of
    the coupling as if the VE were rigid [S] (16 kN/m for b = 8 N·s/m at 1 kHz)."""
    assert stiffest_coupling(B_c, b, T_s) == pytest.approx(2 * (b - B_c) / T_s, rel=1e-8)
    assert absolutely_stable(0.99 * 2 * (b - B_c) / T_s, B_c, b, T_s)
    assert not absolutely_stable(1.01 * 2 * (b - B_c) / T_s, B_c, b, T_s)


def test_coupling_damping_costs_stiffness():
    """A sampled damper looks negative at the Nyquist frequency, so B_c lowers the stiffest
    absolutely stable K_c, and at B_c >= b no coupling is."""
    ceilings = [stiffest_coupling(B_c, B, T) for B_c in (0.0, 1.0, 4.0, 7.0)]
    assert ceilings == sorted(ceilings, reverse=True)
    with pytest.raises(ValueError, match="no absolutely stable coupling"):
        stiffest_coupling(B, B, T)
    with pytest.raises(ValueError, match="no coupling stiffness is absolutely stable"):
        make(damping=B)


@pytest.mark.parametrize("m", [0.05, 1.7, 50.0])
@pytest.mark.parametrize("B_c", [0.0, 2.0, 4.0])
def test_no_looser_than_the_exact_rigid_wall_boundary(m, B_c):
    """Independent check on the reference model: absolutely stable couplings must at least be
    stable on a rigid VE with nothing at the handle; the exact ZOH stability boundary of the
    device on the sampled spring-damper is never below K_c* (for any mass), and at B_c = 0 it
    meets it as m grows (measured: 16438, 16012, 16000.5 N/m for 0.05, 1.7, 50 kg)."""
    ceiling = stiffest_coupling(B_c, B, T)
    boundary = zoh_boundary_stiffness(B_c, m, B, T, rel_tol=1e-6)
    assert ceiling <= boundary
    if B_c == 0.0 and m == 50.0:
        assert boundary == pytest.approx(ceiling, rel=1e-4)


def test_design_on_the_least_damped_axis():
    """One isotropic coupling, a fraction of the ceiling of the least-damped axis."""
    assert make().stiffness == pytest.approx(0.9 * 2 * B / T, rel=1e-8)
    assert make(2.0, 0.5).stiffness == pytest.approx(0.5 * 2 * (B - 2.0) / T, rel=1e-8)


# --- the coupling and the proxy -------------------------------------------------------------


def drive(method, xs, ve) -> dict[str, list]:
    method.reset(xs[0])
    out: dict[str, list] = {"f": [], "f_m": [], "p": [], "x": [], "f2": []}
    prev = xs[0]
    for x in xs:
        dx = sub(x, prev)
        prev = x
        f2 = ve.force(x, dx)
        f, f_m = method.step(x, dx, f2, ve.force)
        for key, value in (("f", f), ("f_m", f_m), ("p", method.proxy), ("x", x), ("f2", f2)):
            out[key].append(value)
        for name, value in method.observed().items():
            out.setdefault(name, []).append(value)
    return out


@pytest.mark.parametrize(("damping", "wall_damping"), [(0.0, 0.0), (3.0, 0.0), (3.0, 20.0)])
def test_coupling_and_proxy_equations(damping, wall_damping):
    """At every sample f = K_c (x - p) + (B_c/T)((x - p)(k) - (x - p)(k-1)), the VE at the
    proxy gives the same force (residual under 1e-9 N), and the method's part is f - f2. A
    damped wall's force jumps at its surface (B δ' at zero depth while entering): there the
    proxy stops on the surface with the coupling force inside the jump, and the residual
    observer reports the gap."""
    rng = np.random.default_rng(8)
    xs = [tuple(v) for v in np.cumsum(rng.normal(0, 2e-4, (300, 3)), axis=0) - [1e-3, 0, 0]]
    wall = AxisWall(1.6e5, wall_damping)
    m = make(damping, limit=np.inf)
    h = drive(m, xs, wall)
    stretch_prev, jumps = (0.0, 0.0, 0.0), 0
    for k in range(300):
        stretch = sub(h["x"][k], h["p"][k])
        expect = tuple(
            m.stiffness * s + damping / T * (s - sp)
            for s, sp in zip(stretch, stretch_prev, strict=True)
        )
        assert h["f"][k] == pytest.approx(expect, rel=1e-12, abs=1e-12)
        p_prev = h["p"][k - 1] if k else h["x"][0]
        dp = sub(h["p"][k], p_prev)
        gap = np.linalg.norm(np.subtract(h["f"][k], wall.force(h["p"][k], dp)))
        assert h["proxy_residual"][k] == pytest.approx(gap, rel=1e-9, abs=1e-12)
        if gap > 1e-9:
            jumps += 1
            assert wall_damping > 0 and abs(h["p"][k][0]) < 1e-15
            outside, inside = (wall.force((s, 0.0, 0.0), dp)[0] for s in (1e-15, -1e-15))
            assert min(outside, inside) <= h["f"][k][0] <= max(outside, inside)
        assert h["f_m"][k] == sub(h["f"][k], h["f2"][k])
        assert h["E_coupling"][k] == pytest.approx(0.5 * m.stiffness * dot(stretch, stretch))
        stretch_prev = stretch
    assert sum(1 for f in h["f2"] if f[0] != 0.0) > 50  # the wall was touched
    assert (jumps > 0) == (wall_damping > 0)  # the surface case was exercised


def test_free_space_proxy_is_the_device():
    """Without a VE force and without coupling damping the proxy sits on the device: no drag."""
    xs = [(1e-3 * np.sin(0.05 * k), 2e-4 * k, 0.0) for k in range(100)]
    h = drive(make(), xs, AxisWall(1e5))  # x > 0 stays outside except where sin < 0
    for k in range(100):
        if xs[k][0] > 0 and (k == 0 or xs[k - 1][0] > 0):
            assert h["f"][k] == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_batch_equals_scalar():
    """One implementation: a (3, B) batch with per-run (damped) walls gives the float results
    bit for bit, the surface bisection included."""
    rng = np.random.default_rng(9)
    runs, n = 3, 120
    stiff = np.array([2e4, 1.6e5, 1.6e6])
    paths = np.cumsum(rng.normal(0, 2e-4, (n, 3, runs)), axis=0) - np.array([5e-4, 0, 0])[:, None]
    batch = drive(make(2.0), [paths[k] for k in range(n)], AxisWall(stiff, 20.0))
    jumps = 0
    for r in range(runs):
        single = drive(
            make(2.0), [tuple(paths[k, :, r]) for k in range(n)], AxisWall(float(stiff[r]), 20.0)
        )
        assert [tuple(float(c[r]) for c in f) for f in batch["f"]] == single["f"]
        assert [float(v[r]) for v in batch["proxy_residual"]] == single["proxy_residual"]
        jumps += sum(1 for v in single["proxy_residual"] if v > 1e-9)
    assert jumps > 0  # the bisection ran, in the batch next to converged runs


# --- the claim on the reference model -----------------------------------------------------


@pytest.mark.parametrize("wall", [10, 100, 1000])
def test_the_wall_feels_no_stiffer_than_the_coupling(wall):
    """The held device pushing 8 N on walls 10x, 100x, 1000x the Colgate bound: stable
    (under 1 µm of motion in the last 0.5 s of 4 s), passive (W + dissipation >= 0 on the
    exact trajectory), and the steady push over the penetration is the series stiffness
    K K_c/(K + K_c) (measured to 1e-6), always below K_c = 14.4 kN/m."""
    K = wall * COLGATE
    m = make()
    loop = closed_loop(m, AxisWall(K), 4000)
    late = slice(-500, None)
    felt = float(np.mean(-loop.f[late]) / np.mean(-loop.run.x[late]))
    assert felt == pytest.approx(K * m.stiffness / (K + m.stiffness), rel=1e-6)
    assert felt < m.stiffness
    assert np.ptp(loop.run.x[late]) < 1e-6
    assert float(np.min(loop.W + loop.dissipated())) >= -1e-12


@pytest.mark.parametrize(("fraction", "grows"), [(0.95, False), (1.05, True)])
def test_the_ceiling_is_where_a_rigid_wall_goes_unstable(fraction, grows):
    """The device alone (no hand, a constant 8 N push) resting on a nearly rigid wall (1000x):
    an oscillation decays under 0.95 K_c* and grows over 1.05 K_c* (measured: peak-to-peak
    21.1 -> 15.6 µm and 21.2 -> 28.1 µm from the first to the last 0.5 s of 3 s)."""
    K = 1000 * COLGATE
    m = make(fraction=1.0)
    m.stiffness *= fraction
    felt = K * m.stiffness / (K + m.stiffness)
    loop = closed_loop(m, AxisWall(K), 3000, x0=-8.0 / felt, v0=1e-3, params=DEVICE)
    first, last = np.ptp(loop.run.x[:500]), np.ptp(loop.run.x[-500:])
    assert (last > 1.2 * first) if grows else (last < 0.8 * first)


def test_interface():
    """The registry's contract: name, observers by name, settings with RANGES, one run and a
    batch."""
    check_interface(VirtualCoupling, VirtualCouplingSettings(), INFO)
