"""Energy bounding (sampled/methods/energy_bounding.py): what it books and the bound it
enforces, that no displacement sequence can drive its energy negative, and the paper's claim on
the independent reference model: passive and stable at 10x the Colgate bound with the right b;
with a wrong b, what happens; and what the bound does to the wall the user feels."""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hapticsim.sampled.methods.device_info import DeviceInfo
from hapticsim.sampled.methods.energy_bounding import BoundingSettings, EnergyBounding
from hapticsim.vec import dot, scale, sub

from .method_loops import (
    COLGATE,
    DEVICE,
    DISPLACEMENTS,
    FORCES,
    AxisParams,
    AxisWall,
    NoMethod,
    T,
    check_interface,
    closed_loop,
)

B = 8.0  # N s/m, the reference model's device damping
INFO = DeviceInfo((B, B, B), (1.7, 1.7, 1.7))
LIMIT = 200.0


def make(factor: float = 1.0, info: DeviceInfo = INFO, limit: float = LIMIT) -> EnergyBounding:
    method = EnergyBounding(BoundingSettings(factor), T, limit, info)
    method.reset((0.0, 0.0, 0.0))
    return method


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(DISPLACEMENTS, FORCES), min_size=2, max_size=60))
def test_books_the_damper_and_bounds_the_force(seq):
    """E(k) = E(k-1) + (b/T)|Δx|^2 + f(k-1)·Δx exactly (f applied), and f = s f2 with
    s = min(1, sqrt(4 b E/T)/|f2|): shortened along its own direction, never lengthened."""
    m = make(limit=math.inf)
    E, f_prev = 0.0, (0.0, 0.0, 0.0)
    for dx, f2 in seq:
        f, removed = m.step(None, dx, f2, None)
        E = E + (B * dot(dx, dx)) / T + dot(f_prev, dx)
        assert m.E == pytest.approx(E, rel=1e-12, abs=1e-15)
        bound = math.sqrt(4 * B * max(m.E, 0.0) / T)
        norm = math.sqrt(dot(f2, f2))
        s = min(1.0, bound / norm) if norm > 0 else 1.0
        assert m.fraction == pytest.approx(s, rel=1e-12)
        assert f == scale(m.fraction, f2)
        assert removed == sub(f, f2)
        assert math.sqrt(dot(f, f)) <= bound * (1 + 1e-12) or norm == 0
        f_prev = f


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(DISPLACEMENTS, FORCES), min_size=1, max_size=80))
def test_no_displacement_sequence_drives_E_negative(seq):
    """The guarantee, for any device motion: E(k) >= 0 at every sample, so the VE never
    generates more than the damper dissipates."""
    m = make(limit=math.inf)
    for dx, f2 in seq:
        m.step(None, dx, f2, None)
        assert m.E >= -1e-15 * (1 + abs(m.E))


@pytest.mark.parametrize("f2", [(0.0, 0.0, -50.0), (30.0, -20.0, 40.0)])
def test_the_worst_next_step_drains_a_bounded_E_to_zero(f2):
    """The bound is tight: with the force bound-limited, the worst next displacement
    Δx = -f T/(2b) takes E to 0 (to rounding), any other leaves more."""
    m = make(limit=math.inf)
    m.step(None, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None)
    m.step(None, (1e-4, -2e-4, 1e-4), (0.0, 0.0, 0.0), None)  # earns (b/T)|Δx|^2 = 0.48 mJ
    f, _ = m.step(None, (0.0, 0.0, 0.0), f2, None)
    assert m.fraction < 0.5
    worst = scale(-T / (2 * B), f)
    for dx, drained in ((worst, True), (scale(0.9, worst), False), (scale(1.1, worst), False)):
        trial = copy.deepcopy(m)
        trial.step(None, dx, (0.0, 0.0, 0.0), None)
        if drained:
            assert trial.E == pytest.approx(0.0, abs=1e-12 * m.E)
        else:
            assert trial.E > 0.005 * m.E


def test_uses_the_least_damped_axis_and_rejects_no_damping():
    """One b for three axes: the smallest (the only sound scalar); b = 0 leaves nothing to
    bound by."""
    assert make(info=DeviceInfo((9.0, 3.0, 5.0), (1.0, 1.0, 1.0))).damping == (3.0, 3.0, 3.0)
    assert make(2.0, DeviceInfo((9.0, 3.0, 5.0), (1.0, 1.0, 1.0))).damping == (6.0, 6.0, 6.0)
    with pytest.raises(ValueError, match="b > 0"):
        make(info=DeviceInfo((9.0, 0.0, 5.0), (1.0, 1.0, 1.0)))
    with pytest.raises(ValueError, match=r"greater than or equal to 0\.01"):
        make(0.0)


def test_batch_equals_scalar():
    """One implementation: a (3, B) batch gives the float results bit for bit."""
    rng = np.random.default_rng(7)
    n, runs = 150, 4
    dxs = rng.normal(0, 2e-4, (n, 3, runs))
    f2s = rng.normal(0, 40.0, (n, 3, runs))
    batch = make()
    batch.reset(np.zeros((3, runs)))
    out = [batch.step(None, dxs[k], f2s[k], None)[0] for k in range(n)]
    for r in range(runs):
        single = make()
        for k in range(n):
            f, _ = single.step(None, tuple(dxs[k, :, r]), tuple(f2s[k, :, r]), None)
            assert tuple(float(c[r]) for c in out[k]) == f
        assert float(batch.E[r]) == single.E


