"""The closed loop: a continuous-time plant and a sampled computer, meeting once per sample at
the encoders and the motors, for every system (:data:`SYSTEMS`: the haptic device, the flexible
link).

Sample k at ``t_k = k T``: the computer reads the counts, outputs a command, the plant holds it
for ``steps_per_sample`` physics steps (ZOH) up to ``t_{k+1}``. The same loop runs one copy
(:class:`~hapticsim.continuous.plant.Plant`, floats) or a batch
(:class:`~hapticsim.continuous.plant.BatchPlant`, arrays with a batch axis): the computer,
the VE and the observers are the same code; and the flexible link
(:class:`~hapticsim.continuous.flexible_plant.FlexPlant` and
:class:`~hapticsim.sampled.flexible_control.FlexComputer`) behind the same interfaces.

A plant has ``read_encoders()``, ``apply(command)``, ``advance() -> None | reason``,
``reset()``, ``truth`` (a named tuple) and ``columns`` (the recorded name and per-sample shape
of each field of ``truth``); a computer has ``reset(counts)``, ``step(counts) -> (command,
values)`` and ``columns`` (the names and shapes of those values), of which ``observers`` are
the observers.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Callable, Iterable, Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np
from tqdm import tqdm

from .continuous.flexible_plant import FlexPlant
from .continuous.model import build_model, model_card
from .continuous.plant import BatchPlant, Plant, RecordingBatchPlant, RecordingPlant
from .faults import FaultInjector
from .results import FlexResult, Provenance, RunResult, TeleopResult
from .sampled import environments, methods
from .sampled.computer import HapticComputer
from .sampled.encoder import Encoder
from .sampled.environments import make_environment
from .sampled.estimators import make_estimator
from .sampled.flexible_control import CONTROLLERS, flexible_computer
from .sampled.methods import MethodError, PCSettings
from .sampled.methods.device_info import DeviceInfo
from .sampled.stabilizer import PassivityController
from .scenario import Scenario, ScenarioError, flatten, to_dict

_PROGRESS_EVERY = 200  # samples between progress-bar updates (an update costs ~µs)

# Scenario keys that may differ between the copies of one batch: the physical parameters
# compiled into each copy's model, and (batchable()) those the environment types declare (the
# VE's gains: arrays on the sampled side).
BATCHABLE = frozenset(
    {
        "device.damping",
        "device.frictionloss",
        "device.armature",
        "hand.grasp_stiffness",
        "hand.grasp_damping",
        "hand.mass",
        "hand.arm_stiffness",
        "hand.arm_damping",
        "faults.seed",
        # the hand's script: each copy builds its own set-point and initial state
        "hand.press.force",
        "hand.setpoint",
        "hand.excitation.components",
        "initial.position",
        "name",
        "description",
    }
)


def batchable() -> frozenset[str]:
    """:data:`BATCHABLE` and every registered environment type's ``BATCHABLE`` keys."""
    env = {f"environment.{k}" for cls in environments.types().values() for k in cls.BATCHABLE}
    return BATCHABLE | env


def batch_key(s: Scenario) -> tuple:
    """What copies of one batch must share: every scenario value not in :func:`batchable`."""
    flat = flatten(to_dict(s))
    keys = batchable()
    return tuple(sorted((k, repr(v)) for k, v in flat.items() if k not in keys))


def _batched_environment(scenarios: Sequence[Scenario]) -> Any:
    """The environment section with each value that differs between copies as a (B,) array
    (for a vector, (3, B))."""
    first = scenarios[0].environment
    if len(scenarios) == 1:
        return first
    out = {}
    for f in dataclasses.fields(first):
        values = [getattr(s.environment, f.name) for s in scenarios]
        same = all(v == values[0] for v in values)
        out[f.name] = values[0] if same else np.array(values, dtype=float).T
    return SimpleNamespace(**out)


