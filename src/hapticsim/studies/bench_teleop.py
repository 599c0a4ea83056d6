"""``hapticsim bench-teleop``: every bilateral method over a grid of round trips, packet
losses, remote environments and hands on the shipped remote-wall scenario, judged by the
continuous-time truth (:func:`hapticsim.studies.teleop.metrics`). One run a condition and
method (the runs are deterministic), in parallel processes (``--jobs``) or on a dask scheduler
(``--dask``); resumable: each finished run is appended to ``rows.jsonl`` in the output folder
(bound to its grid by a manifest), and a rerun runs only what is missing.

The hands: the shipped scenario's (``hands`` 0, the quick grid) or the first ``hands`` of
bench-methods' seeded population (:func:`hapticsim.studies.bench_methods.hand_population`:
grasp, hand mass and arm; the teleoperation script's set-point moves instead of its push).
Per run: the least E_hand - E_env (passive by truth above -1 mJ), the drift, the force error,
the peak force and, with the shipped 3 s script, on the wall the stiffness felt between its two
holds (:func:`hapticsim.studies.teleop.felt_stiffness`) and in free space the mass felt over
its set-point moves (:func:`hapticsim.studies.teleop.felt_mass`: the least-squares mass of the
hand's force against the handle's acceleration, with a damper and the friction beside it; the
low-frequency part of what the script's moves excite, checked against wave variables' line in
tests/test_teleop_run.py; the impedance at a frequency is measured apart,
``teleop-transparency``).

``python -m hapticsim.studies.bench_teleop --write NAME`` measures and writes
docs/teleoperation.md's generated tables (:data:`BLOCKS`: the round-trip sweep and the quick
grid; ``teleop-transparency``) with the same grid runner and table;
``--write bench-teleop`` writes the full benchmark's summary (README and
docs/teleoperation.md) and figure from a finished folder (``--from DIR``).
"""

from __future__ import annotations

import itertools
import json
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..loop import simulate
from ..scenario import load_scenario, shipped_scenario
from .teleop import felt_mass, felt_stiffness, metrics


@dataclass(frozen=True)
class Grid:
    """The conditions: round trips [s] (twice the one-way delay; 0 runs at the sampling's own
    2 ms), loss rates (``loss_model`` losses, the channel's), environments (wall or free), the
    run's duration [s], the hands (0: the shipped scenario's; n: bench-methods' first n) and
    ``channel``: further ``teleop.channel`` changes every condition gets (jitter, varying
    delay)."""

    round_trips: tuple[float, ...]
    losses: tuple[float, ...]
    environments: tuple[str, ...]
    duration: float
    hands: int = 0
    loss_model: str = "independent"
    channel: tuple[str, ...] = ()


QUICK = Grid((0.0, 0.1), (0.0, 0.3), ("wall",), 1.5)
FULL = Grid((0.0, 0.01, 0.05, 0.1, 0.2, 0.7), (0.0, 0.1, 0.3), ("wall", "free"), 3.0, hands=6)
CHANNELS = Grid(
    (0.1, 0.2),
    (0.1, 0.3),
    ("wall", "free"),
    3.0,
    hands=6,
    loss_model="bursty",
    channel=("teleop.channel.jitter=0.01", "teleop.channel.delay_variation=0.01"),
)
"""The channel's other impairments, all at once (``--channels``): bursty loss (the Gilbert
model, mean burst 4 packets: the channel's default) at 10 and 30%, jitter uniform on
[0, 10 ms] and a time-varying delay of 10 ms standard deviation (correlation time 0.1 s, the
default) on top of the 100 and 200 ms round trips (values assumed: a loaded wide-area link),
the wall and free space, the full grid's 6 hands."""
COLUMNS = (
    "min_E_net_J",
    "passive",
    "drift_m",
    "force_error_N",
    "peak_force_N",
    "felt_stiffness_N_m",
    "felt_mass_kg",
    "felt_damping_N_s_m",
    "diverged",
)
FELT_HOLDS = (1.8, 3.0)
"""s: the ends of the shipped script's two holds (the felt stiffness between them)."""
FELT_MOVES = (0.1, 3.0)
"""s: the span of the shipped script's set-point moves and holds (the felt mass over it)."""
HAND_FIELDS = ("grasp_stiffness", "grasp_damping", "mass", "arm_stiffness", "arm_damping")


