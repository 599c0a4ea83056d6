"""Teleoperation's continuous side: the master (the device and the scripted hand, as
:class:`~hapticsim.continuous.plant.Plant` builds them) and the slave (a device MJCF, by
default the same Excalibur, with no hand) whose tool touches a physical remote environment
simulated by MuJoCo: a horizontal wall (a box under the tool, MuJoCo contact) or free space.
Two MuJoCo models stepped side by side at the same physics step (but for a sample one of them
redoes: event-refined stepping, below); what crosses to the sampled side is each device's
encoder counts and, back, each device's motor command, once a sample.

The remote wall (stated contact parameters; ``teleop.remote`` section; built by
:mod:`.teleop_model`): a frictionless (condim 1) contact between a sphere of radius
``TOOL_RADIUS`` centred on the slave's ``handle`` site and the wall's top face, placed so that
contact starts when the handle's z displacement is ``teleop.remote.position``, meant to be the
Kelvin-Voigt wall ``f = K r + B r'`` (penetration r) of ``teleop.remote.stiffness`` K and
``teleop.remote.damping`` B. MuJoCo's soft constraint (its "Computation" chapter, recalled;
checked here by measurement) gives the active contact the acceleration
``a1 = R/(A+R) a0 + A/(A+R) aref`` with ``aref = -B' v - K' I r``, where A is the contact's
inverse inertia, I its impedance (``solimp`` d, constant here), ``R = (1 - d)/d w`` its
regularisation (w: the tool body's ``body_invweight0``), and, in MuJoCo's direct form ``solref =
(-k', -b')``, ``K' = k'/d²``, ``B' = b'/d``. So the contact force is a spring ``K' I/(A+R)`` and
a damper ``B'/(A+R)`` on the penetration while the other forces on the slave are scaled by
``R/(A+R)``: with ``k' = K d (A + R)`` and ``b' = B d (A + R)`` the spring and the damper are K
and B, and with the default d = 0.001 the scaling is 0.9987 (0.13% of the motor's force lost
in contact) and the static stiffness (K' I/R) 0.13% above K. A larger d makes the contact less
physical: at MuJoCo's usual d = 0.9 the dynamic stiffness is a tenth of the static one and the
slave's own damping is scaled by 0.1 in contact (measured: a slave resting on a 2e4 N/m wall
with 50 N·s/m kept bouncing for seconds). The test measures the static stiffness by pushing
with two forces and the spring energy of a slow press (tests/test_teleop_plant.py).

Ground truth, integrated physics step by physics step (trapezoid rule on the forces at the
step's two ends): ``E_hand`` = the work of the grasp's force on the master's handle (hand ->
device) [J], ``E_env`` = the work of the tool's force on the environment (slave -> wall) [J],
and the exact energies into the sampled two-port at each motor, ``E_motor_m``, ``E_motor_s``
(the held command times the true displacement, eq. 4 on that port) [J]. The teleoperator
(devices, computers, channel) absorbed ``E_hand - E_env`` since t = 0; below zero it generated
energy.

Event-refined stepping (``physics.refine_steps`` > 0, :mod:`.events`): each device takes
``steps_per_sample`` physics steps a sample; a device whose sample holds an event (the master:
a friction regime; the slave: a friction regime or its contact with the wall,
:meth:`.events.EventDetector.state`) stops its coarse pass at the first step that ends in an
event, goes back to its state saved at the sample's start and redoes the sample with
``refine_steps`` steps on its model compiled at that step. The two are decided apart (they
share nothing within a sample). The truth and the energies are booked over the physics steps of
the pass that is kept, exactly as over fixed steps.

The per-step bookkeeping runs on Python floats (positions and forces as triples, as
:mod:`hapticsim.vec` has them): on these 3- and 6-dof models a sample's numpy calls on small
arrays cost more than its MuJoCo calls.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from ..sampled.encoder import Encoder
from ..scenario import Scenario
from ..vec import add, dot, sub
from .events import STATE, EventDetector, refined_scenario
from .plant import Plant
from .teleop_model import build_slave

_CONTACT = int(mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS)
_ZERO = (0.0, 0.0, 0.0)


class TeleopTruth(NamedTuple):
    """Ground truth at a sample (see the module docstring; SI)."""

    x_m: tuple
    x_s: tuple
    F_hand: tuple
    F_env: tuple
    E_hand: float
    E_env: float
    E_motor_m: float
    E_motor_s: float


TELEOP_TRUTH = {
    "x_m": (3,),
    "x_s": (3,),
    "F_hand": (3,),
    "F_env": (3,),
    "E_hand": (),
    "E_env": (),
    "E_motor_m": (),
    "E_motor_s": (),
}


def _joint_adr(m: mujoco.MjModel, prefix: str = "") -> tuple[list[int], list[int]]:
    ids = [m.joint(f"{prefix}{a}").id for a in "xyz"]
    return [int(m.jnt_qposadr[i]) for i in ids], [int(m.jnt_dofadr[i]) for i in ids]


class TeleopPlant:
    """Master and slave stepped together, one sample at a time (the plant interface of
    :mod:`hapticsim.loop`): ``read_encoders() -> (master's counts, slave's counts)``,
    ``apply((tau_m, tau_s))``, ``advance() -> None | reason``, ``truth``, ``columns``."""

    columns = TELEOP_TRUTH

    def __init__(self, scenario: Scenario):
        self.scenario = s = scenario
        self.master = Plant(s)
        self.slave_model = build_slave(s)
        self.slave_data = mujoco.MjData(self.slave_model)
        self.encoder_s = Encoder(s.encoder.resolution)
        self.steps = s.steps_per_sample
        lay = self.master.layout
        self._mq, self._mv = list(lay.dev_qadr), list(lay.dev_vadr)
        self._hq, self._hv = list(lay.hand_qadr), list(lay.hand_vadr)
        mm = self.master.model
        self._k1 = mm.tendon_stiffness[list(lay.grasp)].tolist() if lay.grasp else [0.0] * 3
        self._b1 = mm.tendon_damping[list(lay.grasp)].tolist() if lay.grasp else [0.0] * 3
        self._sq, self._sv = _joint_adr(self.slave_model)
        self._smotor = [self.slave_model.actuator(f"motor_{a}").id for a in "xyz"]
        self._limit = s.device.workspace
        self.models = [mm, self.slave_model]
        # Event-refined stepping (module docstring): the master's refined model and detector
        # are its Plant's (it builds them for physics.refine_steps), the slave's built here.
        self.refine = s.physics.refine_steps
        if self.refine:
            self.fine_models = (self.master.fine_model, build_slave(refined_scenario(s)))
            self.detectors = (
                self.master.detector,
                EventDetector.of(self.slave_model, s, contacts=True),
            )
            self._saved = [np.empty(mujoco.mj_stateSize(m, STATE)) for m in self.models]
        self.reset()

    def reset(self) -> None:
        self.master.reset()
        m, d = self.slave_model, self.slave_data
        mujoco.mj_resetData(m, d)
        mujoco.mj_forward(m, d)
        self._k = 0
        self._tm = self._ts = (0.0, 0.0, 0.0)
        self._energy = [0.0, 0.0, 0.0, 0.0]
        dm = self.master.data
        self._views = (dm.qpos, dm.qvel, self.slave_data.qpos)
        wall = self.scenario.teleop.remote
        self._above = wall.position if wall.type == "wall" else -math.inf
        self._xm, self._fh = self._master_now()
        self._xs = self._slave_x()
        touching = not self._xs[2] > self._above
        self._fe = self._env_force() if touching else _ZERO
        self.truth = self._truth()
        self.refined = [0, 0]  # samples redone since the reset: master's, slave's
        self.redone_at: tuple[list[int], list[int]] = ([], [])  # their indices k ([t_k, t_k+1))
        if self.refine:
            mdet, sdet = self.detectors
            self._start = [mdet.state(dm, False), sdet.state(self.slave_data, touching)]

    # --- instruments (floats: the per-step bookkeeping of a pass) ---------------------------

    def _master_now(self) -> tuple[tuple, tuple]:
        """The master handle's displacement [m] and the grasp's force on it [N] now (per axis
        k1 (y - x) + b1 (y' - x'), the grasp's spring and damper; zero without a hand)."""
        q = self._views[0].tolist()
        mq = self._mq
        x = (q[mq[0]], q[mq[1]], q[mq[2]])
        hq = self._hq
        if not hq:
            return x, _ZERO
        v = self._views[1].tolist()
        k1, b1, hv, mv = self._k1, self._b1, self._hv, self._mv
        f = (
            k1[0] * (q[hq[0]] - x[0]) + b1[0] * (v[hv[0]] - v[mv[0]]),
            k1[1] * (q[hq[1]] - x[1]) + b1[1] * (v[hv[1]] - v[mv[1]]),
            k1[2] * (q[hq[2]] - x[2]) + b1[2] * (v[hv[2]] - v[mv[2]]),
        )
        return x, f

    def _slave_x(self) -> tuple:
        """The slave handle's displacement [m] now."""
        q = self._views[2].tolist()
        a, b, c = self._sq
        return (q[a], q[b], q[c])

    def _env_force(self) -> tuple:
        """The tool's force on the environment [N]: minus the wall's contact force on the
        slave's joints (J^T f over the contact rows), at the current state. One contact row
        (the tool's sphere on the face) is J f, the same single rounding as J^T f."""
        d = self.slave_data
        types = d.efc_type.tolist()
        n = types.count(_CONTACT)
        if n == 0:
            return _ZERO
        nv = self.slave_model.nv
        if n == 1:
            r = types.index(_CONTACT)
            f = d.efc_force.item(r)
            J = d.efc_J.tolist()
            a, b, c = self._sv
            return (-(J[r * nv + a] * f), -(J[r * nv + b] * f), -(J[r * nv + c] * f))
        rows = [i for i, t in enumerate(types) if t == _CONTACT]
        q = (d.efc_J.reshape(-1, nv)[rows].T @ d.efc_force[rows]).tolist()
        return tuple(-q[a] for a in self._sv)

    def _truth(self) -> TeleopTruth:
        """The truth at the current state, from what :meth:`advance` (or :meth:`reset`) last
        computed at it (``_fe`` is zero while the tool is clear)."""
        e = self._energy
        return TeleopTruth(self._xm, self._xs, self._fh, self._fe, e[0], e[1], e[2], e[3])

    # --- the devices' boundaries -------------------------------------------------------------

    def read_encoders(self) -> tuple:
        return (
            self.master.encoder.counts(self.truth.x_m),
            self.encoder_s.counts(self.truth.x_s),
        )

    def apply(self, command: tuple) -> None:
        tm, ts = command
        self._tm = tm = (float(tm[0]), float(tm[1]), float(tm[2]))
        self._ts = ts = (float(ts[0]), float(ts[1]), float(ts[2]))
        self.master.apply(tm)
        ctrl, (a, b, c) = self.slave_data.ctrl, self._smotor
        ctrl[a], ctrl[b], ctrl[c] = ts

    def _master_pass(self, m: mujoco.MjModel, n: int, track: bool) -> tuple | None:
        """``n`` physics steps of the master on model ``m``: ``(x, F_hand, 2 E_hand)`` at the
        end (the work of the grasp over the pass by the trapezoid rule on each step's ends,
        times 2); with ``track``, None as soon as a step ends in an event state different from
        the sample's start's (:mod:`.events`: the pass is then redone, its sums unused)."""
        dm = self.master.data
        step = mujoco.mj_step
        state, start = (self.detectors[0].state, self._start[0]) if track else (None, None)
        x0, f0 = self._xm, self._fh
        w = 0.0
        for _ in range(n):
            step(m, dm)
            if track and state(dm, False) != start:
                return None
            x1, f1 = self._master_now()
            w += dot(add(f0, f1), sub(x1, x0))
            x0, f0 = x1, f1
        return x0, f0, w

    def _slave_pass(self, m: mujoco.MjModel, n: int, track: bool) -> tuple | None:
        """``n`` physics steps of the slave on model ``m``: ``(x, F_env, 2 E_env, touching)``
        at the end, as :meth:`_master_pass` (the contact evaluated, ``mj_forward``, after each
        step that ends at or below the wall's face: the force there, and the contact rows the
        detector reads)."""
        ds = self.slave_data
        above = self._above
        step, forward = mujoco.mj_step, mujoco.mj_forward
        state, start = (self.detectors[1].state, self._start[1]) if track else (None, None)
        x0, f0 = self._xs, self._fe
        w = 0.0
        touching = False
        for _ in range(n):
            step(m, ds)
            x1 = self._slave_x()
            touching = not x1[2] > above  # clear of the wall's (horizontal) face, or not
            if touching:
                forward(m, ds)  # the contact force at the new state
                f1 = self._env_force()
            else:
                f1 = _ZERO
            if track and state(ds, touching) != start:
                return None
            w += dot(add(f0, f1), sub(x1, x0))
            x0, f0 = x1, f1
        return x0, f0, w, touching

    def _refined(self, which: int, m: mujoco.MjModel, d: mujoco.MjData, run) -> tuple:
        """One device's sample by event-refined stepping: the coarse pass (``run(model, n,
        track)``, None if it held an event); if it held one, back to the saved state and redone
        on the refined model. Returns the kept pass's result."""
        saved = self._saved[which]
        mujoco.mj_getState(m, d, saved, STATE)
        out = run(m, self.steps, True)
        if out is not None:
            return out  # no event: the start's state is the end's
        mujoco.mj_setState(m, d, saved, STATE)
        out = run(self.fine_models[which], self.refine, False)
        self.refined[which] += 1
        self.redone_at[which].append(self._k - 1)  # advance() counted this sample already
        touching = out[3] if which else False
        self._start[which] = self.detectors[which].state(d, touching)
        return out

    def advance(self) -> str | None:
        """One sample of both devices, physics step by physics step (the energies).

        The two models share nothing within a sample (each holds its command), so the master
        takes its physics steps, then the slave takes its: the same MuJoCo calls on the same
        data as stepping them in turn. Each pass books its energies step by step in floats
        (the trapezoid rule, each dot product summed x, y, z in order: the same floats on every
        machine); refining, each device's pass may be redone (module docstring) and the sums
        of the pass kept are booked."""
        pm = self.master
        mm, dm = pm.model, pm.data
        ms, ds = self.slave_model, self.slave_data
        if self._k in pm._arm_schedule:
            v = pm._arm_schedule[self._k]
            for i, a in enumerate(pm.layout.arm):
                dm.ctrl[a] = v[i]
        self._k += 1
        if self.refine:
            xm, fh, wh = self._refined(0, mm, dm, self._master_pass)
            xs, fe, we, _ = self._refined(1, ms, ds, self._slave_pass)
        else:
            xm, fh, wh = self._master_pass(mm, self.steps, False)
            xs, fe, we, _ = self._slave_pass(ms, self.steps, False)
        e = self._energy
        e[0] += 0.5 * wh
        e[1] += 0.5 * we
        e[2] -= dot(self._tm, sub(xm, self._xm))
        e[3] -= dot(self._ts, sub(xs, self._xs))
        self._xm, self._fh, self._xs, self._fe = xm, fh, xs, fe
        # keep the master Plant's own truth current (its encoders read it)
        pm.truth = type(pm.truth)(xm, pm.truth.energy, pm.truth.energy_min)
        self.truth = self._truth()
        lim = self._limit
        for name, x in (("master", xm), ("slave", xs)):
            if max(abs(x[0]), abs(x[1]), abs(x[2])) < lim:  # False for a NaN too: say which
                continue
            t = dm.time
            if not all(math.isfinite(c) for c in x):
                return f"the {name}'s state became non-finite at t = {t:.4f} s"
            return f"the {name}'s handle left the workspace (|x| > {lim:g} m) at t = {t:.4f} s"
        return None