def make_computer(
    s: Scenario | Sequence[Scenario], variant: str, models: Sequence[Any] | None = None
) -> HapticComputer:
    """The sampled side for a scenario (or the copies of a batch) and a registered method.
    ``models``: the copies' compiled models, if already built (a method that asks for the
    device's parameters reads them there; otherwise they are compiled when asked for)."""
    group = [s] if isinstance(s, Scenario) else list(s)
    first = group[0]
    settings = PCSettings(
        variant=variant,
        sample_period=first.sample_period,
        force_limit=first.device.force_limit,
        max_damping=first.passivity.max_damping,
        max_force=first.passivity.max_force,
    )

    @functools.cache
    def device() -> DeviceInfo:
        return _device_info(group, models)

    environment = make_environment(_batched_environment(group), first.sample_period)
    try:
        pc = PassivityController(settings, first.method_settings(variant), device, environment)
    except MethodError as e:  # before anything runs or is written: one line naming the file
        raise ScenarioError(f"{first.source}: {e}") from None
    estimator = make_estimator(first.estimator, first.sample_period)
    return HapticComputer(Encoder(first.encoder.resolution), environment, pc, estimator)


def _device_info(group: Sequence[Scenario], models: Sequence[Any] | None) -> DeviceInfo:
    """The compiled device of each copy, per axis: floats for one run, (B,) arrays per
    component for a batch."""
    if models is None:
        models = [build_model(c) for c in group]
    cards = [model_card(m, c.steps_per_sample).device for m, c in zip(models, group, strict=True)]

    def axes(field: str) -> tuple:
        per = np.array([[getattr(a, field) for a in card] for card in cards])  # (B, 3)
        return tuple(float(v) for v in per[0]) if len(cards) == 1 else tuple(per.T)

    return DeviceInfo(axes("damping"), axes("apparent_mass"), axes("frictionloss"))


def _faults(s: Scenario, copies: Sequence[Scenario] | None = None) -> FaultInjector | None:
    """The faults of a run, or of the ``copies`` of a batch (each with its own noise seed)."""
    if not s.faults.any:
        return None
    seeds = None if copies is None else [c.faults.seed for c in copies]
    return FaultInjector.of(s, seeds)


def _closed_loop(
    plant: Any, computer: Any, K: int, bar: tqdm, faults: FaultInjector | None = None
) -> tuple[dict[str, np.ndarray], int, str | None]:
    """Run K samples; returns (arrays, samples kept, reason the loop stopped early or None).

    Any plant (``read_encoders``, ``apply``, ``advance``, ``truth``, and ``columns`` naming
    the fields of its ``truth``) and any computer (``reset``, ``step`` returning the command
    and the values of its ``columns``). The arrays, one per column of both, are allocated once
    for all K samples with the sample axis first, then each column's shape, then the batch axis
    ((K, 3, B) and (K, B) for a batch of B); each sample is written in place, so a run costs
    its arrays and no more. ``faults`` stand between the two sides: on the readings going in
    and the commands coming out."""
    batch = (plant.size,) if hasattr(plant, "size") else ()
    shapes = {**computer.columns, **plant.columns}
    out = {name: np.empty((K, *shape, *batch)) for name, shape in shapes.items()}
    # One run's values are floats and triples: buffered a sample a tuple and written a chunk
    # at a time (a tenth of the cost of writing each into its array every sample); a batch's
    # are arrays, written in place.
    rows = None if batch else _Rows([out[name] for name in shapes])
    mine = [out[name] for name in computer.columns]
    truth = [out[name] for name in plant.columns]
    computer.reset(plant.read_encoders())
    for k in range(K):
        counts = plant.read_encoders()
        if faults is not None:
            counts = faults.reading(k, counts)
        command, row = computer.step(counts, None if faults is None else faults.held(k))
        if rows is not None:
            rows.add(k, (*row, *plant.truth))
        else:
            for a, v in zip(mine, row, strict=True):
                a[k] = v
            for a, v in zip(truth, plant.truth, strict=True):
                a[k] = v
        if k == K - 1:
            break
        if faults is not None:
            command = faults.command(k, command)
        plant.apply(command)
        stop = plant.advance()
        if stop is not None:
            if rows is not None:
                rows.flush()
            # Keep samples 0..k (the state after this advance is not one of them); copies,
            # so that the unused rest of the arrays is freed.
            return {name: a[: k + 1].copy() for name, a in out.items()}, k + 1, stop
        if k % _PROGRESS_EVERY == 0:
            bar.update(_PROGRESS_EVERY if k else 1)
    if rows is not None:
        rows.flush()
    return out, K, None


