"""Command line: ``hapticsim run``, ``compare``, ``view``, ``validate``, ``reproduce``,
``sweep``, ``keys``, ``serve``, ``control``, ``profile`` (:data:`DESCRIPTION`).

Bad input (a scenario file, a ``--set``, a variant name, an output folder) prints one line
``hapticsim: error: ...`` naming the file, the key and the allowed range, and exits with 2;
nothing is written.

Exit codes: 0 done; 2 bad input, an output that cannot be written or a result folder that
cannot be trusted (one line); 3 a run diverged (one line each saying when and why; its
outputs hold the samples computed before); 130 interrupted (SIGINT), 143 terminated (SIGTERM),
with the outputs as they were before the command.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from .link.protocol import LinkError
from .loop import SYSTEMS, simulate_variants
from .results import Provenance, ResultError, RunResult, atomic_folder, summarize, write_json
from .sampled import methods
from .scenario import Scenario, ScenarioError, load_scenario, to_dict

DESCRIPTION = (
    "Simulate a haptic device touching a sampled virtual environment, with the time-domain "
    "passivity observers and controllers of Ryu, Kim & Hannaford (2004). Bad input gets one "
    "line naming the file, the key and the allowed range, and exit code 2; nothing is written."
)
EXIT_DIVERGED = 3
EPILOG = """\
`hapticsim COMMAND --help` shows a command's options; `hapticsim keys` every scenario key.

