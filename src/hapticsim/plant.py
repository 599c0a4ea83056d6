"""The continuous-time side: the device and the hand in MuJoCo, the motors' zero-order hold, the
encoders, and the ground-truth energy meter at the VE port.

What crosses to the sampled side is exactly what crosses on the real device: encoder counts out
(:meth:`Plant.read_encoders`), motor commands in (:meth:`Plant.apply`), once per sample. The
ground truth (true positions, the exact continuous energy into the VE port and its minimum inside
each sample, Section IV of the seed paper) is kept here for analysis and never handed to the VE.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from .encoder import Encoder
from .hand import AXES, SetpointScript, add_hand, balanced_hand_position
from .scenario import Scenario, ScenarioError

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


_BAD_STATE = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def models_dir() -> Path:
    """The shipped MJCF folder: inside an installed wheel, or ``models/`` of a source checkout."""
    packaged = Path(str(resources.files("hapticsim"))) / "models"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "models"


def resolve_model(s: Scenario) -> Path:
    """``device.model``: absolute, relative to the scenario file, or a shipped model name."""
    p = Path(s.device.model)
    candidates = [p] if p.is_absolute() else [Path(s.source).parent / p, models_dir() / p]
    for c in candidates:
        if c.is_file():
            return c
    raise ScenarioError(
        f"{s.source}: device.model: no MJCF file {s.device.model!r} (looked in "
        f"{', '.join(str(c.parent) for c in candidates)})"
    )


def build_model(s: Scenario) -> mujoco.MjModel:
    """Compile the device (with the scenario's overrides) and, if enabled, the hand, placed at
    the handle's home position."""
    spec = mujoco.MjSpec.from_file(str(resolve_model(s)))
    spec.option.timestep = s.physics.timestep
    spec.option.integrator = _INTEGRATORS[s.physics.integrator]
    for axis in AXES:
        j = spec.joint(axis)
        if j is None:
            raise ScenarioError(f"{s.source}: device.model: the MJCF has no slide joint {axis!r}")
        if s.device.damping is not None:
            j.damping = [s.device.damping, 0.0, 0.0]
        if s.device.frictionloss is not None:
            j.frictionloss = s.device.frictionloss
        if s.device.armature is not None:
            j.armature = s.device.armature
    for axis in AXES:
        motor = spec.actuator(f"motor_{axis}")
        motor.ctrlrange = [-s.device.force_limit, s.device.force_limit]
    if not s.hand.enabled:
        return spec.compile()
    add_hand(spec, s.hand)
    model = spec.compile()
    # The hand's joints are relative to its body, which only sets where it is drawn.
    model.body_pos[model.body("hand").id] = handle_home(model)
    return model


def handle_home(model: mujoco.MjModel) -> np.ndarray:
    """World position of the handle site with every joint at 0 [m] (the VE frame's origin)."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    return d.site("handle").xpos.copy()


class Truth(NamedTuple):
    """Ground truth at the end of a sample: true handle position [m], the exact energy into the
    VE port since t = 0 (eq. 4 with true positions) [J], and the minimum of that energy over
    the sample interval just ended, physics step by physics step [J]. (A NamedTuple: one is
    made every sample, and a frozen dataclass costs several times more to build.)"""

    x: tuple[float, float, float]
    energy: float
    energy_min: float


class Plant:
    """The device, the hand and their instruments, stepped one VE sample at a time.

    Attributes:
        model, data: the MuJoCo model and state (continuous side only).
        encoder: the device's encoders.
        steps: physics steps per VE sample; the motor command is held over all of them (ZOH).
        truth: the :class:`Truth` at the current sample.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.model = build_model(scenario)
        self.data = mujoco.MjData(self.model)
        self.encoder = Encoder(scenario.encoder.resolution)
        self.steps = scenario.steps_per_sample
        m = self.model
        self._dev_qadr = [int(m.jnt_qposadr[m.joint(a).id]) for a in AXES]
        self._dev_vadr = [int(m.jnt_dofadr[m.joint(a).id]) for a in AXES]
        self._motor = [m.actuator(f"motor_{a}").id for a in AXES]
        self.home = handle_home(m)
        self._limit = scenario.device.workspace
        if scenario.hand.enabled:
            self._hand_qadr = [int(m.jnt_qposadr[m.joint(f"hand_{a}").id]) for a in AXES]
            self._hand_vadr = [int(m.jnt_dofadr[m.joint(f"hand_{a}").id]) for a in AXES]
            self._arm = [m.actuator(f"arm_{a}").id for a in AXES]
            self.script = SetpointScript.from_config(scenario.hand, scenario.initial.position)
            vel = self.script.sample_velocities(scenario.sample_period, scenario.num_samples)
            # The set-point velocity changes only in the samples around a waypoint: keep those.
            changed = np.any(np.diff(vel, axis=0, prepend=np.nan) != 0.0, axis=1)
            self._arm_schedule = {int(k): tuple(vel[k]) for k in np.flatnonzero(changed)}
        self.reset()

    # --- state -------------------------------------------------------------------------------

    def reset(self) -> None:
        """The scenario's initial state: handle at ``initial.position`` moving at
        ``initial.velocity``, the hand moving with it where its springs balance."""
        s, m, d = self.scenario, self.model, self.data
        mujoco.mj_resetData(m, d)
        x0 = np.asarray(s.initial.position, dtype=float)
        v0 = np.asarray(s.initial.velocity, dtype=float)
        d.qpos[self._dev_qadr] = x0
        d.qvel[self._dev_vadr] = v0
        if s.hand.enabled:
            s0 = self.script.position(0.0)
            d.qpos[self._hand_qadr] = balanced_hand_position(s.hand, x0, v0, s0)
            d.qvel[self._hand_vadr] = v0
            for i, a in enumerate(self._arm):
                d.act[m.actuator_actadr[a]] = s0[i]
        mujoco.mj_forward(m, d)
        self._k = 0
        self._f = (0.0, 0.0, 0.0)
        q = d.qpos
        self.truth = Truth(tuple(float(q[i]) for i in self._dev_qadr), 0.0, 0.0)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    # --- the device's boundary ---------------------------------------------------------------

    def read_encoders(self) -> tuple:
        """Encoder counts of the three axes (see :class:`~hapticsim.encoder.Encoder`)."""
        return self.encoder.counts(self.truth.x)

    def apply(self, command: tuple[float, float, float]) -> None:
        """Motor forces [N] on the axes, held until the next sample (ZOH). The sampled side
        saturates its commands at the device limit; MuJoCo's ctrlrange is the same limit."""
        ctrl = self.data.ctrl
        for i, a in enumerate(self._motor):
            ctrl[a] = command[i]
        # Force the device exerts on the VE port: minus what the motors exert on the device.
        self._f = (-command[0], -command[1], -command[2])

    def advance(self) -> str | None:
        """Step one sample of physics. Returns None, or why the run diverged."""
        m, d = self.model, self.data
        t_start = d.time
        if self.scenario.hand.enabled and self._k in self._arm_schedule:
            v = self._arm_schedule[self._k]
            for i, a in enumerate(self._arm):
                d.ctrl[a] = v[i]
        self._k += 1
        x = self.truth.x
        f0, f1, f2 = self._f
        ix, iy, iz = self._dev_qadr
        item = d.qpos.item
        step = mujoco.mj_step
        loaded = [i for i, f in enumerate(self._f) if f != 0.0]
        if not loaded:
            mujoco.mj_step(m, d, nstep=self.steps)
            dip = 0.0
        elif len(loaded) == 1:
            # One loaded axis (e.g. a wall whose normal is a device axis): the port energy
            # f q is lowest where q is at an extreme, so track the extremes of q.
            i = loaded[0]
            adr, f, lo = self._dev_qadr[i], self._f[i], x[i]
            hi = lo
            for _ in range(self.steps):
                step(m, d)
                v = item(adr)
                if v < lo:
                    lo = v
                elif v > hi:
                    hi = v
            dip = f * ((lo if f > 0.0 else hi) - x[i])
        else:
            # Step by step to catch energy the port gives out and takes back inside a sample.
            e_start = f0 * x[0] + f1 * x[1] + f2 * x[2]
            e_low = e_start
            for _ in range(self.steps):
                step(m, d)
                e = f0 * item(ix) + f1 * item(iy) + f2 * item(iz)
                if e < e_low:
                    e_low = e
            dip = e_low - e_start
        x_new = (item(ix), item(iy), item(iz))
        gain = f0 * (x_new[0] - x[0]) + f1 * (x_new[1] - x[1]) + f2 * (x_new[2] - x[2])
        x = x_new
        energy = self.truth.energy
        self.truth = Truth(x, energy + gain, energy + dip)
        lim = self._limit
        if not (abs(x[0]) < lim and abs(x[1]) < lim and abs(x[2]) < lim):
            if not all(np.isfinite(x)):
                return f"the state became non-finite at t = {d.time:.4f} s"
            return f"the handle left the workspace (|x| > {lim:g} m) at t = {d.time:.4f} s"
        if d.time <= t_start:
            # MuJoCo resets the state (and the clock) when it meets a bad qpos/qvel/qacc.
            bad = [w.name[10:].lower() for w in _BAD_STATE if d.warning[w].number]
            return (
                f"MuJoCo found a bad {'/'.join(bad) or 'state'} (numerical instability) and "
                f"reset the simulation, in the sample after t = {t_start:.4f} s"
            )
        return None
