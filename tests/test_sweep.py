"""Sweeps: agreement with sampled-data theory, resumption, worker-count independence, dask."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from hapticsim.cli import main
from hapticsim.loop import simulate_batch
from hapticsim.scenario import load_scenario, with_changes
from hapticsim.sweep import classify, device_damping, load_sweep, run_sweep, sorted_rows, zwidth

from .conftest import SCENARIOS

SWEEPS = SCENARIOS / "sweeps"
LINEAR = [
    "encoder.resolution=0",
    "device.frictionloss=0",
    "device.force_limit=1e4",
    "passivity.max_damping=null",
]


@pytest.fixture(scope="module")
def colgate(tmp_path_factory):
    out = tmp_path_factory.mktemp("colgate")
    sweep = load_sweep(SWEEPS / "colgate_schenkel.yaml")
    run_sweep(sweep, out, progress=False)
    return sweep, sorted_rows(out / "results.csv")


def test_colgate_schenkel_boundary(colgate):
    """Device alone on a ZOH spring-damper, no PC, no quantization, no friction: the largest K
    for which the device + VE one-port stays passive agrees with b > K T/2 + |B| within one
    grid step (2 kN/m) wherever B <= 0. For B > 0 the measured boundary is K = 2 (b + B)/T:
    the |B| of the theorem is its worst case at the Nyquist frequency, which a free
    oscillation at ~100 rad/s does not excite (the theorem is sufficient, conservative there)."""
    _, rows = colgate
    b, T = 9.0, 1e-3
    step = 2000.0
    curve = dict(zwidth(rows, "environment.stiffness", "environment.damping", "passive_device"))
    checked = 0
    for B, k_max in curve.items():
        theory = 2 * (b - abs(B)) / T if B <= 0 else 2 * (b + B) / T
        assert abs(k_max - theory) <= step, (B, k_max, theory)
        checked += 1
    assert checked == 7
    # Every point clearly inside is passive, every point clearly outside is not.
    for r in rows:
        K, B = float(r["environment.stiffness"]), float(r["environment.damping"])
        margin = b - K * T / 2 - abs(B)
        if margin > 1.5:
            assert r["passive_device"] == "True", r
        if margin < -1.5 and B <= 0:
            assert r["passive_device"] == "False", r


def _zoh_spectral_radius(K: float, B: float, m: float = 1.7, b: float = 9.0, T: float = 1e-3):
    """Exact ZOH discretisation of m x'' + b x' = u with u(k) = -(K x(k) + B (x(k)-x(k-1))/T)."""
    Ac = np.array([[0.0, 1.0], [0.0, -b / m]])
    M = expm(np.block([[Ac, np.array([[0.0], [1 / m]])], [np.zeros((1, 3))]]) * T)
    Ad, Bd = M[:2, :2], M[:2, 2]
    gain = np.array([-(K + B / T), 0.0])  # on [x(k), v(k)]
    A = np.zeros((3, 3))
    A[:2, :2] = Ad + np.outer(Bd, gain)
    A[:2, 2] = Bd * (B / T)
    A[2, 0] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def test_stability_agrees_with_zoh_eigenvalues():
    """Linear case (bilateral spring, no quantization, friction or saturation, no PC): the
    simulated verdict agrees with the eigenvalues of the exactly discretised closed loop on
    random points at least a factor e^1.5 per second away from the boundary."""
    rng = np.random.default_rng(7)
    base = load_scenario(SCENARIOS / "device_spring.yaml", LINEAR)
    points = []
    while len(points) < 24:
        K, B = rng.uniform(1e3, 6e4), rng.uniform(-8.0, 25.0)
        rho = _zoh_spectral_radius(K, B)
        if abs(np.log(rho)) > 1.5e-3:
            points.append((K, B, rho))
    scen = [
        with_changes(base, **{"environment.stiffness": K, "environment.damping": B})
        for K, B, _ in points
    ]
    b_dev = device_damping(base)
    verdicts = [
        classify(r, s, 1e-6, b_dev)["stability"]
        for r, s in zip(simulate_batch(scen, "none"), scen, strict=True)
    ]
    stable = [rho < 1 for *_, rho in points]
    assert 4 <= sum(stable) <= 20  # both kinds are represented
    for (K, B, rho), v, st in zip(points, verdicts, stable, strict=True):
        assert (v == "stable") == st, (K, B, rho, v)