exit codes:
  0    done
  1    serve/control: the other end never came (no computer or device within --wait);
       the output's reader went away (e.g. `| head`); or an unexpected error (a bug)
  2    bad input, an output that cannot be written, a result folder that cannot be
       trusted (one line; nothing written)
  3    a run diverged (one line saying when and why; the samples before are kept)
  130  interrupted (SIGINT): the outputs as they were before the command
  143  terminated (SIGTERM): the outputs as they were before the command"""


class UsageError(Exception):
    """Bad command-line input: reported in one line, exit code 2."""


def _version() -> str:
    """hapticsim's version and those of the two packages its results depend on."""
    from importlib.metadata import PackageNotFoundError, version

    def v(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    return f"hapticsim {v('hapticsim')} (MuJoCo {v('mujoco')}, rerun-sdk {v('rerun-sdk')})"


def _allowed(s: Scenario) -> list[str]:
    """The variant names of a scenario's system: the registered methods, or the flexible
    link's controllers."""
    return SYSTEMS[s.system].variants()


def _variants(text: str | None, s: Scenario, default: str | None = None) -> list[str]:
    allowed = _allowed(s)
    if text is None:
        text = default if default is not None and s.system == "haptic" else ",".join(allowed)
    if text.strip() == "all":
        text = ",".join(allowed)
    names = [v.strip() for v in text.split(",") if v.strip()]
    bad = [v for v in names if v not in allowed]
    if bad or not names:
        what = {"flexible_link": "controller", "teleoperation": "method"}.get(s.system, "variant")
        raise UsageError(
            f"--po: unknown {what} {', '.join(bad) or text!r} "
            f"(allowed for system {s.system}: {', '.join(allowed)})"
        )
    return names


def _seed_variants() -> list[str]:
    """The seed paper's four PO/PC variants (none, old, sampled, predictive): compare's default,
    the picture the README shows; ``--po all`` adds the field's other methods."""
    return [n for n, c in methods.methods().items() if c.__module__.endswith(".seed")]


def _simulate(s: Scenario, variants: Sequence[str], progress: bool) -> dict:
    return simulate_variants(s, variants, progress=progress)


def _summarize(r, s: Scenario) -> dict:
    if s.system == "teleoperation":
        from .studies.teleop import metrics

        return metrics(r, s)
    if s.system == "flexible_link":
        from .studies.flexible import metrics

        return metrics(r, s)
    return summarize(r, s)


def _record(s: Scenario, runs: dict, path: Path) -> None:
    from .views.viewer import write_flexible_recording, write_recording

    if s.system == "teleoperation":
        from .views.viewer import write_teleop_recording

        write_teleop_recording(s, runs, path)
    elif s.system == "flexible_link":
        write_flexible_recording(s, runs, path)
    else:
        write_recording(s, runs, path)


def _check_model(s: Scenario) -> None:
    """Compile the scenario's MJCF (a bad model is one line) before any output exists."""
    from .continuous.factory import compile_model

    compile_model(s)


def _writable_dir(path: Path, flag: str = "--out") -> Path:
    """Check that ``path`` is a folder that can be written, or can be created (its nearest
    existing ancestor is a writable folder), or fail with a one-line reason naming the
    option. Nothing is created: the writers create the folder with their outputs, so that an
    early error leaves no empty folder behind."""
    existing = path
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        if existing == path:
            raise UsageError(f"{flag} {path}: not a folder")
        raise UsageError(f"{flag} {path}: cannot create the folder ({existing} is not a folder)")
    probe = existing / f".hapticsim-write-test.{os.getpid()}"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        what = "not writable" if existing == path else f"cannot create the folder in {existing}"
        raise UsageError(f"{flag} {path}: {what} ({e.strerror})") from None
    return path


def _rrd_path(text: str) -> Path:
    """A writable .rrd path (its folder is created), or a one-line error."""
    p = Path(text)
    if p.is_dir():
        raise UsageError(f"--rrd {text}: is a folder")
    if p.suffix != ".rrd":
        raise UsageError(f"--rrd {text}: the file name must end in .rrd")
    _writable_dir(p.parent, "--rrd")
    return p


def _inside(out: Path, name: str) -> Path:
    """``out/<name>``, refused unless it is a folder directly inside ``out`` (not ``out``
    itself, not a path out of it), whatever the name says."""
    folder = out / name
    parent = os.path.dirname(os.path.normpath(os.path.abspath(folder)))
    if name in ("", ".", "..") or Path(name).name != name or parent != os.path.abspath(out):
        raise UsageError(f"--out {out}: the scenario name {name!r} is not a folder name in it")
    return folder


def _run_folder(out: Path, name: str, force: bool = False) -> Path:
    """The folder a run replaces: inside ``--out``, and if it exists, holding only what
    hapticsim wrote there (its manifest's files, unchanged: :func:`~hapticsim.files.
    check_replaceable`) unless ``force``."""
    from .files import FileSafetyError, check_replaceable

    folder = _inside(_writable_dir(out), name)
    if os.path.lexists(folder) and (folder.is_symlink() or not folder.is_dir()):
        raise UsageError(f"--out {out}: {folder} exists and is not a folder")
    if not force:
        try:
            check_replaceable(folder)
        except FileSafetyError as e:
            raise UsageError(
                f"--out {out}: {e}, and a run replaces the folder: move it, choose another "
                "--out, or --force"
            ) from None
    return folder


def _diverged_line(s: Scenario, v: str, r) -> str:
    """The one line saying that a run diverged, when and why, and what it kept."""
    n = len(r.t)
    kept = f"{n} sample{'s' if n != 1 else ''}" + (f" (to t = {r.t[-1]:.4f} s)" if n else "")
    return f"hapticsim: {s.name}/{v} diverged: {r.diverged}; kept {kept}"


def run_scenario(
    s: Scenario,
    variants: Sequence[str],
    out: Path,
    progress: bool = True,
    overrides: Sequence[str] = (),
    keep_runs: bool = True,
    force: bool = False,
) -> tuple[dict, dict]:
    """Run each variant and write ``out/<name>/``: ``<variant>.npz`` and ``summary.json``
    with the runs' :class:`~hapticsim.results.Provenance`. Everything goes into a fresh
    hidden folder that then replaces the old one whole, so the folder holds one
    configuration, and a failed or interrupted run leaves the old one as it was.

    Returns the summary and the runs; with ``keep_runs=False`` no run is kept (each is
    freed once written: a long run of several variants costs one run's memory). ``force``:
    replace a folder holding files hapticsim did not write."""
    folder = _run_folder(out, s.name, force)
    prov = Provenance.of(s, overrides)
    summary = {
        "scenario": s.name,
        "source": s.source,
        "config": to_dict(s),
        "provenance": {k: v for k, v in prov.to_dict().items() if k != "scenario"},
        "variants": {},
    }
    runs = {}
    try:
        with atomic_folder(folder) as tmp:
            for v in variants:
                r = dataclasses.replace(_simulate(s, [v], progress)[v], provenance=prov)
                r.save(tmp / f"{v}.npz")
                summary["variants"][v] = _summarize(r, s)
                if r.diverged:
                    print(_diverged_line(s, v, r), file=sys.stderr)
                if keep_runs:
                    runs[v] = r
                del r
            write_json(tmp / "summary.json", summary)
    except OSError as e:
        raise UsageError(f"--out {out}: cannot write {folder} ({e.strerror or e})") from None
    return summary, runs


@contextlib.contextmanager
def _mujoco_warnings() -> Iterator[None]:
    """MuJoCo's warnings one line each on stderr (not in a MUJOCO_LOG.TXT); those of a bad
    state are left out: the run's divergence line says it, with its time."""
    import mujoco

    def warn(message: str) -> None:
        if "simulation is unstable" not in message:
            print(f"hapticsim: MuJoCo: {' '.join(message.split())}", file=sys.stderr)

    mujoco.set_mju_user_warning(warn)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(None)


def _write_recording(s: Scenario, runs: dict, rrd: Path) -> None:
    try:
        _record(s, runs, rrd)
    except OSError as e:  # a full disk (ENOSPC): the hidden temporary is removed
        raise UsageError(f"--rrd {rrd}: cannot write ({e.strerror or e})") from None


def _check_memory(s: Scenario, copies: int) -> float:
    """A command's runs estimated before they start (one line above the limit)."""
    from .studies.sweep import check_run_memory

    return check_run_memory(s, copies)


def _print_summary(summary: dict, s: Scenario | None = None) -> None:
    if s is not None and s.system == "teleoperation":
        cols: tuple = ("min_E_net_J", "passive", "drift_m", "force_error_N", "peak_force_N")
    elif s is not None and s.system == "flexible_link":
        cols = (
            "tip_rms_error_rad",
            "overshoot_percent",
            "settling_time_s",
            "min_W_J",
            "unstable",
        )
    else:
        cols = (
            "bounces",
            "continuous_contact_from_s",
            "min_W_sampled_J",
            "min_E_true_J",
            "peak_force_N",
        )
    names = list(summary["variants"])
    first = max(len("variant"), *(len(v) for v in names)) + 2  # the longest name sets the column
    print(f"{'variant':<{first}}" + "".join(f"{c:>27}" for c in cols))
    for v, row in summary["variants"].items():
        cells = []
        for c in cols:
            val = row.get(c)
            cells.append(f"{val:>27.6g}" if isinstance(val, float) else f"{val!s:>27}")
        print(f"{v:<{first}}" + "".join(cells))


def _cmd_run(a: argparse.Namespace) -> int:
    s = load_scenario(a.scenario, a.set)
    variants = _variants(a.po, s, default="predictive")
    _check_model(s)
    _no_empty(a, "rrd")
    _no_empty(a, "out")
    rrd = _rrd_path(a.rrd) if a.rrd else None
    _check_memory(s, len(variants) if rrd is not None else 1)
    with _mujoco_warnings():
        summary, runs = run_scenario(
            s,
            variants,
            Path(a.out),
            not a.quiet,
            overrides=a.set,
            keep_runs=rrd is not None,
            force=a.force,
        )
    if rrd is not None:
        _write_recording(s, runs, rrd)
    if not a.quiet:
        _print_summary(summary, s)
        print(f"wrote {Path(a.out) / s.name}/" + (f" and {rrd}" if rrd else ""))
    return EXIT_DIVERGED if any(row["diverged"] for row in summary["variants"].values()) else 0


def _cmd_profile(a: argparse.Namespace) -> int:
    import numpy as np

    from .studies.profile import (
        check_study,
        load_study,
        profile_arrays,
        rendered_impedance,
        study_summary,
    )
    from .views.figures import profile_figure

    study = load_study(a.scenario, a.set)
    s = study.scenario
    check_study(study)
    variants = _variants(a.po, s, default=",".join(study.variants))
    _check_model(s)
    _no_empty(a, "rrd")
    _no_empty(a, "out")
    rrd = _rrd_path(a.rrd) if a.rrd else None
    out = Path(a.out)
    folder = _run_folder(out, study.name)
    prov = Provenance.of(s, [o for o in a.set if not o.startswith("profile.")])
    profiles = {}
    with _mujoco_warnings():
        for v in variants:
            if not a.quiet:
                print(f"profiling {study.name}/{v} ...", file=sys.stderr)
            profiles[v] = rendered_impedance(s, v, study.spec)
    summary = study_summary(
        study, profiles, {k: v for k, v in prov.to_dict().items() if k != "scenario"}
    )
    try:
        with atomic_folder(folder) as tmp:
            np.savez(tmp / "profile.npz", **profile_arrays(profiles))
            profile_figure(
                profiles, f"{study.name}: rendered impedance at the handle", tmp / "profile.png"
            )
            write_json(tmp / "summary.json", summary)
    except OSError as e:
        raise UsageError(f"--out {out}: cannot write {folder} ({e.strerror or e})") from None
    if rrd is not None:
        from .views.viewer import write_profile_recording

        try:
            write_profile_recording(study.name, profiles, rrd)
        except OSError as e:
            raise UsageError(f"--rrd {rrd}: cannot write ({e.strerror or e})") from None
    lost = [v for v, p in profiles.items() if not p.contact_kept or p.diverged]
    for v in lost:
        p = profiles[v]
        why = p.diverged or f"the handle left the surface (lowest penetration {p.min_depth:.3g} m)"
        print(f"hapticsim: {study.name}/{v}: contact lost: {why}; not a profile", file=sys.stderr)
    if not a.quiet:
        print(
            f"{'variant':<18}{'K_r [N/m]':>14}{'B_r [N s/m]':>14}{'M_r [kg]':>10}"
            f"{'contact':>9}{'s/profile':>11}"
        )
        for v, p in profiles.items():
            print(
                f"{v:<18}{p.K_r:>14.6g}{p.B_r:>14.4g}{p.M_r:>10.4g}"
                f"{'kept' if p.contact_kept else 'LOST':>9}{p.seconds:>11.1f}"
            )
        print(f"wrote {folder}/" + (f" and {rrd}" if rrd else ""))
    return EXIT_DIVERGED if lost else 0


def _cmd_compare(a: argparse.Namespace) -> int:
    from .views.viewer import ViewerError, spawn_viewer

    s = load_scenario(a.scenario, a.set)
    variants = _variants(a.po, s, default=",".join(_seed_variants()))
    _check_model(s)
    _no_empty(a, "rrd")
    # Beside the run folders, not inside one: a run folder holds one configuration only.
    rrd = _rrd_path(
        a.rrd or str(Path("out") / "compare" / f"{_inside(Path('out'), s.name).name}.rrd")
    )
    _check_memory(s, len(variants))
    with _mujoco_warnings():
        runs = _simulate(s, variants, progress=not a.quiet)
    _write_recording(s, runs, rrd)
    diverged = [_diverged_line(s, v, r) for v, r in runs.items() if r.diverged]
    for line in diverged:
        print(line, file=sys.stderr)
    if not a.quiet:
        _print_summary({"variants": {v: _summarize(r, s) for v, r in runs.items()}}, s)
        print(f"wrote {rrd} (open it with: hapticsim view {rrd})")
    if a.spawn:
        try:
            spawn_viewer(rrd)
        except ViewerError as e:
            raise UsageError(f"--spawn: {e}") from None
    return EXIT_DIVERGED if diverged else 0


def _cmd_view(a: argparse.Namespace) -> int:
    from .views.viewer import ViewerError, spawn_viewer

    p = Path(a.recording)
    if p.suffix != ".rrd":
        raise UsageError(f"{a.recording}: not a rerun recording (the name must end in .rrd)")
    if not p.is_file():
        raise UsageError(f"{a.recording}: no such file")
    try:
        viewer = spawn_viewer(p)
    except ViewerError as e:
        raise UsageError(str(e)) from None
    rc = viewer.wait()
    if rc != 0:
        print(f"hapticsim: the viewer exited with code {rc}", file=sys.stderr)
        return 1
    return 0


def _cmd_plot(a: argparse.Namespace) -> int:
    """A figure of a run folder (every variant) or of one npz file."""
    import json as _json

    from .results import load_run_folder
    from .scenario import scenario_from_dict
    from .views.figures import PLOT_SOFTWARE, runs_figure

    p = Path(a.run)
    if p.is_dir():
        _, runs = load_run_folder(p)
        default = p.parent / f"{p.name}.png"
    elif p.suffix == ".npz" and p.is_file():
        r = RunResult.load(p)
        runs = {r.variant: r}
        # Beside its folder, not inside: a run folder holds only what the run wrote.
        default = p.parent.parent / f"{p.parent.name}_{p.stem}.png"
    else:
        raise UsageError(f"{a.run}: not a run folder or an .npz file written by hapticsim run")
    first = next(iter(runs.values()), None)
    if first is None or not isinstance(first, RunResult) or not hasattr(first, "f_ve"):
        raise UsageError(f"{a.run}: plot draws haptic runs (a flexible-link run has no wall)")
    s = scenario_from_dict(_json.loads(first.provenance.scenario), first.provenance.source)
    out = Path(a.out) if a.out else default
    if out.suffix != ".png":
        raise UsageError(f"--out {out}: the figure's name must end in .png")
    if out.exists() and not a.out:
        # The default name may be a user's file: replace only a figure this command wrote.
        try:
            from PIL import Image

            with Image.open(out) as im:
                ours = im.info.get("Software") == PLOT_SOFTWARE
        except Exception:
            ours = False
        if not ours:
            raise UsageError(f"{out}: exists and was not written by hapticsim plot (give --out)")
    try:
        runs_figure(runs, s, out)
    except OSError as e:
        raise UsageError(f"{out}: cannot write ({e.strerror or e})") from None
    if not a.quiet:
        print(f"wrote {out}")
    return 0


def _is_sweep(path: str) -> bool:
    """A sweep file names a base scenario and grid axes; a scenario has neither key."""
    from .scenario import read_yaml_file

    raw = read_yaml_file(path)
    profile = isinstance(raw, dict) and "profile" in raw and "axes" not in raw
    return isinstance(raw, dict) and ("base" in raw or "axes" in raw) and not profile


def _cmd_validate(a: argparse.Namespace) -> int:
    from .scenario import read_yaml_file
    from .studies.profile import check_study, is_profile_file, load_study

    if is_profile_file(read_yaml_file(a.scenario)):
        study = load_study(a.scenario, a.set)
        check_study(study)
        _check_model(study.scenario)
        f = study.spec.frequencies()
        print(
            f"{a.scenario}: ok (profile {study.name}: {len(f)} components {f[0]:g}-{f[-1]:g} Hz "
            f"x {len(study.variants)} variants, base {study.scenario.name})"
        )
        return 0
    if _is_sweep(a.scenario):
        from .studies.sweep import load_sweep

        if a.set:
            raise UsageError(f"--set: not supported for a sweep file ({a.scenario}); use its set:")
        sweep = load_sweep(a.scenario)
        _check_model(sweep.base)
        spec = sweep.spec
        print(
            f"{a.scenario}: ok (sweep {spec.name}: {len(sweep.points)} points x "
            f"{len(spec.variants)} variants, base {spec.base}, {spec.duration:g} s each)"
        )
        return 0
    s = load_scenario(a.scenario, a.set)
    _check_model(s)  # the MJCF must also load and compile
    memory = _check_memory(s, 1)
    print(
        f"{a.scenario}: ok ({s.name}: {s.num_samples} samples at {s.sample_rate:g} Hz, "
        f"{s.steps_per_sample} physics steps each; estimated memory {memory / 1e6:.3g} MB "
        "per variant held)"
    )
    return 0


def _cmd_reproduce(a: argparse.Namespace) -> int:
    from .scenario import shipped_scenario
    from .studies.reproduce import RunsDiverged, claims_table, reproduce

    if a.which == "flexible":
        from .studies.flexible import reproduce_flexible

        for name in ("flexible_step", "flexible_tracking"):
            _check_model(load_scenario(shipped_scenario(name), a.set))
        out = _writable_dir(Path(a.out if a.out else "out/reproduce_flexible"))
        with _mujoco_warnings(), _staged(out) as tmp:
            claims, _ = _reproducing(lambda: reproduce_flexible(tmp, a.set))
        if a.quiet:
            return 0
        print(claims_table(claims))
        held = sum(c.holds for c in claims)
        print(
            f"{held}/{len(claims)} claims hold; wrote {out}/ (flexible_step.png, "
            "flexible_tracking.png, claims.json, runs/)"
        )
        return 0
    s = load_scenario(shipped_scenario("excalibur_wall_120k"), a.set)
    _check_model(s)
    out = _writable_dir(Path(a.out if a.out else "out/reproduce"))
    try:
        with _mujoco_warnings(), _staged(out) as tmp:
            rep = _reproducing(lambda: reproduce(tmp, s))
    except RunsDiverged as e:
        for v, r in e.runs.items():
            print(_diverged_line(e.scenario, v, r), file=sys.stderr)
        return EXIT_DIVERGED
    if a.quiet:
        return 0
    print(claims_table(rep.claims))
    held = sum(c.holds for c in rep.claims)
    print(
        f"{held}/{len(rep.claims)} claims hold; wrote {out}/ (fig5-8.png, section4.png, "
        "resolution.png, claims.json, runs/)"
    )
    return 0


def _reproducing(work: Callable[[], Any]) -> Any:
    """A reproduction whose overrides make its analysis fail (a run the figures cannot
    show, ...) is one line, not a traceback."""
    from .studies.reproduce import RunsDiverged

    try:
        return work()
    except (RunsDiverged, OSError):
        raise
    except (ArithmeticError, LookupError, ValueError, TypeError) as e:
        if isinstance(e, ScenarioError | ResultError):
            raise
        reason = _short(" ".join(str(e).split()) or type(e).__name__)
        raise UsageError(
            f"reproduce: the analysis failed for these --set overrides ({type(e).__name__}: "
            f"{reason}); nothing written"
        ) from None


def _short(text: str, n: int = 120) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


@contextlib.contextmanager
def _staged(out: Path) -> Iterator[Path]:
    """A hidden folder beside ``out`` to write into; on success its files are moved into
    ``out`` (created if needed; a file of the same name replaced), with SIGINT/SIGTERM
    deferred; on failure it is removed and ``out`` is as it was (nothing partial)."""
    import shutil
    import tempfile

    from .files import clean_stale, temp_prefix
    from .results import deferred_signals, make_parents, remove_created

    created = make_parents(out.parent)
    clean_stale(out.parent, out.name)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=temp_prefix(out.name), suffix=".tmp"))
    try:
        yield tmp
        with deferred_signals():
            for src in sorted(tmp.rglob("*")):
                dst = out / src.relative_to(tmp)
                if src.is_dir():
                    dst.mkdir(parents=True, exist_ok=True)
                else:
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dst)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        remove_created(created)
        raise
    shutil.rmtree(tmp, ignore_errors=True)