class _Rows:
    """A single run's per-sample values, one tuple a sample in the order of ``arrays``, written
    into them every :attr:`CHUNK` samples (and at :meth:`flush`): the same floats as writing
    each value into its row (a (3,) column from its triple, a scalar one from its number)."""

    CHUNK = 512

    def __init__(self, arrays: list[np.ndarray]):
        self.arrays = arrays
        self.rows: list[tuple] = []
        self.k0 = 0

    def add(self, k: int, row: tuple) -> None:
        if not self.rows:
            self.k0 = k
        self.rows.append(row)
        if len(self.rows) == self.CHUNK:
            self.flush()

    def flush(self) -> None:
        n, k0 = len(self.rows), self.k0
        if not n:
            return
        for a, col in zip(self.arrays, zip(*self.rows, strict=True), strict=True):
            shape = a.shape[1:]
            if not shape:
                a[k0 : k0 + n] = np.fromiter(col, float, count=n)
            elif len(shape) == 1:
                flat = itertools.chain.from_iterable(col)
                a[k0 : k0 + n] = np.fromiter(flat, float, count=n * shape[0]).reshape(n, *shape)
            else:
                a[k0 : k0 + n] = np.array(col, dtype=float)
        self.rows = []


def _result(
    s: Scenario,
    variant: str,
    cols: dict[str, np.ndarray],
    n: int,
    computer: Any,
    diverged: str | None,
) -> Any:
    """The system's result of one run from the loop's columns (the computer's observers, if
    any, by name)."""
    t = np.arange(n) * s.sample_period
    if s.system == "flexible_link":
        return FlexResult(
            s.name, variant, t, **cols, diverged=diverged, provenance=Provenance.of(s)
        )
    observers = {name: cols.pop(name) for name in computer.observers}
    result = TeleopResult if s.system == "teleoperation" else RunResult
    return result(
        s.name,
        variant,
        t,
        **cols,
        observers=observers,
        diverged=diverged,
        provenance=Provenance.of(s),
    )


@dataclasses.dataclass(frozen=True)
class System:
    """What the loop needs of a system: a fresh plant for a scenario, the computer for a
    scenario, a variant and the plant, the variants' names, and whether the device's faults
    (:mod:`hapticsim.faults`) apply."""

    plant: Callable[[Scenario], Any]
    computer: Callable[[Scenario, str, Any], Any]
    variants: Callable[[], list[str]]
    faults: bool


def teleop_computer(s: Scenario, variant: str) -> Any:
    """The master's and the slave's computers and the channel, for a registered bilateral
    method (:mod:`hapticsim.sampled.teleop`)."""
    from .sampled import teleop
    from .sampled.teleop.channel import Channel

    found = teleop.methods().get(variant)
    if found is None:
        raise ValueError(
            f"unknown teleoperation method {variant!r} (allowed: {', '.join(teleop.names())})"
        )
    T = s.sample_period
    t = s.teleop
    ctx = teleop.SideContext(
        T,
        s.device.force_limit,
        teleop.Coupling(t.architecture, t.kp, t.kd),
        s.teleop_method_settings(variant),
    )
    enc = Encoder(s.encoder.resolution)
    c = s.teleop.channel
    ages = None
    if c.timing_trace is not None:
        from .link.trace import replay_ages

        ages = replay_ages(
            c.timing_trace, s.source, s.sample_rate, c.timing_trace_start, s.num_samples
        )
    channel = Channel.of(c, T, s.num_samples, ages)
    return teleop.TeleopComputer(found, ctx, channel, enc, enc)


def _teleop_plant(s: Scenario) -> Any:
    from .continuous.teleop_plant import TeleopPlant

    return TeleopPlant(s)


def _teleop_names() -> list[str]:
    from .sampled import teleop

    return teleop.names()


SYSTEMS = {
    "haptic": System(
        Plant, lambda s, v, plant: make_computer(s, v, [plant.model]), methods.names, True
    ),
    "flexible_link": System(
        FlexPlant, lambda s, v, plant: flexible_computer(s, v), lambda: list(CONTROLLERS), False
    ),
    "teleoperation": System(
        _teleop_plant, lambda s, v, plant: teleop_computer(s, v), _teleop_names, False
    ),
}
"""The systems by ``Scenario.system``."""


def _bar(s: Scenario, variant: str, progress: bool, copies: int = 1) -> tqdm:
    desc = f"{s.name}/{variant}" + (f" x{copies}" if copies > 1 else "")
    return tqdm(
        total=s.num_samples, delay=1.0, unit="sample", desc=desc, disable=not progress, leave=False
    )