def _small_sweep(tmp_path, **extra) -> str:
    text = f"""
name: small
base: {SCENARIOS / "excalibur_wall_120k.yaml"}
duration: 0.4
tolerance: 1.0e-3
batch_size: 4
set: {{analysis.window: null}}
axes:
  - {{key: environment.stiffness, logspace: [1.0e4, 3.0e5, 4]}}
  - {{key: environment.damping, values: [0.0, 20.0]}}
variants: [none, predictive]
"""
    for k, v in extra.items():
        text += f"{k}: {v}\n"
    p = tmp_path / "small.yaml"
    p.write_text(text)
    return str(p)


def test_predictive_pc_enlarges_the_passive_region(tmp_path):
    """The paper's wall with the hand, K x B: with a 1 mJ tolerance (3% of the ~37 mJ impact
    energy, as the shipped Z-width sweep states), the predictive PC keeps the VE port passive
    at three times as many points as no PC. (At 1 µJ it does not: the first-impact dip of
    Fig. 8, 0.02-9 mJ here, remains.)"""
    sweep = load_sweep(_small_sweep(tmp_path))
    run_sweep(sweep, tmp_path / "o", progress=False)
    rows = sorted_rows(tmp_path / "o" / "results.csv")
    frac = {
        v: np.mean([r["passive"] == "True" for r in rows if r["variant"] == v])
        for v in ("none", "predictive")
    }
    assert frac["predictive"] >= 3 * frac["none"] > 0, frac


def test_workers_and_resume_give_the_same_table(tmp_path):
    sweep = load_sweep(_small_sweep(tmp_path))
    one = tmp_path / "one"
    run_sweep(sweep, one, workers=1, progress=False)
    every = tmp_path / "all"
    run_sweep(sweep, every, workers=0, progress=False)
    assert sorted_rows(one / "results.csv") == sorted_rows(every / "results.csv")

    # Interrupted after its first batch: the finished points are kept, the rerun resumes.
    resumed = tmp_path / "resumed"

    def stop(n):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, resumed, progress=False, on_batch=stop)
    assert len(sorted_rows(resumed / "results.csv")) == 4
    with open(resumed / "results.csv", "a") as fh:  # a crash in the middle of a line
        fh.write("predictive,3,10000")
    batches = []
    run_sweep(sweep, resumed, progress=False, on_batch=batches.append)
    assert len(batches) == 3  # 16 rows in batches of 4, one done before
    assert sorted_rows(resumed / "results.csv") == sorted_rows(one / "results.csv")


def test_dask_gives_the_same_table(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    sweep = load_sweep(_small_sweep(tmp_path))
    run_sweep(sweep, tmp_path / "local", progress=False)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        run_sweep(sweep, tmp_path / "dask", dask_address=cluster.scheduler_address, progress=False)
    assert sorted_rows(tmp_path / "dask" / "results.csv") == sorted_rows(
        tmp_path / "local" / "results.csv"
    )


def test_cli_and_bad_sweeps(tmp_path, capsys):
    path = _small_sweep(tmp_path)
    assert main(["sweep", path, "--out", str(tmp_path / "c"), "--quiet"]) == 0
    for name in ("results.csv", "sweep.json", "map_none.png", "map_predictive.png", "zwidth.png"):
        assert (tmp_path / "c" / name).is_file()
    bad = tmp_path / "bad.yaml"
    bad.write_text(open(path).read().replace("environment.damping", "environment.dampnig"))
    assert main(["sweep", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml: axes:" in err and "environment.dampnig: unknown key" in err
    assert err.count("\n") == 1


@pytest.mark.parametrize("name", ["zwidth_excalibur", "sample_rate", "colgate_schenkel"])
def test_shipped_sweeps_validate(name):
    sweep = load_sweep(SWEEPS / f"{name}.yaml")
    assert len(sweep.points) >= 20
