"""Teleoperation end to end: the scenario's keys and their one-line errors, hapticsim run on
the shipped scenario, determinism, and the judgements by continuous-time truth (no control
active above a round trip, wave variables and TDPA passive)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hapticsim.cli import main
from hapticsim.loop import simulate
from hapticsim.results import TeleopResult
from hapticsim.scenario import ScenarioError, key_entries, load_scenario
from hapticsim.studies.teleop import (
    PASSIVE_TOL,
    felt_mass,
    felt_stiffness,
    metrics,
    run_line_impedance,
    transparency_run,
)

from .conftest import ROOT, WALL

TELEOP = ROOT / "scenarios" / "teleop_wall_100ms.yaml"


def test_the_keys_list_the_teleoperation_sections():
    keys = {e["key"] for e in key_entries()}
    assert {
        "teleop.architecture",
        "teleop.kp",
        "teleop.remote.stiffness",
        "teleop.channel.delay",
        "teleop.channel.loss_model",
        "teleop.methods.wave.impedance",
        "teleop.methods.wave.filter_bandwidth",
        "teleop.methods.wave_filtered.filter_bandwidth",
        "teleop.methods.tdpa_capped.max_damping",
    } <= keys
    assert "teleop.methods.tdpa.max_damping" not in keys  # tdpa is the published, uncapped PC


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("teleop.channel.loss=1.5", "teleop.channel.loss: Input should be less than or equal"),
        ("teleop.remote.stiffness=-1", "teleop.remote.stiffness: Input should be greater than"),
        ("teleop.architecture=force", "teleop.architecture: Input should be"),
        ("teleop.methods.wave.impedance=0", "teleop.methods.wave.impedance: Input should be"),
        ("teleop.methods.nope.x=1", "teleop.methods.nope: unknown method"),
        ("initial.position=[0, 0, 0.01]", "initial.position: must be [0, 0, 0]"),
        ("environment.type=spring", "not a key of system teleoperation"),
        (
            "teleop.channel={loss: 0.5, loss_model: bursty, burst_length: 1.5}",
            "teleop.channel.burst_length: too short",
        ),
    ],
)
def test_bad_values_are_one_line_exit_2_nothing_written(setting, message, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["run", str(TELEOP), "--set", setting, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert str(TELEOP) in err and message in err, err
    assert not out.exists()


def test_a_teleoperation_key_on_a_haptic_scenario_is_refused():
    with pytest.raises(ScenarioError, match=r"teleop.channel.delay: not a key of system haptic"):
        load_scenario(WALL, ["teleop.channel.delay=0.1"])


def test_run_writes_the_summary_and_is_deterministic(tmp_path, capsys):
    over = ["duration=0.2", "teleop.channel.loss=0.2", "teleop.channel.jitter=0.003"]
    sets = [a for o in over for a in ("--set", o)]
    rc = main(["run", str(TELEOP), "--po", "tdpa", "--out", str(tmp_path), "--quiet", *sets])
    assert rc == 0
    folder = tmp_path / "teleop_wall_100ms"
    row = json.loads((folder / "summary.json").read_text())["variants"]["tdpa"]
    assert {"min_E_net_J", "passive", "drift_m", "force_error_N", "min_PO_s_J"} <= set(row)
    a = TeleopResult.load(folder / "tdpa.npz")
    b = simulate(load_scenario(TELEOP, over), "tdpa")
    assert a == b  # bit-identical arrays, through the npz
    assert np.any(a.age_fwd > 51)  # the losses and the jitter made some packets older


@pytest.fixture(scope="module")
def shipped_runs():
    """The shipped scenario (3 s, 100 ms round trip) with each method."""
    s = load_scenario(TELEOP)
    methods = ("none", "wave", "wave_filtered", "tdpa", "tdpa_capped")
    return s, {v: simulate(s, v) for v in methods}


def test_at_100ms_no_control_is_active_and_wave_and_capped_tdpa_are_passive(shipped_runs):
    s, runs = shipped_runs
    m = {v: metrics(r, s) for v, r in runs.items()}
    assert m["none"]["min_E_net_J"] < -1.0  # it generated joules (and left the workspace)
    for v in ("wave", "wave_filtered", "tdpa_capped"):
        assert runs[v].diverged is None
        assert m[v]["min_E_net_J"] >= -PASSIVE_TOL, (v, m[v])
        # the slave rests on the wall and pushes it: the hand's force reaches the wall
        assert runs[v].F_env[-1, 2] < -5.0


@pytest.mark.xfail(
    strict=True,
    reason=(
        "measured: TDPA as published (the PC's damping uncapped) generated 3.44 J on the "
        "shipped scenario (100 ms round trip) and its slave left the wall (F_env 0 at the end): "
        "a deficit met with one encoder count of motion asks for ~1e6 N·s/m, the motors "
        "saturate and reverse the device inside the sample, and the held force generates "
        "energy; tdpa_capped (alpha <= 300 N·s/m) is passive there"
    ),
)
def test_tdpa_as_published_is_passive_at_100ms(shipped_runs):
    s, runs = shipped_runs
    assert metrics(runs["tdpa"], s)["min_E_net_J"] >= -PASSIVE_TOL


@pytest.mark.xfail(
    strict=True,
    reason=(
        "measured: not within 5% robustly. Frictionless and unfiltered, the teleoperator still "
        "oscillates at the holds (4-12 Hz; the master's position 0.3 mm rms against the 2.1 mm "
        "change between the holds), so the 50 ms means move with the oscillation's phase, and "
        "that moves with the physics step: felt 2108 N/m (+7.5% of b/D in series, 1961) at the "
        "default rk4 1 step a sample (10 at events), 2026 (+3.3%) at 10 fixed steps, 1998 "
        "(+1.9%) at 20, 2016 (+2.8%) at 5 and 2060 (+5.1%) at the reference 100; over 0.3 s "
        "windows 2101 (10 fixed) and 2132 N/m (the default), +7% and +9%. The sampled-side check "
        "(tests/test_teleop_methods.py) is within 0.2%"
    ),
)
def test_wave_variables_are_felt_as_b_over_d_in_series_with_the_wall(tmp_path):
    """Between the two holds of the shipped script (~5 N and ~10 N) the hand feels wave
    variables' b / D (2000 N/m for b = 100 N·s/m, D = 50 ms; unfiltered) in series with the
    wall's 1e5 N/m, within 5%. Both devices without Coulomb friction: it holds them still
    against part of each force change (0.8 N a device; measured 1982 N/m with it, filtered)."""
    mjcf = tmp_path / "excalibur_nofriction.xml"
    text = (ROOT / "models" / "excalibur.xml").read_text()
    mjcf.write_text(text.replace('frictionloss="0.8"', 'frictionloss="0"'))
    s = load_scenario(TELEOP, ["device.frictionloss=0", f"teleop.slave_model={mjcf}"])
    r = simulate(s, "wave")  # unfiltered: the plain method
    b, D, K = 100.0, 0.05, s.teleop.remote.stiffness
    expected = 1.0 / (D / b + 1.0 / K)
    assert felt_stiffness(r, 1.8, 3.0) == pytest.approx(expected, rel=0.05)


def test_filtered_wave_variables_render_free_space_as_the_line_ended_by_the_slave():
    """On the whole MuJoCo teleoperator (free remote end, both devices frictionless, 50 ms one
    way, the hand oscillating the master 1 cm at 0.5 Hz) the impedance the hand feels is wave
    variables' line ended by the slave device, with both devices' masses and dampings as
    compiled and the method's filter (studies.teleop.wave_line_impedance, derived from the
    method's equations, not from the code), within 1% (measured 0.40%); its mass within 1%
    (measured -0.02%), and it is passive by truth."""
    f = 0.5
    s, r, Z, master, slave = transparency_run(0.05, f, "wave_filtered", "free")
    line = run_line_impedance(s, "wave_filtered", f, master, slave)
    assert abs(Z - line) <= 0.01 * abs(line)
    w = 2 * np.pi * f
    assert Z.imag / w == pytest.approx(line.imag / w, rel=0.01)
    # the line is not the devices alone: b D = 5 kg of the 9.5 kg felt is the channel's
    assert line.imag / w > master[0] + slave[0] + 4.0
    assert metrics(r, s)["passive"]


def test_the_mass_felt_over_the_shipped_moves_is_the_lines_low_frequency_mass(tmp_path):
    """bench-teleop's felt mass (studies.teleop.felt_mass: the least-squares mass of the hand's
    force against the handle's acceleration over the shipped script's set-point moves, free
    remote end) on the frictionless teleoperator with filtered wave variables at 50 ms one way
    is the mass of wave variables' line ended by the slave at low frequency (Im Z / ω at
    0.1 Hz, the devices as compiled: 9.357 kg; measured 9.333, -0.26%), within 5%."""
    import re

    from hapticsim.continuous.factory import build_model, build_slave, model_card, models_dir

    text = (models_dir() / "excalibur.xml").read_text()
    mjcf = tmp_path / "excalibur_frictionless.xml"
    mjcf.write_text(re.sub(r'frictionloss="[^"]*"', 'frictionloss="0"', text))
    changes = ["teleop.remote.type=free", "teleop.channel.delay=0.05", "device.frictionloss=0",
               f"teleop.slave_model={mjcf}"]  # fmt: skip
    s = load_scenario(TELEOP, changes)
    r = simulate(s, "wave_filtered")
    axes = [model_card(m, 1).device[2] for m in (build_model(s), build_slave(s))]
    master, slave = ((a.apparent_mass, a.damping) for a in axes)
    f = 0.1
    line_mass = run_line_impedance(s, "wave_filtered", f, master, slave).imag / (2 * np.pi * f)
    m, _, fc = felt_mass(r, 0.1, 3.0)
    assert m == pytest.approx(line_mass, rel=0.05)
    assert line_mass > master[0] + slave[0] + 4.0  # b D = 5 kg of it is the channel's
    assert abs(fc) < 0.2  # no Coulomb friction to find (0.12 N fitted)


def test_filtered_wave_variables_render_the_wall_as_the_line_ended_by_the_slave_on_it():
    """The same with the slave resting on the shipped wall (1e5 N/m, 50 N·s/m; pressed ~5 N,
    the hand oscillating 2 mm at 0.5 Hz): the felt impedance is the line ended by the slave on
    the wall within 1% (measured 0.34%), its stiffness -ω Im Z within 1% of the line's
    (measured +0.01%: 1603 N/m), and within 5% of the issue's low-frequency form, b / (D +
    1/ω_c) in series with the wall, 1639 N/m (-2.2%: the line's coth at 0.5 Hz); passive."""
    f = 0.5
    s, r, Z, master, slave = transparency_run(0.05, f, "wave_filtered", "wall")
    assert r.F_env[r.t >= 2.0, 2].max() < -1.0  # the slave stays on the wall, pressed
    line = run_line_impedance(s, "wave_filtered", f, master, slave)
    assert abs(Z - line) <= 0.01 * abs(line)
    w = 2 * np.pi * f
    assert -w * Z.imag == pytest.approx(-w * line.imag, rel=0.01)
    b, lag = 100.0, s.sample_period / s.teleop_method_settings("wave_filtered").filter_bandwidth
    low = 1.0 / ((0.05 + lag) / b + 1.0 / s.teleop.remote.stiffness)
    assert -w * Z.imag == pytest.approx(low, rel=0.05)
    assert metrics(r, s)["passive"]


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason=(
        "measured: unfiltered, the whole teleoperator chatters in free space (the motors "
        "saturate at 200 N): at 100 ms one way it generates 32 mJ and the hand feels 12.4 kg "
        "where the line ended by the slave is 13.9 kg (9.5% off; at 50 ms one way it generates "
        "3.0 J and the fitted mass is negative); the sampled side alone renders the mass b D "
        "exactly (test_teleop_methods.py)"
    ),
)
def test_unfiltered_wave_variables_render_free_space_as_the_line_on_the_whole_teleoperator():
    f = 0.5
    s, r, Z, master, slave = transparency_run(0.1, f, "wave", "free")
    line = run_line_impedance(s, "wave", f, master, slave)
    assert abs(Z - line) <= 0.05 * abs(line)
    assert metrics(r, s)["passive"]