@dataclass(frozen=True)
class Condition:
    """One condition of a grid: its values and the scenario changes that make it."""

    round_trip_s: float
    loss: float
    environment: str
    hand: str
    changes: tuple[str, ...]

    @property
    def key(self) -> tuple:
        return (self.round_trip_s, self.loss, self.environment, self.hand)


def hands(grid: Grid) -> list[tuple[str, tuple[str, ...]]]:
    """(label, scenario changes) of each hand of the grid."""
    if grid.hands == 0:
        return [("shipped", ())]
    from .bench_methods import BenchSpec, hand_population

    out = []
    for i, h in enumerate(hand_population(BenchSpec(hands=grid.hands))):
        out.append((f"hand{i}-{h['grip']}", tuple(f"hand.{k}={h[k]!r}" for k in HAND_FIELDS)))
    return out


def conditions(grid: Grid) -> list[Condition]:
    """Every condition, in a stable order (round trip, loss, environment, hand)."""
    out = []
    for rtt, loss, env in itertools.product(grid.round_trips, grid.losses, grid.environments):
        for label, hand in hands(grid):
            changes = (
                f"duration={grid.duration}",
                f"teleop.channel.delay={rtt / 2}",
                f"teleop.channel.loss={loss}",
                f"teleop.channel.loss_model={grid.loss_model}",
                *grid.channel,
                f"teleop.remote.type={env}",
                *hand,
            )
            out.append(Condition(rtt, loss, env, label, changes))
    return out


def run_one(changes: Sequence[str], method: str) -> dict[str, Any]:
    """One run of the shipped scenario with ``changes``: the :data:`COLUMNS` (a plain function
    of plain data, so that a worker process or a dask worker needs nothing else)."""
    s = load_scenario(shipped_scenario("teleop_wall_100ms"), list(changes))
    r = simulate(s, method)
    m = metrics(r, s)
    stiffness = mass = damping = None
    whole = r.diverged is None and r.t[-1] >= FELT_HOLDS[1] - 1e-9
    if whole and s.teleop.remote.type == "wall":
        stiffness = felt_stiffness(r, *FELT_HOLDS)
    elif whole:
        mass, damping, _ = felt_mass(r, *FELT_MOVES)
    return {
        **{k: m[k] for k in COLUMNS if k in m},
        "felt_stiffness_N_m": stiffness,
        "felt_mass_kg": mass,
        "felt_damping_N_s_m": damping,
    }


ROWS = "rows.jsonl"
"""A results folder's finished runs, one JSON object a line, appended as they finish."""


def _done(out: Path | None) -> dict[tuple, dict]:
    """The finished rows in ``out`` by (condition key, method); a torn last line (a kill while
    appending) is dropped."""
    if out is None or not (out / ROWS).exists():
        return {}
    done = {}
    for line in (out / ROWS).read_text().splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        done[(r["round_trip_s"], r["loss"], r["environment"], r["hand"], r["method"])] = r
    return done


def _drop_torn_line(path: Path) -> None:
    """Cut a torn last line (no newline: a kill while appending) so that appending starts on
    a line of its own."""
    if not path.exists():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)