def _cmd_sweep(a: argparse.Namespace) -> int:
    from .studies.sweep import sweep_command

    _check_workers(a.workers)
    from .studies.sweep import load_sweep

    sweep = load_sweep(a.sweep, a.set)  # a bad sweep file leaves no folder behind
    _no_empty(a, "out")
    with _dask_first(a.dask) as client, _mujoco_warnings():
        if a.out:
            _writable_dir(Path(a.out))
        folder, info = sweep_command(
            a.sweep,
            a.out,
            a.workers,
            client,
            not a.quiet,
            overrides=a.set,
            force=a.force,
            sweep=sweep,
        )
    if a.quiet:
        return 0
    for v, row in info["summary"].items():
        print(
            f"{v:<11} passive {row['passive_fraction']:6.1%}  passive with device "
            f"{row['passive_device_fraction']:6.1%}  stable {row['stable_fraction']:6.1%}  "
            f"diverged {row['diverged_fraction']:6.1%}  ({row['points']} points)"
        )
    took = info["seconds"]
    files = ", ".join(sorted(p.name for p in folder.iterdir() if not p.name.startswith(".")))
    print(f"wrote {folder}/ ({files}) in {took:.1f} s")
    return 0


def _no_empty(a: argparse.Namespace, option: str) -> None:
    """An option given as an empty string is an error, not its default."""
    if getattr(a, option, None) == "":
        raise UsageError(f"--{option}: an empty path (leave the option out for its default)")


