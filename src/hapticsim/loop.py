"""The closed loop: the continuous-time plant and the sampled haptic computer, meeting once per
sample at the encoders and the motors.

Sample k at ``t_k = k T``: the computer reads the counts, outputs a command, the plant holds it
for ``steps_per_sample`` physics steps (ZOH) up to ``t_{k+1}``.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from tqdm import tqdm

from .computer import HapticComputer
from .encoder import Encoder
from .environment import make_environment
from .passivity import PassivityController, PCSettings
from .plant import Plant
from .results import RunResult
from .scenario import Scenario

_PROGRESS_EVERY = 200  # samples between progress-bar updates (an update costs ~µs)


def make_computer(s: Scenario, variant: str) -> HapticComputer:
    """The sampled side for a scenario and a PO/PC variant."""
    settings = PCSettings(
        variant=variant,
        sample_period=s.sample_period,
        force_limit=s.device.force_limit,
        max_damping=s.passivity.max_damping,
        max_force=s.passivity.max_force,
    )
    return HapticComputer(
        Encoder(s.encoder.resolution),
        make_environment(s.environment, s.sample_period),
        PassivityController(settings),
    )


def simulate(
    s: Scenario, variant: str = "predictive", progress: bool = False, plant: Plant | None = None
) -> RunResult:
    """Run one scenario with one PO/PC variant. A run that diverges stops there, and its
    result holds every sample up to the last good one with ``diverged`` saying when and why.

    ``progress``: show a progress bar (on stderr) if the run takes longer than a second.
    ``plant``: a :class:`Plant` already built for this scenario, to reuse (it is reset).
    """
    if plant is None:
        plant = Plant(s)
    elif plant.scenario != s:
        raise ValueError("the plant was built for another scenario")
    else:
        plant.reset()
    computer = make_computer(s, variant)
    pc = computer.passivity
    K = s.num_samples
    rows: list[tuple] = []
    append = rows.append
    diverged = None
    computer.reset(plant.read_encoders())
    bar = tqdm(
        total=K,
        delay=1.0,
        unit="sample",
        desc=f"{s.name}/{variant}",
        disable=not progress,
        leave=False,
    )
    with bar:
        for k in range(K):
            command, x, f, f_pc = computer.step(plant.read_encoders())
            truth = plant.truth
            append(
                (
                    *truth.x,
                    *x,
                    *f,
                    *f_pc,
                    pc.W_sampled,
                    pc.W_old,
                    pc.W_pred,
                    truth.energy,
                    truth.energy_min,
                )
            )
            if k == K - 1:
                break
            plant.apply(command)
            diverged = plant.advance()
            if diverged is not None:
                break
            if k % _PROGRESS_EVERY == 0:
                bar.update(_PROGRESS_EVERY if k else 1)
    a = np.array(rows, dtype=float).reshape(-1, 17)
    col = lambda i, j=None: np.ascontiguousarray(a[:, i] if j is None else a[:, i:j])  # noqa: E731
    return RunResult(
        scenario=s.name,
        variant=variant,
        t=np.arange(len(a)) * s.sample_period,
        x_true=col(0, 3),
        x_enc=col(3, 6),
        f_ve=col(6, 9),
        f_pc=col(9, 12),
        W_sampled=col(12),
        W_old=col(13),
        W_pred=col(14),
        E_true=col(15),
        E_min_intra=col(16),
        diverged=diverged,
    )


def simulate_variants(
    s: Scenario, variants: Iterable[str], progress: bool = False
) -> dict[str, RunResult]:
    """The same scenario (same hand script, same initial state) once per variant."""
    plant = Plant(s)
    return {v: simulate(s, v, progress, plant) for v in variants}