def run_grid(
    grid: Grid,
    methods: list[str],
    progress: bool = False,
    out: Path | None = None,
    jobs: int = 1,
    client: Any = None,
) -> list[dict[str, Any]]:
    """One row per condition and method: the condition and the :data:`COLUMNS`, in the grid's
    order. ``out``: a folder whose ``rows.jsonl`` holds what is done (only the rest runs; each
    finished run is appended); ``jobs``: worker processes (1: this one, 0: one per core);
    ``client``: a dask client (then ``jobs`` is unused)."""
    conds = conditions(grid)
    done = _done(out)
    todo = [(c, v) for c in conds for v in methods if (*c.key, v) not in done]
    log = None
    if out is not None:
        _drop_torn_line(out / ROWS)
        log = open(out / ROWS, "a")  # closed below

    def finish(c: Condition, v: str, m: dict) -> None:
        row = {"round_trip_s": c.round_trip_s, "loss": c.loss, "environment": c.environment,
               "hand": c.hand, "method": v} | m  # fmt: skip
        done[(*c.key, v)] = row
        if log is not None:
            log.write(json.dumps(row) + "\n")
            log.flush()
            os.fsync(log.fileno())
        if progress:
            print(
                f"  rtt {c.round_trip_s * 1e3:5.0f} ms, loss {c.loss:.0%}, {c.environment}, "
                f"{c.hand}, {v}: min E_net {m['min_E_net_J']:.3g} J ({len(done)}/"
                f"{len(conds) * len(methods)})",
                flush=True,
            )

    try:
        if client is not None:
            from dask.distributed import as_completed

            futures = {client.submit(run_one, c.changes, v, pure=False): (c, v) for c, v in todo}
            for fut in as_completed(futures):
                finish(*futures[fut], fut.result())
        elif (jobs or os.cpu_count() or 1) > 1 and len(todo) > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed

            n = min(jobs or os.cpu_count() or 1, len(todo))
            ctx = multiprocessing.get_context("spawn")  # no forked MuJoCo or thread state
            with ProcessPoolExecutor(n, mp_context=ctx) as pool:
                futures = {pool.submit(run_one, c.changes, v): (c, v) for c, v in todo}
                for fut in as_completed(futures):
                    finish(*futures[fut], fut.result())
        else:
            for c, v in todo:
                finish(c, v, run_one(c.changes, v))
    finally:
        if log is not None:
            log.close()
    return [done[(*c.key, v)] for c in conds for v in methods]