@contextlib.contextmanager
def _dask_first(address: str | None) -> Iterator[Any]:
    """A --dask scheduler reached (with one of its workers) before any folder is created; the
    one client the command's sweeps use, closed at the end (None without --dask)."""
    if address is None:
        yield None
        return
    from .studies.sweep.run import _connect

    client = _connect(address)
    try:
        yield client
    finally:
        client.close()


def _check_workers(n: int) -> None:
    from .studies.sweep import check_workers

    check_workers(n)


def _cmd_bench_methods(a: argparse.Namespace) -> int:
    from .studies.bench_methods import FULL, QUICK, run_bench

    _check_workers(a.workers)
    spec = QUICK if a.quick else FULL
    _no_empty(a, "out")
    out = Path(a.out or ("out/bench_methods_quick" if a.quick else "out/bench_methods"))
    with _dask_first(a.dask) as client, _mujoco_warnings():
        _writable_dir(out)
        info = run_bench(spec, out, a.workers, client, not a.quiet, a.force, not a.no_rrd)
    if a.quiet:
        return 0
    print((out / "methods.md").read_text(), end="")
    for rule, ranks in info["ranking"].items():
        groups = " > ".join(" = ".join(g) for g in ranks)
        print(f"ranking (the Z-width's rendered upper end, {rule} rule): {groups}")
    files = ", ".join(sorted(p.name for p in out.iterdir() if p.is_file() and p.name[0] != "."))
    print(f"wrote {out}/ ({files}) in {info['seconds']:.1f} s")
    return 0