@pytest.mark.xfail(
    strict=True,
    reason=(
        "measured: unfiltered, the sampled wave ports are not passive at short delays. With b = "
        "100 N·s/m on the shipped scenario the teleoperator generated 34 J at a 2 ms round trip, "
        "2.5 J at "
        "20 ms and 0.57 J at 50 ms (passive at 100, 200, 700 ms): each port books the wave's "
        "power with v(k) while the force it outputs is held over the next sample, and the "
        "line's lossless resonances (b s coth(s D) is infinite at w = n pi / D) leave nothing "
        "to absorb that error; the issue expects them passive at every constant delay"
    ),
)
def test_unfiltered_wave_variables_are_passive_at_a_20ms_round_trip():
    s = load_scenario(TELEOP, ["teleop.channel.delay=0.01"])
    r = simulate(s, "wave")  # unfiltered: the plain method
    assert metrics(r, s)["min_E_net_J"] >= -PASSIVE_TOL


@pytest.mark.parametrize("delay", [0.0, 0.01])
def test_filtered_wave_variables_are_passive_at_short_delays(delay):
    """wave_filtered (ω_c T = 0.1) at 2 and 20 ms round trip (100 ms: the shipped scenario's
    test)."""
    s = load_scenario(TELEOP, [f"teleop.channel.delay={delay}"])
    r = simulate(s, "wave_filtered")
    assert r.diverged is None and metrics(r, s)["min_E_net_J"] >= -PASSIVE_TOL