# --- closed loop: the held device on a wall 10x past the Colgate bound -----------------------

K10 = 10 * COLGATE  # 160 kN/m


def wall_runs() -> dict[str, object]:
    """4 s of the held device hitting the 160 kN/m wall at 0.2 m/s and pushing 8 N."""
    runs = {"none": closed_loop(NoMethod(), AxisWall(K10), 4000)}
    for factor in (1.0, 0.5, 2.0):
        runs[f"b x {factor}"] = closed_loop(make(factor), AxisWall(K10), 4000)
    return runs


@pytest.fixture(scope="module")
def runs():
    return wall_runs()


def passivity_margin(loop) -> float:
    """min over k of W(k) + (a lower bound on) the damper's dissipation [J]: >= 0 means the
    device with its damper and the VE generated nothing, measured on the exact trajectory."""
    return float(np.min(loop.W + loop.dissipated()))


def late_motion(loop) -> float:
    """Peak-to-peak position over the last 0.5 s [m]."""
    return float(np.ptp(loop.run.x[-500:]))


@pytest.mark.parametrize("case", ["b x 1.0", "b x 0.5"])
def test_passive_and_settles_with_the_right_or_a_smaller_b(runs, case):
    """The claim at K = 10x the Colgate bound: the port of device + VE is passive (the margin
    is 0 to rounding, measured on a 32-point sub-grid of each sample) and the contact settles:
    under 10 µm of motion in the last 0.5 s (measured: 4.3 µm with the right b, 0 with half)."""
    assert passivity_margin(runs[case]) >= -1e-12
    assert late_motion(runs[case]) < 10e-6


@pytest.mark.parametrize("case", ["none", "b x 2.0"])
def test_the_plain_wall_and_twice_b_are_active_and_keep_bouncing(runs, case):
    """Without the method, or crediting twice the device's damping, the port is active
    (measured margins -0.22 J and -0.13 J) and the handle keeps bouncing off the wall
    (peak-to-peak 2.4 mm and 1.8 mm in the last 0.5 s)."""
    assert passivity_margin(runs[case]) < -0.05
    assert late_motion(runs[case]) > 1e-3


def test_half_b_is_softer(runs):
    """Crediting half the damping is safe but softer: the first impact goes deeper (measured
    2.83 mm against 1.76 mm with the right b; 0.74 mm for the plain, unstable wall)."""
    depth = {case: -float(loop.run.x.min()) for case, loop in runs.items()}
    assert depth["b x 0.5"] > 1.4 * depth["b x 1.0"] > 1.4 * depth["none"]


def test_lossless_hand_keeps_a_bounce_going():
    """Passivity is not settling: with a grasp and an arm that dissipate nothing (b1 = b2 = 0)
    the method returns all the device damper dissipates and the bouncing goes on (measured:
    peak-to-peak 4.5 mm in the last 0.5 s of 4 s), while the port stays passive."""
    lossless = AxisParams(m=1.7, b=8.0, k1=900.0, b1=0.0, M=0.16, k2=110.0, b2=0.0)
    loop = closed_loop(make(), AxisWall(K10), 4000, params=lossless)
    assert passivity_margin(loop) >= -1e-12
    assert late_motion(loop) > 1e-3


# --- what the user feels: the stiffness of the first impact ----------------------------------


def impact_stiffness(loop) -> float:
    """Peak wall force over peak penetration during the first contact [N/m]."""
    x, f = loop.run.x, loop.f
    start = int(np.argmax(x < 0))
    end = start + int(np.argmax(x[start:] >= 0)) if np.any(x[start:] >= 0) else len(x)
    return float(f[start:end].min() / x[start:end].min())


@pytest.mark.parametrize("factor", [2, 10])
@pytest.mark.parametrize("speed", [0.05, 0.5])
def test_from_no_reserve_the_wall_feels_the_colgate_bound(factor, speed):
    """Reaching the wall with no energy in reserve (the held device starting 1 µm above it),
    the bound shapes the force so that f^2 = (4b/T) E with E ~ K_eff δ^2/2: the wall feels
    K_eff = 2b/T = 16 kN/m whatever K (2x, 10x the bound) and the speed (measured within
    0.2%), not K."""
    loop = closed_loop(make(), AxisWall(factor * COLGATE), 400, x0=1e-6, v0=-speed)
    assert impact_stiffness(loop) == pytest.approx(COLGATE, rel=5e-3)


def test_softer_at_speed_after_a_free_approach():
    """The paper's price of the guarantee: after coasting 3 mm to the 160 kN/m wall (device
    alone), the reserve the damper earned on the way is about b v d, while the force the wall
    needs grows like v; so the faster the impact, the softer the wall (measured: 43, 30, 24,
    19 kN/m at 0.05, 0.1, 0.2, 0.5 m/s), always between 2b/T and K."""
    stiffness = [
        impact_stiffness(
            closed_loop(make(), AxisWall(K10), 600, x0=3e-3, v0=-v, push=0.0, params=DEVICE)
        )
        for v in (0.05, 0.1, 0.2, 0.5)
    ]
    assert all(a > 1.15 * b for a, b in itertools.pairwise(stiffness))
    assert COLGATE < min(stiffness) and max(stiffness) < K10


def test_interface():
    """The registry's contract: name, observers by name, settings with RANGES, one run and a
    batch."""
    check_interface(EnergyBounding, BoundingSettings(), INFO)