def table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    """Markdown: one line a condition, per method the least E_hand - E_env [J] and whether it
    was passive by truth (or diverged)."""
    head = "| round trip | loss | environment | " + " | ".join(methods) + " |"
    lines = [head, "|" + "---|" * (3 + len(methods))]
    by = {(r["round_trip_s"], r["loss"], r["environment"], r["method"]): r for r in rows}
    for rtt, loss, env in dict.fromkeys(
        (r["round_trip_s"], r["loss"], r["environment"]) for r in rows
    ):
        cells = []
        for v in methods:
            r = by[(rtt, loss, env, v)]
            verdict = "diverged" if r["diverged"] else ("passive" if r["passive"] else "active")
            e = r["min_E_net_J"]
            cells.append(f"{0.0 if abs(e) < 1e-9 else e:.3g} J, {verdict}")  # float dust: 0
        shown = "2 ms (sampling)" if rtt == 0 else f"{rtt * 1e3:g} ms"
        lines.append(f"| {shown} | {loss:.0%} | {env} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _rtt(rtt: float) -> str:
    return "2 ms" if rtt == 0 else f"{rtt * 1e3:g} ms"


def _felt(rows: list[dict[str, Any]], key: str, rtt: float, loss: float) -> float | None:
    """The median of ``key`` over the passive runs at round trip ``rtt`` and ``loss`` (an
    active run's holds are not steady and its moves not a mass: nothing felt to measure)."""
    import statistics

    vals = [r[key] for r in rows if r["round_trip_s"] == rtt and r["loss"] == loss
            and r["passive"] and r.get(key) is not None]  # fmt: skip
    return statistics.median(vals) if vals else None


def summary(rows: list[dict[str, Any]], methods: list[str]) -> str:
    """Markdown, two tables. Passivity: per method and round trip, how many of its conditions
    (losses x environments x hands) were passive by truth, and the worst E_hand - E_env where
    some were not; the worst drift and force error (at the end) of the runs that did not
    diverge. Transparency: per method and round trip, the median stiffness felt on the wall
    and mass and damping felt in free space at the grid's lowest loss (none, in the full
    grid), over the hands whose run was passive."""
    rtts = list(dict.fromkeys(r["round_trip_s"] for r in rows))
    head = ["method", *(_rtt(t) for t in rtts), "worst drift [mm]", "worst force error [N]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v in methods:
        mine = [r for r in rows if r["method"] == v]
        cells = []
        for t in rtts:
            at = [r for r in mine if r["round_trip_s"] == t]
            ok = sum(bool(r["passive"]) for r in at)
            worst = min(r["min_E_net_J"] for r in at)
            cells.append(f"{ok}/{len(at)}" + ("" if ok == len(at) else f", {worst:.3g} J"))
        kept = [r for r in mine if not r["diverged"]]
        cells.append(f"{max(r['drift_m'] for r in kept) * 1e3:.3g}" if kept else "–")
        cells.append(f"{max(r['force_error_N'] for r in kept):.3g}" if kept else "–")
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    low = min(r["loss"] for r in rows)
    at = "no loss" if low == 0 else f"{low:.0%} loss"
    lines += ["", f"Felt, {at}, median of the passive runs (–: none passive): the stiffness "
              "on the wall [N/m] / the mass [kg], damping [N·s/m] in free space:", ""]  # fmt: skip
    lines += ["| method | " + " | ".join(_rtt(t) for t in rtts) + " |",
              "|" + "---|" * (len(rtts) + 1)]  # fmt: skip
    for v in methods:
        mine = [r for r in rows if r["method"] == v]
        cells = []
        for t in rtts:
            k, m = _felt(mine, "felt_stiffness_N_m", t, low), _felt(mine, "felt_mass_kg", t, low)
            b = _felt(mine, "felt_damping_N_s_m", t, low)
            free = "–" if m is None or b is None else f"{m:.3g}, {b:.3g}"
            cells.append(f"{'–' if k is None else f'{k:.4g}'} / {free}")
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(rows: list[dict[str, Any]], methods: list[str], path: Path) -> Path:
    """One panel per method: round trip (x) by loss and environment (y), coloured by the
    fraction of the hands passive by truth, with the count."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..views.figures import _save

    rtts = list(dict.fromkeys(r["round_trip_s"] for r in rows))
    ys = list(dict.fromkeys((r["loss"], r["environment"]) for r in rows))
    cols = min(3, len(methods))
    nrow = -(-len(methods) // cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(3.6 * cols, 0.45 * len(ys) * nrow + 1.4),
                             squeeze=False, sharex=True, sharey=True)  # fmt: skip
    for ax, v in zip(axes.flat, methods, strict=False):
        frac = np.zeros((len(ys), len(rtts)))
        for i, (loss, env) in enumerate(ys):
            for j, t in enumerate(rtts):
                at = [r for r in rows if r["method"] == v and r["round_trip_s"] == t
                      and r["loss"] == loss and r["environment"] == env]  # fmt: skip
                ok = sum(bool(r["passive"]) for r in at)
                frac[i, j] = ok / len(at)
                ax.text(j, i, f"{ok}/{len(at)}", ha="center", va="center", fontsize=7)
        ax.imshow(frac, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        ax.set_title(v, fontsize=9)
        ax.set_xticks(range(len(rtts)), [_rtt(t) for t in rtts], fontsize=7, rotation=45)
        ax.tick_params(labelbottom=True, labelleft=True)  # every panel labelled (shared axes)
        ax.set_yticks(range(len(ys)), [f"{loss:.0%} {env}" for loss, env in ys], fontsize=7)
    for ax in list(axes.flat)[len(methods) :]:
        ax.set_visible(False)
    fig.suptitle("passive by truth (E_hand - E_env >= -1 mJ): hands passive / hands, by round "
                 "trip and loss", fontsize=9)  # fmt: skip
    fig.tight_layout()
    return _save(fig, path)


def run_bench(
    grid: Grid,
    out: Path,
    progress: bool = False,
    jobs: int = 0,
    client: Any = None,
    force: bool = False,
) -> dict[str, Any]:
    """Run (or resume) the grid with every registered method in ``out`` (bound to the grid:
    :func:`hapticsim.studies.bench_methods.bind_folder`; held by a lock), then write
    ``conditions.csv`` (a row a run), ``table.md`` (the summary), ``passivity.png`` and
    ``bench.json`` (the rows, the seconds); returns the report."""
    from ..files import folder_lock
    from ..results import write_json
    from ..sampled import teleop
    from ..scenario import ScenarioError
    from .bench_methods import bind_folder, not_foreign, write_csv

    methods = teleop.names()
    if not force:
        not_foreign(out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        lock = folder_lock(out, "another benchmark is writing into this folder")
        lock.__enter__()
    except OSError as e:
        raise ScenarioError(f"{out}: cannot write into the folder ({e.strerror})") from None
    try:
        if force:
            (out / ROWS).unlink(missing_ok=True)
        bind_folder(out, {"teleop_grid": grid.__dict__, "methods": methods}, force)
        t0, c0 = time.perf_counter(), time.process_time()
        before = len(_done(out))
        rows = run_grid(grid, methods, progress, out, jobs, client)
        info = {"grid": grid.__dict__, "methods": methods, "rows": rows}
        info["seconds"] = time.perf_counter() - t0
        info["cpu_seconds_this_process"] = time.process_time() - c0
        info["runs"] = len(rows) - before
        info["resumed_from"] = before
        info["jobs"] = jobs or os.cpu_count()
        info["load_average"] = os.getloadavg()
        write_csv(out / "conditions.csv", rows, ["round_trip_s", "loss", "environment", "hand",
                                                 "method", *COLUMNS])  # fmt: skip
        text = summary(rows, methods) if grid.hands else table(rows, methods)
        (out / "table.md").write_text(text)
        figure(rows, methods, out / "passivity.png")
        write_json(out / "bench.json", info)
    finally:
        lock.__exit__(None, None, None)
    return info


SHIPPED = Path(__file__).resolve().parents[3] / "docs" / "bench" / "teleop.csv"
FIGURE = Path(__file__).resolve().parents[3] / "docs" / "figures" / "bench_teleop.png"
SHIPPED_CHANNELS = SHIPPED.with_name("teleop_channels.csv")
"""The :data:`CHANNELS` grid's shipped rows (its run's time beside them, ``*_run.json``)."""
SHIPPED_GRIDS = {
    "bench-teleop": (FULL, SHIPPED, ""),
    "bench-teleop-channels": (CHANNELS, SHIPPED_CHANNELS, " --channels"),
}
"""The shipped benchmarks by their block's name: the grid, its rows and the command's flag
(its folder is ``out/bench_teleop<flag>``)."""


def _shipped(grid: Grid) -> tuple[Path, str]:
    """A shipped grid's rows and command flag."""
    return next((csv, flag) for g, csv, flag in SHIPPED_GRIDS.values() if g == grid)


def _run_info(csv: Path) -> Path:
    """Beside shipped rows, their run's time: seconds, worker processes, the load average at
    its end (docs/bench/teleop_run.json for teleop.csv)."""
    return csv.with_name(csv.stem + "_run.json")


def shipped_rows(path: Path = SHIPPED) -> list[dict[str, Any]]:
    """The shipped full benchmark's rows (CSV text back to values)."""
    from .bench_methods import read_csv

    def val(k: str, v: str) -> Any:
        if v == "":
            return None
        if k in ("environment", "hand", "method", "diverged"):
            return v
        if k == "passive":
            return v == "True"
        return float(v)

    return [{k: val(k, v) for k, v in r.items()} for r in read_csv(path)]


def readme_block(path: Path = SHIPPED, grid: Grid = FULL) -> str:
    """The README's and docs/teleoperation.md's ``bench-teleop`` block (or, for
    :data:`CHANNELS`, docs/teleoperation.md's ``bench-teleop-channels``), from the shipped
    rows."""
    from ..sampled import teleop

    rows = shipped_rows(path)
    methods = [m for m in teleop.names() if any(r["method"] == m for r in rows)]
    n = len({(r["loss"], r["environment"], r["hand"]) for r in rows})
    run = json.loads(_run_info(path).read_text())
    load = ", ".join(f"{x:.1f}" for x in run["load_average"])
    flag = _shipped(grid)[1]
    what = flag.strip() or "full"
    losses = ", ".join(f"{x:.0%}" for x in grid.losses)
    extra = f" ({grid.loss_model}; {', '.join(grid.channel)})" if grid.channel else ""
    head = (
        f"`hapticsim bench-teleop{flag}` ({what}: {len(rows)} "
        f"runs of {grid.duration:g} s in {run['jobs']} processes, {run['seconds'] / 60:.1f} min, "
        f"load {load} at the end; docs/bench/{path.name}). Per round trip: conditions passive "
        f"by truth of {n} (losses {losses}{extra} x wall and free space x {grid.hands} hands of "
        "bench-methods' population) and the worst E_hand - E_env where not.\n\n"
    )
    return head + summary(rows, methods)


DELAYS = Grid((0.0, 0.02, 0.05, 0.1, 0.2, 0.7), (0.0,), ("wall",), 3.0)
"""The round-trip sweep of docs/teleoperation.md's ``teleop-delays`` block: the shipped
scenario as it is (3 s, no loss, the wall) at each round trip."""
BLOCKS = {"teleop-delays": DELAYS, "teleop-quick": QUICK}
"""docs/teleoperation.md's generated blocks and the grid each is measured on."""

TRANSPARENCY_CASES = (
    ("wave_filtered", "free", 0.02, 0.5),
    ("wave_filtered", "free", 0.05, 0.5),
    ("wave_filtered", "free", 0.05, 1.0),
    ("wave_filtered", "wall", 0.02, 0.5),
    ("wave_filtered", "wall", 0.05, 0.5),
    ("wave", "free", 0.05, 0.5),
    ("wave", "free", 0.1, 0.5),
    ("wave", "wall", 0.05, 0.5),
)
"""(method, remote end, one-way delay [s], frequency [Hz]) of the ``teleop-transparency``
block."""


def transparency_block() -> str:
    """docs/teleoperation.md's ``teleop-transparency``: the impedance felt in free space and on
    the wall on the whole MuJoCo teleoperator (:func:`~hapticsim.studies.teleop.
    transparency_run`) against wave variables' line ended by the slave
    (:func:`~hapticsim.studies.teleop.wave_line_impedance`), with the devices' apparent masses
    and dampings read from the compiled models and the wall's stated stiffness and damping; the
    issue's low-frequency forms beside it (free: the mass m_m + m_s + b D; wall: the stiffness
    b / D', D' = D plus the filter's 1/ω_c, in series with the wall's)."""
    import math

    from ..sampled.teleop.channel import delay_samples
    from .teleop import DURATION, FIT, run_line_impedance, transparency_run

    t0 = time.perf_counter()
    lines = [
        "| method | remote | one-way delay | f | Z felt [N·s/m] | Z of the line [N·s/m] | "
        "error | felt | the line's | low-frequency form | least E_hand - E_env |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for variant, remote, delay, f in TRANSPARENCY_CASES:
        s, r, Z, master, slave = transparency_run(delay, f, variant, remote)
        T = s.sample_period
        w = s.teleop_method_settings(variant)
        b, D, om = w.impedance, int(delay_samples(delay, T)) * T, 2 * math.pi * f
        wall = s.teleop.remote
        line = run_line_impedance(s, variant, f, master, slave)
        if remote == "free":
            felt, of_line = f"{Z.imag / om:.3f} kg", f"{line.imag / om:.3f} kg"
            low = f"{master[0] + slave[0] + b * D:.2f} kg"
        else:
            lag = T / w.filter_bandwidth if w.filter_bandwidth else 0.0  # 1/ω_c [s]
            felt, of_line = f"{-om * Z.imag:.1f} N/m", f"{-om * line.imag:.1f} N/m"
            low = f"{1.0 / ((D + lag) / b + 1.0 / wall.stiffness):.1f} N/m"
        e = float((r.E_hand - r.E_env).min())
        lines.append(
            f"| {variant} | {remote} | {delay * 1e3:g} ms | {f:g} Hz | {Z.real:.2f} "
            f"{Z.imag:+.2f}j | {line.real:.2f} {line.imag:+.2f}j | "
            f"{abs(Z - line) / abs(line):.2%} | {felt} | {of_line} | {low} | {e:.3g} J |"
        )
    took = time.perf_counter() - t0
    head = (
        "`python -m hapticsim.studies.bench_teleop --write teleop-transparency` "
        f"({len(TRANSPARENCY_CASES)} runs of {DURATION:g} s: {took:.0f} s on this machine). "
        f"Z = F_hand / v_m at f, fitted from {FIT:g} s to the end; the line's Z from the "
        "devices' apparent mass and damping as compiled (z axis), the wall's stated stiffness "
        "and damping, the wave impedance b and the filter of the method's settings; felt: the "
        "mass Im Z / ω in free space, the stiffness -ω Im Z on the wall.\n\n"
    )
    return head + "\n".join(lines) + "\n"


def block(name: str, progress: bool = False) -> str:
    """A block's table, measured now on its grid with every registered method, and the
    command and the time it took."""
    from ..sampled import teleop

    grid = BLOCKS[name]
    methods = teleop.names()
    t0 = time.perf_counter()
    jobs = os.cpu_count() or 1
    rows = run_grid(grid, methods, progress, jobs=jobs)
    took = time.perf_counter() - t0
    head = (
        f"`python -m hapticsim.studies.bench_teleop --write {name}` ({len(rows)} runs of "
        f"{grid.duration:g} s in {jobs} processes: {took:.0f} s on this machine). Each cell: "
        "the least E_hand - E_env over the run (below zero the teleoperator generated that "
        "much; passive by truth above -1 mJ), and the verdict.\n\n"
    )
    return head + table(rows, methods)


def main(argv: list[str] | None = None) -> int:
    import argparse

    from .readme import DOCS, replace_block

    ap = argparse.ArgumentParser(description="Write docs/teleoperation.md's measured tables.")
    ap.add_argument(
        "--write",
        choices=sorted([*BLOCKS, "teleop-transparency", *SHIPPED_GRIDS]),
        action="append",
        required=True,
    )
    ap.add_argument(
        "--from",
        dest="source",
        default=None,
        help="bench-teleop[-channels]: the finished benchmark's folder (default "
        "out/bench_teleop or out/bench_teleop_channels)",
    )
    ap.add_argument("--progress", action="store_true")
    a = ap.parse_args(argv)
    for name in a.write:
        if name in SHIPPED_GRIDS:
            grid, csv, flag = SHIPPED_GRIDS[name]
            ship(Path(a.source or f"out/bench_teleop{flag.replace(' --', '_')}"), grid)
            if replace_block(name, readme_block(csv, grid)):  # every file holding the block
                print(f"rewrote block {name}")
            continue
        text = transparency_block() if name == "teleop-transparency" else block(name, a.progress)
        if replace_block(name, text, DOCS / "teleoperation.md"):
            print(f"rewrote block {name} (docs/teleoperation.md)")
    return 0


def ship(folder: Path, grid: Grid = FULL) -> None:
    """Copy a finished benchmark's rows to docs/ (the full grid's, or :data:`CHANNELS`') and,
    for the full grid, draw its figure from them (refused in one line unless ``folder`` holds
    that grid's report, not resumed)."""
    import shutil

    from ..scenario import ScenarioError

    try:
        info = json.loads((folder / "bench.json").read_text())
    except (OSError, ValueError):
        raise ScenarioError(f"{folder}: no finished bench-teleop report (bench.json)") from None
    csv, flag = _shipped(grid)
    if info.get("grid") != json.loads(json.dumps(grid.__dict__)):
        raise ScenarioError(f"{folder}: not that grid's report (run hapticsim bench-teleop{flag})")
    if info.get("resumed_from"):
        raise ScenarioError(f"{folder}: a resumed run (its time is not the benchmark's): rerun it")
    from ..sampled import teleop

    shutil.copyfile(folder / "conditions.csv", csv)
    if grid == FULL:
        figure(shipped_rows(), teleop.names(), FIGURE)  # drawn from the shipped rows
    keep = {k: info[k] for k in ("seconds", "jobs", "load_average")}
    _run_info(csv).write_text(json.dumps(keep, indent=1) + "\n")
    print(
        f"copied {folder}/conditions.csv to {csv}"
        + (f"; drew {FIGURE} from it" if grid == FULL else "")
    )


if __name__ == "__main__":
    import sys

    sys.exit(main())