def test_capped_tdpa_is_passive_under_bursty_loss_and_jitter():
    s = load_scenario(
        TELEOP,
        [
            "teleop.channel={delay: 0.05, jitter: 0.01, delay_variation: 0.005, loss: 0.3, "
            "loss_model: bursty, burst_length: 5.0, seed: 3}"
        ],
    )
    r = simulate(s, "tdpa_capped")
    m = metrics(r, s)
    assert r.diverged is None and m["min_E_net_J"] >= -PASSIVE_TOL, m


def test_bench_teleop_table_from_hand_made_rows():
    from hapticsim.studies.bench_teleop import table

    rows = [
        {"round_trip_s": 0.0, "loss": 0.0, "environment": "wall", "method": "none",
         "min_E_net_J": 0.0, "passive": True, "diverged": None},
        {"round_trip_s": 0.0, "loss": 0.0, "environment": "wall", "method": "tdpa",
         "min_E_net_J": -0.5, "passive": False, "diverged": None},
        {"round_trip_s": 0.1, "loss": 0.3, "environment": "free", "method": "none",
         "min_E_net_J": -30.0, "passive": False, "diverged": "left the workspace"},
        {"round_trip_s": 0.1, "loss": 0.3, "environment": "free", "method": "tdpa",
         "min_E_net_J": 0.0, "passive": True, "diverged": None},
    ]  # fmt: skip
    lines = table(rows, ["none", "tdpa"]).splitlines()
    assert lines[0] == "| round trip | loss | environment | none | tdpa |"
    assert lines[2] == "| 2 ms (sampling) | 0% | wall | 0 J, passive | -0.5 J, active |"
    assert lines[3] == "| 100 ms | 30% | free | -30 J, diverged | 0 J, passive |"