def _cmd_bench_teleop(a: argparse.Namespace) -> int:
    from .studies.bench_teleop import CHANNELS, FULL, QUICK, run_bench

    _no_empty(a, "out")
    if not 0 <= a.jobs <= 1024:
        raise UsageError(f"--jobs: must be in [0, 1024] (0: one per core), got {a.jobs}")
    if a.quick and a.channels:
        raise UsageError("--quick and --channels: give one (two different grids)")
    grid, name = (QUICK, "bench_teleop_quick") if a.quick else (FULL, "bench_teleop")
    if a.channels:
        grid, name = CHANNELS, "bench_teleop_channels"
    with _dask_first(a.dask) as client, _mujoco_warnings():
        folder = _inside(_writable_dir(Path(a.out)), name)
        info = run_bench(grid, folder, not a.quiet, a.jobs, client, a.force)
    if not a.quiet:
        print((folder / "table.md").read_text(), end="")
        resumed = f", {info['resumed_from']} resumed" if info["resumed_from"] else ""
        print(
            f"wrote {folder}/ (bench.json, conditions.csv, table.md, passivity.png) in "
            f"{info['seconds']:.1f} s ({info['runs']} runs{resumed})"
        )
    return 0


def _cmd_model(a: argparse.Namespace) -> int:
    from .continuous.factory import scenario_card

    s = load_scenario(a.scenario, a.set)
    if s.system != "haptic":
        raise UsageError(f"{a.scenario}: system: the model card is for haptic scenarios")
    card = scenario_card(s)
    print(card.to_json() if a.json else card.to_text())
    return 0