def simulate(
    s: Scenario, variant: str = "predictive", progress: bool = False, plant: Any = None
) -> Any:
    """Run one scenario with one variant (a registered method; for the flexible link, a
    controller): a :class:`~hapticsim.results.RunResult` (a
    :class:`~hapticsim.results.FlexResult`). A run that diverges stops there, and its result
    holds every sample up to the last good one with ``diverged`` saying when and why.

    ``progress``: show a progress bar (on stderr) if the run takes longer than a second.
    ``plant``: a plant already built for this scenario, to reuse (it is reset).
    """
    system = SYSTEMS[s.system]
    if plant is None:
        plant = system.plant(s)
    elif plant.scenario != s:
        raise ValueError("the plant was built for another scenario")
    else:
        plant.reset()
    computer = system.computer(s, variant, plant)
    faults = _faults(s) if system.faults else None
    with _bar(s, variant, progress) as bar:
        cols, n, diverged = _closed_loop(plant, computer, s.num_samples, bar, faults)
    return _result(s, variant, cols, n, computer, diverged)


def simulate_variants(s: Scenario, variants: Iterable[str], progress: bool = False) -> dict:
    """The same scenario (same plant, same initial state) once per variant."""
    plant = SYSTEMS[s.system].plant(s)
    return {v: simulate(s, v, progress, plant) for v in variants}


def simulate_batch(
    scenarios: Sequence[Scenario],
    variant: str = "predictive",
    nthread: int = 0,
    progress: bool = False,
) -> list[RunResult]:
    """Run copies of a scenario that differ in :func:`batchable` keys
    together, on ``nthread`` threads (0: all cores). Each copy's result is bit-identical to
    what :func:`simulate` gives for it (the same physics, the same VE and observer code on a
    batch axis; tested), and is cut where that copy diverged."""
    if len({batch_key(c) for c in scenarios}) != 1:
        raise ValueError(
            "the copies of a batch may differ only in " + ", ".join(sorted(batchable()))
        )
    s = scenarios[0]
    plant = BatchPlant(scenarios, nthread)
    computer = make_computer(scenarios, variant, plant.models)
    with _bar(s, variant, progress, len(scenarios)) as bar:
        cols, kept, _ = _closed_loop(plant, computer, s.num_samples, bar, _faults(s, scenarios))
    out = []
    for b, sc in enumerate(scenarios):
        n = min(kept, int(plant.good[b]))
        per = {k: v[:n, ..., b] for k, v in cols.items()}
        out.append(_result(sc, variant, per, n, computer, plant.reasons[b]))
    return out


def run_recorded(
    scenarios: Sequence[Scenario],
    variant: str,
    axis: Any,
    first: int,
    nthread: int = 0,
    models: Sequence[Any] | None = None,
) -> tuple[dict[str, np.ndarray], int, Any]:
    """Run copies of a haptic scenario (they may differ as :func:`simulate_batch`'s, and in
    their set-point scripts) with the plant recording the handle's port at every physics step
    from sample ``first`` on (:class:`~hapticsim.continuous.plant.RecordingBatchPlant`: ``q``,
    ``v``, ``force`` along ``axis``). One copy runs on the plain plant
    (:class:`~hapticsim.continuous.plant.RecordingPlant`, the same records bit for bit, without
    ``mujoco.batch``'s per-sample call). ``models``: compiled models to use instead of the
    scenarios'. Returns the loop's columns (batch axis last, also for one copy), the samples
    kept and the plant (``good`` and ``reasons`` per copy)."""
    s = scenarios[0]
    if len(scenarios) == 1:
        one = RecordingPlant(s, axis, first, None if models is None else models[0])
        computer = make_computer(s, variant, one.models)
        with _bar(s, variant, False) as bar:
            cols, kept, stop = _closed_loop(one, computer, s.num_samples, bar, _faults(s))
        one.good, one.reasons = np.array([kept]), [stop]
        return {k: c[..., None] for k, c in cols.items()}, kept, one
    plant = RecordingBatchPlant(scenarios, axis, first, nthread, models)
    computer = make_computer(scenarios, variant, plant.models)
    with _bar(s, variant, False, len(scenarios)) as bar:
        cols, kept, _ = _closed_loop(plant, computer, s.num_samples, bar, _faults(s, scenarios))
    return cols, kept, plant