def _row(rtt, loss, env, hand, method, e, diverged=None, felt=None, drift=1e-3, mass=None):
    return {"round_trip_s": rtt, "loss": loss, "environment": env, "hand": hand,
            "method": method, "min_E_net_J": e, "passive": e >= -PASSIVE_TOL and not diverged,
            "drift_m": drift, "force_error_N": 0.0 if env == "wall" else 0.25,
            "peak_force_N": 1.0, "felt_stiffness_N_m": felt, "felt_mass_kg": mass,
            "felt_damping_N_s_m": None if mass is None else 20.0, "diverged": diverged}  # fmt: skip


def test_bench_teleop_runs_only_what_its_folder_lacks(tmp_path, monkeypatch):
    """A folder's rows.jsonl holds what is done: a rerun runs only the missing (condition,
    method) pairs, appends them, and drops a torn last line (a kill while appending)."""
    from hapticsim.studies import bench_teleop as bt

    grid = bt.Grid((0.0, 0.1), (0.0,), ("wall",), 1.5)
    conds = bt.conditions(grid)
    assert [c.key for c in conds] == [(0.0, 0.0, "wall", "shipped"), (0.1, 0.0, "wall", "shipped")]
    assert "teleop.channel.delay=0.05" in conds[1].changes
    first = _row(0.0, 0.0, "wall", "shipped", "none", 0.0)
    (tmp_path / bt.ROWS).write_text(json.dumps(first) + "\n" + '{"round_trip_s": 0.1, "lo')
    calls = []

    def fake(changes, method):
        calls.append((tuple(changes), method))
        return {k: v for k, v in _row(0, 0, "", "", "", -0.5).items() if k in bt.COLUMNS}

    monkeypatch.setattr(bt, "run_one", fake)
    rows = bt.run_grid(grid, ["none", "tdpa"], out=tmp_path, jobs=1)
    assert [(r["round_trip_s"], r["method"]) for r in rows] == [
        (0.0, "none"),
        (0.0, "tdpa"),
        (0.1, "none"),
        (0.1, "tdpa"),
    ]
    assert rows[0] == first and len(calls) == 3  # the done one did not run again
    assert len(bt._done(tmp_path)) == 4
    assert bt.run_grid(grid, ["none", "tdpa"], out=tmp_path, jobs=1) == rows and len(calls) == 3