PROFILE_HEADING = (
    "Profile file keys (hapticsim profile FILE; shipped: scenarios/profiles/*.yaml).",
    "--set profile.KEY=VALUE overrides the measurement's, any other key the base scenario's.",
)


def _cmd_keys(a: argparse.Namespace) -> int:
    import json

    from .scenario import key_entries, key_reference
    from .studies.profile import ProfileFile, ProfileSpec

    profile = [("", ProfileFile, None), ("profile.", ProfileSpec, None)]
    if a.json:
        print(json.dumps(key_entries(), indent=1, ensure_ascii=False))
    else:
        print(key_reference())
        print()
        print(key_reference(sections=profile, heading=PROFILE_HEADING))
    return 0


def _cmd_serve(a: argparse.Namespace) -> int:
    from .link.commands import serve_main
    from .link.device import check_linkable

    s = load_scenario(a.scenario, a.set)
    check_linkable(s)
    _check_model(s)
    with _mujoco_warnings():
        return serve_main(s, a, lambda: _run_folder(Path(a.out), f"{s.name}-serve", a.force))


def _cmd_control(a: argparse.Namespace) -> int:
    from .link.commands import control_main
    from .link.device import check_linkable

    s = load_scenario(a.scenario, a.set)
    check_linkable(s)  # what serve cannot run is an input error here too (exit 2), not a wait
    variants = _variants(a.po, s, default="predictive")
    if len(variants) != 1:
        raise UsageError(f"--po {a.po}: one variant at a time over a link")
    return control_main(
        s, a, variants[0], lambda: _run_folder(Path(a.out), f"{s.name}-control", a.force)
    )


def _force_arg(q: argparse.ArgumentParser) -> None:
    q.add_argument(
        "--force",
        action="store_true",
        help="replace the run folder even if it holds files hapticsim did not write "
        "(default: refuse, naming the file)",
    )


