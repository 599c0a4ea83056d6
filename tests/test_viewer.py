"""Recordings for the rerun viewer: read back with rerun's own reader, verified by rerun's CLI,
and rendered in a real (headless) browser."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from rerun.chunk import RrdReader

from hapticsim import load_scenario
from hapticsim.viewer import ENERGIES, along_normal, rerun_executable

from .conftest import WALL


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A comparison written by the CLI, with the same runs' npz files to check it against."""
    from hapticsim import RunResult
    from hapticsim.cli import main

    out = tmp_path_factory.mktemp("rrd")
    s = load_scenario(WALL, ["duration=0.2"])
    args = ["--set", "duration=0.2", "--po", "old,predictive", "--quiet"]
    assert main(["run", str(WALL), *args, "--out", str(out)]) == 0
    assert main(["compare", str(WALL), *args, "--rrd", str(out / "c.rrd")]) == 0
    runs = {v: RunResult.load(out / s.name / f"{v}.npz") for v in ("old", "predictive")}
    return s, runs, out / "c.rrd"


def _chunks(path):
    out: dict[str, list] = {}
    for c in RrdReader(str(path)).stream():
        out.setdefault(str(c.entity_path), []).append(c)
    return out


def _scalars(chunks) -> np.ndarray:
    vals = []
    for c in chunks:
        if c.is_static:
            continue
        rb = c.to_record_batch()
        if "Scalars:scalars" in rb.schema.names:
            vals.extend(v[0] for v in rb.column("Scalars:scalars").to_pylist())
    return np.array(vals)


def test_entities_rows_and_values(recording):
    s, runs, path = recording
    chunks = _chunks(path)
    K = s.num_samples
    for v, r in runs.items():
        base = f"/variants/{v}"
        expected = [f"{base}/position", f"{base}/force", f"{base}/pc_force"]
        expected += [f"{base}/energy/{e}" for e in ENERGIES]
        for p in expected:
            rows = sum(c.num_rows for c in chunks[p] if not c.is_static)
            assert rows == K, p
        np.testing.assert_array_equal(_scalars(chunks[f"{base}/energy/E_true"]), r.E_true)
        np.testing.assert_array_equal(_scalars(chunks[f"{base}/energy/W_sampled"]), r.W_sampled)
        pos, force, _ = along_normal(s, r)
        np.testing.assert_array_equal(_scalars(chunks[f"{base}/position"]), pos)
        np.testing.assert_array_equal(_scalars(chunks[f"{base}/force"]), force)
        for body in ("x_stage", "y_stage", "z_stage", "handle"):
            moving = [c for c in chunks[f"/world/{v}/{body}"] if not c.is_static]
            assert sum(c.num_rows for c in moving) == K
        assert f"/world/{v}/wall" in chunks and f"/world/{v}/hand_setpoint" in chunks
        assert any(p.startswith(f"/world/{v}/z_stage/geom_") for p in chunks)


def test_rerun_verifies_the_file(recording):
    _, _, path = recording
    p = subprocess.run(
        [rerun_executable(), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "hapticsim.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_bad_output_paths(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    for rrd, message in [
        (blocker / "x.rrd", "--rrd"),
        (tmp_path / "x.txt", "must end in .rrd"),
        (tmp_path, "is a folder"),
    ]:
        p = _cli("compare", str(WALL), "--set", "duration=0.05", "--rrd", str(rrd), "--quiet")
        assert p.returncode == 2 and message in p.stderr, p.stderr
        assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_run_with_rrd(tmp_path):
    p = _cli(
        "run",
        str(WALL),
        "--set",
        "duration=0.05",
        "--out",
        str(tmp_path),
        "--rrd",
        str(tmp_path / "one.rrd"),
        "--quiet",
    )
    assert p.returncode == 0, p.stderr
    assert "/variants/predictive/energy/E_true" in _chunks(tmp_path / "one.rrd")


def test_pixel_check_rejects_a_blank_screen():
    from io import BytesIO

    from PIL import Image

    from hapticsim.webview import looks_rendered, rendered

    buf = BytesIO()
    Image.new("RGB", (800, 450), (13, 16, 17)).save(buf, format="PNG")
    assert not looks_rendered(rendered(buf.getvalue()))


def test_real_browser_renders_plots_and_3d(recording, tmp_path):
    """Serve the comparison with rerun's web viewer on 127.0.0.1, open it in headless Chromium
    (requests to anything but 127.0.0.1 blocked), and check from the pixels that the plots and
    the 3-D view drew."""
    from hapticsim.webview import chromium, looks_rendered, screenshot

    if chromium() is None:
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    _, _, path = recording
    evidence = screenshot(path, tmp_path / "shot.png")
    assert looks_rendered(evidence), evidence
    assert (tmp_path / "shot.png").stat().st_size > 50_000