def test_bench_teleop_summary_counts_conditions_per_round_trip():
    from hapticsim.studies.bench_teleop import summary

    rows = [
        _row(0.0, 0.0, "wall", "h0", "none", 0.0, felt=2000.0),
        _row(0.0, 0.3, "free", "h0", "none", 0.0),
        _row(0.1, 0.0, "wall", "h0", "none", -30.0, diverged="left the workspace", drift=9.0),
        _row(0.1, 0.3, "free", "h0", "none", -0.002, drift=4e-3),
        _row(0.1, 0.0, "wall", "h1", "none", 0.0, felt=3000.0),
        _row(0.1, 0.0, "wall", "h2", "none", 0.0, felt=5000.0),
        _row(0.1, 0.0, "wall", "h3", "none", -0.5, felt=-9e9),  # active: not counted
        _row(0.1, 0.0, "free", "h1", "none", 0.0, mass=9.5),
        _row(0.1, 0.0, "free", "h2", "none", 0.0, mass=10.5),
        _row(0.1, 0.0, "free", "h3", "none", -0.5, mass=-3.0),  # active: not counted
    ]
    lines = summary(rows, ["none"]).splitlines()
    assert lines[0] == "| method | 2 ms | 100 ms | worst drift [mm] | worst force error [N] |"
    # 4/8 passive at 100 ms, the worst energy -30 J; the diverged run's drift is not counted
    assert lines[2] == "| none | 2/2 | 4/8, -30 J | 4 | 0.25 |"
    # felt: the medians of the passive no-loss runs, the wall's stiffness and free space's mass
    assert lines[6] == "| method | 2 ms | 100 ms |"
    assert lines[8] == "| none | 2000 / – | 4000 / 10, 20 |"