def _link_args(q: argparse.ArgumentParser, wait: float) -> None:
    q.add_argument("--out", default="out/link", help="output folder (default: out/link)")
    _force_arg(q)
    q.add_argument(
        "--key",
        default=None,
        metavar="FILE",
        help="pre-shared key file (owner-only, >= 32 bytes): HMAC-SHA256 on every datagram",
    )
    q.add_argument(
        "--wait", type=float, default=wait, help=f"s to wait for the peer (default {wait:g})"
    )
    q.add_argument(
        "--cpu",
        default="auto",
        help="CPU to pin to: a number, none, or auto (default: serve the last CPU, control "
        "the one before)",
    )
    q.add_argument(
        "--no-realtime",
        action="store_true",
        help="neither pin to a CPU nor ask for SCHED_FIFO priority",
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hapticsim",
        description=DESCRIPTION,
        formatter_class=lambda prog: argparse.RawDescriptionHelpFormatter(
            prog, max_help_position=30
        ),
        epilog=EPILOG,
    )
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def set_arg(q: argparse.ArgumentParser, what: str = "the scenario") -> None:
        q.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help=f"override a key of {what} (dotted, YAML value), e.g. hand.enabled=false; "
            "repeatable",
        )

    def quiet_arg(q: argparse.ArgumentParser) -> None:
        q.add_argument("--quiet", action="store_true", help="print nothing but errors")

    def scenario_args(q: argparse.ArgumentParser) -> None:
        q.add_argument("scenario", help="scenario YAML file")
        set_arg(q)

    run = sub.add_parser("run", help="simulate a scenario with one or more PO/PC variants")
    scenario_args(run)
    run.add_argument(
        "--po",
        default=None,
        help=f"comma-separated variants ({', '.join(methods.names())}; default predictive), or "
        "flexible-link controllers (default: all); all: every one",
    )
    run.add_argument("--out", default="out", help="output folder (default: out)")
    run.add_argument("--rrd", default=None, metavar="FILE", help="also write a rerun recording")
    _force_arg(run)
    quiet_arg(run)
    run.set_defaults(func=_cmd_run)

    prof = sub.add_parser(
        "profile",
        help="the rendered impedance Z(jw) the device + method + VE present to the hand",
    )
    prof.add_argument(
        "scenario", help="profile YAML file (base, set, variants, profile) or a scenario"
    )
    set_arg(prof, "the scenario, or profile.KEY of the measurement")
    prof.add_argument(
        "--po", default=None, help="comma-separated variants (default: the file's), or all"
    )
    prof.add_argument("--out", default="out", help="output folder (default: out)")
    prof.add_argument("--rrd", default=None, metavar="FILE", help="also write a rerun recording")
    quiet_arg(prof)
    prof.set_defaults(func=_cmd_profile)

    cmp_ = sub.add_parser("compare", help="PO/PC variants side by side in the rerun viewer")
    scenario_args(cmp_)
    cmp_.add_argument(
        "--po",
        default=None,
        help=f"comma-separated variants (default the seed paper's: {', '.join(_seed_variants())}; "
        "all: every method) or flexible-link controllers (default: all)",
    )
    cmp_.add_argument(
        "--rrd",
        default=None,
        metavar="FILE",
        help="recording to write (default: out/compare/<scenario name>.rrd)",
    )
    cmp_.add_argument(
        "--spawn", action="store_true", help="open the native viewer (needs a screen)"
    )
    quiet_arg(cmp_)
    cmp_.set_defaults(func=_cmd_compare)

    view = sub.add_parser("view", help="open a rerun recording (.rrd) in the native viewer")
    view.add_argument("recording", help="a .rrd file written by compare or run --rrd")
    view.set_defaults(func=_cmd_view)

    plot = sub.add_parser("plot", help="a figure (PNG) of a run folder or an npz file")
    plot.add_argument("run", help="a folder written by hapticsim run, or one of its .npz files")
    plot.add_argument(
        "--out",
        default=None,
        metavar="FILE.png",
        help="the figure (default: beside the run folder, FOLDER.png or FOLDER_VARIANT.png)",
    )
    quiet_arg(plot)
    plot.set_defaults(func=_cmd_plot)

    rep = sub.add_parser("reproduce", help="redo the seed paper's Figs. 5-8 and check its claims")
    rep.add_argument(
        "which",
        metavar="{paper,flexible}",
        nargs="?",
        choices=["paper", "flexible"],
        default="paper",
        help="paper: the seed paper's Figs. 5-8 (default); flexible: the second paper",
    )
    rep.add_argument(
        "--out",
        default=None,
        help="output folder (default: out/reproduce or out/reproduce_flexible)",
    )
    set_arg(rep, "the paper's scenario (flexible: of both flexible-link scenarios)")
    quiet_arg(rep)
    rep.set_defaults(func=_cmd_reproduce)

    sw = sub.add_parser("sweep", help="stability/passivity maps (Z-width) over a parameter grid")
    sw.add_argument("sweep", help="sweep YAML file")
    sw.add_argument("--out", default=None, help="output folder (default: out/sweeps/<name>)")
    sw.add_argument("--workers", type=int, default=0, help="threads (default 0: all cores)")
    sw.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="send the batches to a dask.distributed scheduler (optional extra)",
    )
    sw.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a key of the base scenario (after the sweep's set: and duration:)",
    )
    sw.add_argument(
        "--force",
        action="store_true",
        help="replace the results of another sweep in the output folder (default: refuse)",
    )
    quiet_arg(sw)
    sw.set_defaults(func=_cmd_sweep)

    bm = sub.add_parser(
        "bench-methods",
        help="rank every method by its worst-case Z-width over a population of hands",
    )
    bm.add_argument(
        "--quick",
        action="store_true",
        help="two hands, the fast approach and the 10 um encoder, B = 0 (a subset of the full run)",
    )
    bm.add_argument(
        "--out",
        default=None,
        help="output folder (default: out/bench_methods, or out/bench_methods_quick)",
    )
    bm.add_argument("--workers", type=int, default=0, help="threads (default 0: all cores)")
    bm.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="send the batches to a dask.distributed scheduler (optional extra)",
    )
    bm.add_argument(
        "--force",
        action="store_true",
        help="replace the results of another benchmark in the output folder (default: refuse)",
    )
    bm.add_argument("--no-rrd", action="store_true", help="skip the side-by-side recording")
    quiet_arg(bm)
    bm.set_defaults(func=_cmd_bench_methods)

    bt = sub.add_parser(
        "bench-teleop",
        help="every bilateral method over round trips, losses and remote environments (truth)",
    )
    bt.add_argument(
        "--quick",
        action="store_true",
        help="2 and 100 ms, 0 and 30%% loss, the wall, the shipped hand, 1.5 s runs",
    )
    bt.add_argument(
        "--channels",
        action="store_true",
        help="the channel's other impairments at 100 and 200 ms: bursty loss 10 and 30%%, "
        "jitter, a varying delay (the full grid's hands and remote ends)",
    )
    bt.add_argument(
        "--out",
        default="out",
        help="the folder bench_teleop[_quick|_channels]/ is written (and resumed) in (default out)",
    )
    bt.add_argument(
        "--jobs", type=int, default=0, help="worker processes (default 0: one per core)"
    )
    bt.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="send the runs to a dask.distributed scheduler (optional extra)",
    )
    bt.add_argument(
        "--force",
        action="store_true",
        help="replace the results of another benchmark, or write into a folder that is no "
        "benchmark's (default: refuse)",
    )
    quiet_arg(bt)
    bt.set_defaults(func=_cmd_bench_teleop)

    keys = sub.add_parser("keys", help="every scenario key: units, type, default, allowed range")
    keys.add_argument(
        "--json",
        action="store_true",
        help="a JSON list of {key, type, default, unit, range, doc, required}",
    )
    keys.set_defaults(func=_cmd_keys)

    mod = sub.add_parser(
        "model", help="every physical parameter of a scenario's model, as MuJoCo compiled it"
    )
    scenario_args(mod)
    mod.add_argument("--json", action="store_true", help="as JSON")
    mod.set_defaults(func=_cmd_model)

    srv = sub.add_parser(
        "serve", help="the simulated device as a UDP device server paced to the wall clock"
    )
    scenario_args(srv)
    srv.add_argument(
        "--bind",
        default="127.0.0.1:0",
        metavar="HOST:PORT",
        help="address to listen on (default 127.0.0.1:0, any free port; printed)",
    )
    srv.add_argument(
        "--allow-remote",
        action="store_true",
        help="allow a non-loopback --bind (needs --key; prints a warning)",
    )
    srv.add_argument(
        "--watchdog",
        type=int,
        default=20,
        metavar="N",
        help="motors off after N commands in a row missing or late (default 20)",
    )
    srv.add_argument(
        "--spin-us",
        type=float,
        default=300.0,
        help="busy-wait the last µs before each deadline (default 300)",
    )
    _link_args(srv, 60.0)
    quiet_arg(srv)
    srv.set_defaults(func=_cmd_serve)

    ctl = sub.add_parser("control", help="the haptic computer driving a device over the link")
    scenario_args(ctl)
    ctl.add_argument(
        "--device", required=True, metavar="udp://HOST:PORT", help="the device (serve's address)"
    )
    ctl.add_argument("--po", default=None, help="the PO/PC variant (default predictive)")
    ctl.add_argument(
        "--timeout",
        type=float,
        default=None,
        help="s without a state before the device counts as gone (default max(1 s, 100 T))",
    )
    _link_args(ctl, 10.0)
    quiet_arg(ctl)
    ctl.set_defaults(func=_cmd_control)

    val = sub.add_parser("validate", help="check a scenario or a sweep file without running it")
    val.add_argument("scenario", help="scenario or sweep YAML file")
    set_arg(val)
    val.set_defaults(func=_cmd_validate)
    return p


class _Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that clean-up (``finally``) runs."""


def _raise_on_sigterm() -> Callable[[], None]:
    """Make SIGTERM raise :class:`_Terminated` (main thread only); returns the undo."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(_sig: int, _frame: object) -> None:
        raise _Terminated

    old = signal.signal(signal.SIGTERM, handler)
    return lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL if old is None else old)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    restore = _raise_on_sigterm()
    try:
        return args.func(args)
    except (ScenarioError, UsageError, ResultError) as e:
        print(f"hapticsim: error: {e}", file=sys.stderr)
        return 2
    except LinkError as e:
        print(f"hapticsim: error: {e}", file=sys.stderr)
        return e.code
    except KeyboardInterrupt:
        print("hapticsim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away, e.g. `hapticsim keys | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except _Terminated:
        print("hapticsim: terminated", file=sys.stderr)
        return 143
    finally:
        restore()


if __name__ == "__main__":
    sys.exit(main())
