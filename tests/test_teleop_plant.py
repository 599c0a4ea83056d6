"""Teleoperation's continuous side (hapticsim.continuous.teleop_plant): the remote wall's
stiffness measured by pushing the slave with two motor forces, its contact force against the
motor at rest, the energy into the wall against its spring energy, and the hand's force on the
master against the motor it holds still."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hapticsim.continuous.teleop_plant import TeleopPlant
from hapticsim.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def frictionless(tmp_path_factory) -> Path:
    """The shipped Excalibur with no Coulomb friction (a static test then has one answer)."""
    text = (
        (ROOT / "models" / "excalibur.xml")
        .read_text()
        .replace('frictionloss="0.8"', 'frictionloss="0"')
    )
    p = tmp_path_factory.mktemp("mjcf") / "excalibur_nofriction.xml"
    p.write_text(text)
    return p


def _plant(model: Path, hand: bool = False, **remote) -> TeleopPlant:
    raw = {
        "name": "tp",
        "system": "teleoperation",
        "duration": 2.0,
        "device": {"frictionloss": 0.0},
        "hand": {"enabled": hand},
        "teleop": {
            "slave_model": str(model),
            "remote": {"type": "wall", "position": -0.0002, **remote},
        },
    }
    return TeleopPlant(scenario_from_dict(raw))


def _hold(p: TeleopPlant, tau_m: tuple, tau_s: tuple, samples: int) -> None:
    for _ in range(samples):
        p.apply((tau_m, tau_s))
        assert p.advance() is None


def test_the_wall_has_its_stated_static_stiffness(frictionless):
    # damping 0.6 of critical on the 1.7 kg axis: the static state within 0.2 s
    _stiffness(frictionless, 1e5, 500.0, 200)


def test_a_soft_wall_has_its_stated_static_stiffness(frictionless):
    _stiffness(frictionless, 2e4, 50.0, 900)


def test_a_soft_object_has_its_stated_static_stiffness(frictionless):
    # a soft object (1 kN/m, of the order of soft tissue; assumed): 5 and 15 mm deep at rest
    _stiffness(frictionless, 1e3, 50.0, 1500)


def _stiffness(frictionless, stiffness, damping, samples):
    p = _plant(frictionless, stiffness=stiffness, damping=damping)
    zero = (0.0, 0.0, 0.0)
    _hold(p, zero, (0.0, 0.0, -5.0), samples)
    z1, f1 = p.truth.x_s[2], p.truth.F_env[2]
    _hold(p, zero, (0.0, 0.0, -15.0), samples)
    z2, f2 = p.truth.x_s[2], p.truth.F_env[2]
    assert z1 < -0.0002 and z2 < z1  # in contact, deeper
    # at rest the tool pushes the wall with the motor's force (the instrument's sign)
    assert f1 == pytest.approx(-5.0, rel=1e-3)
    assert f2 == pytest.approx(-15.0, rel=1e-3)
    assert (-15.0 + 5.0) / (z2 - z1) == pytest.approx(stiffness, rel=0.01)


def test_energy_into_the_wall_is_its_spring_energy_in_a_slow_press(frictionless):
    K = 1e5
    p = _plant(frictionless, stiffness=K, damping=50.0)
    zero = (0.0, 0.0, 0.0)
    _hold(p, zero, (0.0, 0.0, -0.5), 400)  # rest on the wall
    e0, f0 = p.truth.E_env, 0.5
    for k in range(1000):  # ramp to 20 N over 1 s (quasi-static: the damper takes ~1e-7 J)
        _hold(p, zero, (0.0, 0.0, -0.5 - 19.5 * (k + 1) / 1000), 1)
    _hold(p, zero, (0.0, 0.0, -20.0), 300)
    expected = (20.0**2 - f0**2) / (2 * K)  # the spring's energy from 0.5 N to 20 N
    assert p.truth.E_env - e0 == pytest.approx(expected, rel=0.02)


def test_the_hands_force_on_the_master_balances_the_motor_at_rest(frictionless):
    p = _plant(frictionless, hand=True)
    _hold(p, (0.0, 0.0, 3.0), (0.0, 0.0, 0.0), 3000)
    # the hand holds the master against the motor's +3 N (its set-point stays at home; the
    # hand and device settle slowly: 5e-4 N is left after 2.5 s)
    assert p.truth.F_hand == pytest.approx((0.0, 0.0, -3.0), abs=2e-3)
    assert np.all(np.isfinite(p.truth.x_m))


def test_the_energies_are_the_trapezoid_rule_over_the_physics_steps(frictionless):
    """E_hand and E_env grow each sample by the trapezoid rule over its physics steps, here
    recomputed apart with numpy: a probe replays each sample of both models from the plant's
    saved state (10 steps a sample, 3-D commands so every axis carries power, the slave pressed
    into the wall), reads each step's states, forms the grasp's force from the tendons' k and b
    and the wall's as -J^T f over the contact rows, and sums. The probe's end state must be the
    plant's, bit for bit (the same MuJoCo calls)."""
    import mujoco

    raw = {
        "name": "tp",
        "system": "teleoperation",
        "duration": 1.0,
        "physics": {"steps_per_sample": 10, "refine_steps": 0},
        "teleop": {"slave_model": str(frictionless), "remote": {"position": -0.0002}},
    }
    p = TeleopPlant(scenario_from_dict(raw))
    pm = p.master
    models = (pm.model, p.slave_model)
    datas = (pm.data, p.slave_data)
    probes = [mujoco.MjData(m) for m in models]
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    saved = [np.empty(mujoco.mj_stateSize(m, spec)) for m in models]
    lay = pm.layout
    grasp = list(lay.grasp)
    k1, b1 = pm.model.tendon_stiffness[grasp], pm.model.tendon_damping[grasp]
    mq, mv, hq, hv = (list(a) for a in (lay.dev_qadr, lay.dev_vadr, lay.hand_qadr, lay.hand_vadr))
    sq = [p.slave_model.jnt_qposadr[p.slave_model.joint(a).id] for a in "xyz"]
    sv = [p.slave_model.jnt_dofadr[p.slave_model.joint(a).id] for a in "xyz"]
    contact = mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS
    rng = np.random.default_rng(2)
    checked = 0
    # each sample's first row is the last one's end (a second mj_forward at a restored state
    # need not give the same contact force: the solver's warm start is not the state's)
    ends = [(np.array(p.truth.F_hand), np.array(p.truth.x_m))]
    ends.append((np.array(p.truth.F_env), np.array(p.truth.x_s)))
    for _ in range(300):
        tm = tuple(rng.normal(0.0, 2.0, 3))
        ts = (*rng.normal(0.0, 1.0, 2), -8.0 + rng.normal(0.0, 1.0))
        p.apply((tm, ts))
        for m, d, sv_ in zip(models, datas, saved, strict=True):
            mujoco.mj_getState(m, d, sv_, spec)
        e0 = (p.truth.E_hand, p.truth.E_env)
        assert p.advance() is None
        work = []
        for i, (m, d, q) in enumerate(zip(models, datas, probes, strict=True)):
            mujoco.mj_setState(m, q, saved[i], spec)
            q.ctrl[:] = d.ctrl  # the arm's set-point velocity the plant applied this sample
            per_step = [ends[i]]
            for _ in range(10):
                mujoco.mj_step(m, q)
                if i == 0:
                    x = q.qpos[mq].copy()
                    f = k1 * (q.qpos[hq] - x) + b1 * (q.qvel[hv] - q.qvel[mv])
                else:
                    x = q.qpos[sq].copy()
                    f = np.zeros(3)
                    if x[2] <= -0.0002:  # on the wall: its contact at this state
                        mujoco.mj_forward(m, q)
                        on = q.efc_type == contact
                        f = -(q.efc_J.reshape(-1, m.nv)[on].T @ q.efc_force[on])[sv]
                per_step.append((f, x))
            ends[i] = per_step[-1]
            F = np.array([a for a, _ in per_step])
            X = np.array([b for _, b in per_step])
            work.append(0.5 * np.sum(np.einsum("ij,ij->i", F[:-1] + F[1:], np.diff(X, axis=0))))
            assert q.qpos.tolist() == d.qpos.tolist() and q.qvel.tolist() == d.qvel.tolist()
        de = (p.truth.E_hand - e0[0], p.truth.E_env - e0[1])
        assert de[0] == pytest.approx(work[0], rel=1e-12, abs=1e-18)
        assert de[1] == pytest.approx(work[1], rel=1e-12, abs=1e-18)
        checked += work[1] != 0.0
    assert checked > 200  # the slave was in contact, the wall's work booked