def test_bench_teleop_refuses_an_out_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "f"
    f.write_text("")
    rc = main(["bench-teleop", "--quick", "--out", str(f)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "--out" in err, err


def test_the_recording_shows_mm_and_mj_like_the_haptic_ones(tmp_path):
    """``run --rrd`` on a teleoperation scenario: the master's and the slave's z in mm and the
    energies in mJ (the haptic and profile recordings' units), read back from the file."""
    from hapticsim.views.recording import read_scalars

    rrd = tmp_path / "t.rrd"
    sets = ["--set", "duration=0.4"]
    args = ["run", str(TELEOP), "--po", "none", *sets, "--rrd", str(rrd), "--quiet"]
    assert main([*args, "--out", str(tmp_path / "o")]) == 0
    r = simulate(load_scenario(TELEOP, ["duration=0.4"]), "none")
    assert np.ptp(r.x_m[:, 2]) > 2e-4  # the hand has moved the master (from 0.2 s)
    _, zm = read_scalars(rrd, "/variants/none/position/master")
    _, zs = read_scalars(rrd, "/variants/none/position/slave")
    np.testing.assert_array_equal(zm[:, 0], 1e3 * r.x_m[:, 2])  # mm
    np.testing.assert_array_equal(zs[:, 0], 1e3 * r.x_s[:, 2])
    for name, a in (("E_hand", r.E_hand), ("E_env", r.E_env), ("E_net", r.E_hand - r.E_env)):
        _, e = read_scalars(rrd, f"/variants/none/energy/{name}")
        np.testing.assert_array_equal(e[:, 0], 1e3 * a)  # mJ


def test_the_bench_teleop_block_is_the_shipped_results():
    """README's and docs/teleoperation.md's block is made from docs/bench/teleop.csv, the full
    grid's every run (each condition and method once)."""
    from hapticsim.studies import bench_teleop as bt
    from hapticsim.studies.readme import read_block

    rows = bt.shipped_rows()
    keys = {(r["round_trip_s"], r["loss"], r["environment"], r["hand"], r["method"]) for r in rows}
    assert len(keys) == len(rows) == len(bt.conditions(bt.FULL)) * len(teleop_names())
    assert read_block("bench-teleop") == bt.readme_block()


def test_the_channels_grid_is_bursty_jittered_and_varying_and_its_block_is_shipped():
    """bench-teleop --channels: every condition has bursty loss, jitter and a varying delay on
    top of its round trip (and loads as a scenario); docs/teleoperation.md's block is made from
    docs/bench/teleop_channels.csv, the grid's every run."""
    from hapticsim.scenario import shipped_scenario
    from hapticsim.studies import bench_teleop as bt
    from hapticsim.studies.readme import DOCS, read_block

    conds = bt.conditions(bt.CHANNELS)
    assert len(conds) == 2 * 2 * 2 * 6
    for c in conds:
        assert "teleop.channel.loss_model=bursty" in c.changes
        assert {"teleop.channel.jitter=0.01", "teleop.channel.delay_variation=0.01"} <= set(
            c.changes
        )
    ch = load_scenario(shipped_scenario("teleop_wall_100ms"), list(conds[-1].changes)).teleop
    assert (ch.channel.loss_model, ch.channel.jitter, ch.channel.delay_variation) == (
        "bursty",
        0.01,
        0.01,
    )
    rows = bt.shipped_rows(bt.SHIPPED_CHANNELS)
    keys = {(r["round_trip_s"], r["loss"], r["environment"], r["hand"], r["method"]) for r in rows}
    assert len(keys) == len(rows) == len(conds) * len(teleop_names())
    block = read_block("bench-teleop-channels", DOCS / "teleoperation.md")
    assert block == bt.readme_block(bt.SHIPPED_CHANNELS, bt.CHANNELS)


def test_bench_teleop_quick_and_channels_together_is_one_line(tmp_path, capsys):
    rc = main(["bench-teleop", "--quick", "--channels", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "--channels" in err, err
    assert not (tmp_path / "o").exists()


def teleop_names() -> list[str]:
    from hapticsim.sampled import teleop

    return teleop.names()
