"""Closed loops for the method tests: one device axis of the independent reference model
(tests/reference_model.py, exact between samples, no MuJoCo) under a sampled wall written here,
with a stabilizing method between the wall and the motor.

The wall: free space at x > 0, a unilateral spring-damper inside (x < 0) pushing the device
out along +x with ``max(K δ + B δ', 0)``, ``δ = -x``, ``δ' = -Δx/T``. A constant push
``push`` [N] towards the wall stands for the hand (an external source, not part of the port).
Sign convention of the methods (``hapticsim.passivity``): f is the force the device exerts on
the VE, the motor force is ``-f``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from hypothesis import strategies as st

from .reference_model import AxisParams, ReferenceRun, dense_grid, simulate_reference

T = 1e-3  # s
DEVICE = AxisParams(m=1.7, b=8.0)  # the shipped scenario's z axis, without friction
# ... held by the shipped scenario's hand (Fu & Cavusoglu's grasp, hand mass and arm)
HELD = AxisParams(m=1.7, b=8.0, k1=900.0, b1=2.2, M=0.16, k2=110.0, b2=9.3)
COLGATE = 2.0 * DEVICE.b / T  # N/m: b > K T/2, the passivity bound of the plain ZOH wall

# Hand-made sequences: displacements of up to 0.5 mm a sample, zero or at least 0.1 µm; VE
# forces zero or at least 1 µN (|f|^2 of a 1e-180 N force underflows and escapes a bound).
_step = st.one_of(st.just(0.0), st.floats(1e-7, 5e-4), st.floats(-5e-4, -1e-7))
_force = st.one_of(st.just(0.0), st.floats(1e-6, 300.0), st.floats(-300.0, -1e-6))
DISPLACEMENTS = st.tuples(_step, _step, _step)
FORCES = st.tuples(_force, _force, _force)


@dataclass(frozen=True)
class AxisWall:
    """The one-axis wall above, as a VE with the project's ``force(x, dx)`` on 3-vectors.
    Parameters may be floats or (B,) arrays."""

    stiffness: Any
    damping: Any = 0.0
    sample_period: float = T

    def force(self, x: Any, dx: Any) -> tuple:
        """f2 [N]: the force on the VE (minus the force on the device)."""
        depth = -x[0]
        push = self.stiffness * depth - self.damping * dx[0] / self.sample_period
        push = np.where(depth > 0.0, np.maximum(push, 0.0), 0.0)
        if not isinstance(x[0], np.ndarray):
            push = float(push)
        return (-push, 0.0 * x[1], 0.0 * x[2])

    def stored_energy(self, x: Any) -> Any:
        """½ K δ^2 inside, 0 outside [J]."""
        depth = np.maximum(-x[0], 0.0)
        e = 0.5 * self.stiffness * depth * depth
        return e if isinstance(x[0], np.ndarray) else float(e)


class NoMethod:
    """The plain sampled wall: f = f2 (no stabilizer), unsaturated."""

    def step(self, x, dx, f2, force_at):
        return f2, (0.0, 0.0, 0.0)

    def observed(self) -> dict:
        return {}


@dataclass
class Loop:
    """A closed-loop run and what the sampled side computed at each sample (k = 0..n-1)."""

    run: ReferenceRun
    f: np.ndarray  # applied force on the VE, x component [N]
    f2: np.ndarray  # the wall's own force [N]
    f_method: np.ndarray  # the method's part [N]
    observed: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def W(self) -> np.ndarray:
        """Sampled energy into the VE side before t_k, eq. (5) with the applied force [J]."""
        return np.concatenate(([0.0], np.cumsum(self.f[:-1] * np.diff(self.run.x))))

    def dissipated(self, n_per_sample: int = 32) -> np.ndarray:
        """A lower bound on the device damper's dissipation ``int b v^2 dt`` before t_k [J]:
        ``b sum (Δx_sub)^2/h`` on a sub-grid of the exact trajectory (Cauchy-Schwarz), so a
        passivity check with it is conservative."""
        _, xs = dense_grid(self.run, n_per_sample)
        ends = np.concatenate((xs, self.run.x[1:, None]), axis=1)
        per_sample = self.run.params.b * np.sum(np.diff(ends, axis=1) ** 2, axis=1)
        per_sample *= n_per_sample / self.run.T
        return np.concatenate(([0.0], np.cumsum(per_sample)))


def closed_loop(
    method: Any,
    wall: AxisWall,
    n: int,
    x0: float = 3e-3,
    v0: float = -0.2,
    push: float = 8.0,
    params: AxisParams = HELD,
) -> Loop:
    """Run ``method`` (already reset) between ``wall`` and the device for n samples, from
    x0 [m], v0 [m/s], pushed towards the wall with ``push`` [N]: by the hand's arm spring
    (set-point ``x0 - push/k2``, the hand starting with the device) if ``params`` has a hand,
    else by a constant external force."""
    out: dict[str, list] = {"f": [], "f2": [], "f_method": []}
    seen: dict[str, list] = {}
    last = [x0]

    def controller(k: int, x: float) -> float:
        x3 = (x, 0.0, 0.0)
        dx3 = (x - last[0], 0.0, 0.0)
        last[0] = x
        f2 = wall.force(x3, dx3)
        f, f_m = method.step(x3, dx3, f2, wall.force)
        out["f"].append(f[0])
        out["f2"].append(f2[0])
        out["f_method"].append(f_m[0])
        for name, value in method.observed().items():
            seen.setdefault(name, []).append(value)
        return -f[0] - external

    if params.has_hand:
        external = 0.0
        run = simulate_reference(
            params, T, n, controller, x0, v0, y0=x0, w0=v0, s0=x0 - push / params.k2
        )
    else:
        external = push
        run = simulate_reference(params, T, n, controller, x0, v0)
    arrays = {k: np.array(v[: len(run.t)]) for k, v in out.items()}
    return Loop(run, observed={k: np.array(v) for k, v in seen.items()}, **arrays)


def total_variation(f: np.ndarray) -> float:
    """sum |f(k) - f(k-1)| [N]: how much a force chatters."""
    return float(np.sum(np.abs(np.diff(f))))


def check_interface(cls: Any, settings: Any, device: Any, **kwargs: Any) -> None:
    """The contract the method registry relies on (SEAMS.md, "Method registry"): a name, the
    observers by name, a frozen settings section (``hapticsim.settings.section``) whose every
    key has a unit and a doc and whose defaults validate, the constructor, and
    reset/step/observed for one run (floats) and a batch of 2."""
    import dataclasses

    import pydantic

    assert isinstance(cls.name, str) and cls.name
    assert len(cls.observers) == len(set(cls.observers)) > 0
    fields = type(settings).__pydantic_fields__
    assert fields
    for key, info in fields.items():
        assert info.description and info.json_schema_extra["unit"], key
    type(settings)()  # the defaults are inside the declared bounds
    with pytest.raises(pydantic.ValidationError):
        type(settings)(**{next(iter(fields)): -1e300})  # and a bound is enforced
    try:
        settings.__setattr__(next(iter(fields)), None)
    except dataclasses.FrozenInstanceError:
        pass
    else:
        raise AssertionError("settings must be frozen")
    wall = AxisWall(1e5, 10.0)
    method = cls(settings, T, 200.0, device, **kwargs)
    for like in ((0.0, 0.0, 0.0), np.zeros((3, 2))):
        batch = isinstance(like, np.ndarray)
        method.reset(like)
        x = np.full((3, 2), -1e-4) if batch else (-1e-4, 0.0, 0.0)
        for dx in (0.0 * x[0], -1e-4 + 0.0 * x[0]):
            dx3 = (dx, 0.0 * x[0], 0.0 * x[0])
            f, f_method = method.step(x, dx3, wall.force(x, dx3), wall.force)
            seen = method.observed()
            assert tuple(seen) == cls.observers
            for value in (*f, *f_method, *seen.values()):
                if batch:
                    assert isinstance(value, np.ndarray) and value.shape == (2,)
                else:
                    assert isinstance(value, float)
