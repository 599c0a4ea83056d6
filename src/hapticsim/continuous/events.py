"""Event-refined stepping of the continuous side (``physics.refine_steps``): the event detector
and the refined sample's model, shared by :class:`~hapticsim.continuous.plant.Plant` and
:class:`~hapticsim.continuous.plant.BatchPlant`.

Each sample is stepped with ``steps_per_sample`` physics steps; a sample whose interval holds
an event is redone from its saved state (the whole ``mjSTATE_INTEGRATION`` state: time, qpos,
qvel, act, history, plugin state, the inputs (ctrl ...) and the solver's warm start, so that the
redo is exactly a run of that sample on the refined model) with ``refine_steps`` physics steps
of ``T / refine_steps``, on a model compiled from the same scenario with that step
(:func:`refined_scenario`; the friction rows' reference time constant follows the step, as
``physics.friction: coulomb`` sets it). MuJoCo stays the plant: both passes are ``mj_step``.

**The detector, and why it is complete.** Between events the plant is smooth: linear springs and
dampers, the motor force held over the sample (ZOH) and the arm's set-point velocity held over
it, which rk4 integrates to fourth order (the friction-off trajectory at 1 or 2 steps a sample
is within 2e-4 µm of the exact solution: the accuracy-cost table). The only non-smooth elements
MuJoCo adds are its constraint rows. On a supported model (:meth:`EventDetector.of`: no
contacts, joint or tendon limits, equality constraints or tendon friction) the rows are exactly
one friction row per frictional dof (``dof_frictionloss > 0``), so the row set never changes and
the joint-space constraint force of a frictional dof is its friction row's force. Its regime
(:func:`regime`) is then one of: stuck (|f| below the Coulomb level), sliding up or down (f
saturated at ∓ the level, MuJoCo's LINEARNEG/LINEARPOS states: the friction opposes the
velocity) or an inconsistent pair (saturated along the velocity, or at zero velocity: a
reversal in progress). A velocity reversal of a sliding dof changes the sign of the saturated
force, a stick/slip change changes saturation, so every event of a frictional dof changes its
regime. The detector evaluates the regime of every frictional dof after every physics step (the
force of the step's last evaluation, the velocity of its end) and flags a sample if any of them
differs from the regime at the sample's start (the end of the previous sample). What it cannot
see is an excursion that starts and ends between two consecutive physics steps of the coarse
pass (shorter than T / steps_per_sample); the coarse integration itself did not resolve such an
excursion either, and the refined pass resolves events to T / refine_steps as an all-refined run
would. The wall is virtual: its force is computed by the sampled side and held over the sample,
so its contact state changes only at sample instants, where rk4 integrates the new held force
exactly; the hand holds the handle through springs (the grasp tendon), not a contact. A model
outside this (contacts, limits, equality constraints, tendon friction) is refused, not half
detected.

**With contacts: the teleoperation slave** (:meth:`EventDetector.of` with ``contacts=True``,
:meth:`EventDetector.state`; :class:`~hapticsim.continuous.teleop_plant.TeleopPlant`). The
slave's tool touches the remote wall through a MuJoCo contact; the master is the device and the
hand above (no contacts). A contact adds rows after the friction rows (MuJoCo orders the rows
equality, friction, limits, contacts: recalled from its documentation, checked on the slave by
tests/test_teleop_events.py; equality and limit rows are refused here), so the
friction rows stay rows 0 .. n-1 in dof order, whatever the contacts, and the detector reads
each frictional dof's regime from its own row's force (``efc_force``; on a contact-free model
that is exactly ``qfrc_constraint`` of the dof: the row's Jacobian is the unit vector, and it is
what :meth:`regimes` reads) instead of the joint's constraint force, which now includes the
contact's. The contacts it accepts are the ones whose force is linear while active: frictionless
(``geom_condim`` 1: one normal row, no cone and hence no stick/slip of its own), a constant
impedance (``solimp`` dmin = dmax: the impedance does not vary with the penetration) and a
direct ``solref`` (negative: stiffness and damping, independent of the physics step, so that
the refined model has the same contact); MuJoCo's soft constraint then makes an active row's
force a linear spring and damper on the penetration plus a constant fraction of the other
forces (:mod:`.teleop_plant`'s docstring), smooth while the row stays active. Such a row's only
events are that it appears or disappears (the tool reaches or leaves the face: the set of
contact rows changes) and that it switches between active (``QUADRATIC``) and ``SATISFIED``
(the spring and damper would pull: the row's force is clamped to zero). So the contact state
(the ``efc_state`` of every contact row, in row order: its length is the row set, which
identifies it because one pair of geoms at most can touch, the tool's sphere and the wall's
face, one contact point) together with the friction regimes changes at every event of the
slave; the detector compares it, after every
physics step, with its value at the sample's start, as for friction. The state after a step is
the one at the step's end: the plant evaluates the contact (``mj_forward``) after every step
that ends with the tool at or below the face (it books the force there anyway) and the contact
state of a step that ends above it is empty (no row: the margin is 0). The same caveat holds: a
touch, a release or a pull shorter than one coarse step is not seen. Refused, one line naming
``physics.refine_steps``: explicit contact pairs, more than one pair of geoms that can touch
(their rows could trade places unseen), a collidable geom with friction (condim > 1),
a varying impedance or a time-constant ``solref``, flexes, and the limits, equality constraints
and tendon friction as above.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from ..scenario import Scenario, ScenarioError

STATE = int(mujoco.mjtState.mjSTATE_INTEGRATION)
"""The saved state of a redone sample: everything ``mj_step`` reads (incl. the warm start).
An int, not the enum: the bindings convert an enum argument at ~2 µs a call (measured), a
third of ``mj_getState``'s cost on these models."""


def regime(f, v, floss):
    """The friction regime of a frictional dof from its constraint force ``f`` [N], velocity
    ``v`` [m/s] and Coulomb level ``floss`` [N] (> 0): 0 stuck (|f| < floss); else
    ``±2 + sign(v)`` with the sign of f: -1 sliding up, +1 sliding down (the force opposes the
    velocity), ±2 saturated at zero velocity, ±3 saturated along the velocity. Floats give an
    int (the single plant's per-step fast path); arrays give an int8 array (the batch's),
    element for element the same value (a NaN force counts as stuck, a NaN velocity as 0)."""
    if isinstance(f, float):
        if not (f >= floss or f <= -floss):
            return 0
        return (2 if f > 0.0 else -2) + (v > 0.0) - (v < 0.0)
    f, v = np.asarray(f), np.asarray(v)
    code = np.where(f > 0.0, 2, -2) + (v > 0.0).astype(np.int8) - (v < 0.0).astype(np.int8)
    return np.where(np.abs(f) >= floss, code, 0).astype(np.int8)


def holds_event(start, after_steps) -> np.ndarray:
    """Which samples hold an event: ``start`` (B, n_dof) the regimes at each sample's start,
    ``after_steps`` (B, steps, n_dof) after each physics step; (B,) bool, True where any
    regime differs from the start's (a change and its return inside the sample counts)."""
    start, after = np.asarray(start), np.asarray(after_steps)
    return np.any(after != start[:, None, :], axis=(1, 2))


@dataclass(frozen=True)
class EventDetector:
    """The frictional dofs of a compiled model (velocity and constraint-force addresses) and
    their Coulomb levels [N]; ``contacts``: whether the model's contact rows are read too (the
    teleoperation slave, :meth:`state`)."""

    dofs: tuple[int, ...]
    floss: tuple[float, ...]
    contacts: bool = False

    @classmethod
    def of(cls, m: mujoco.MjModel, s: Scenario, contacts: bool = False) -> EventDetector:
        """The detector of a compiled model; a model whose constraint rows it does not read
        (contacts, unless ``contacts`` and they are the linear ones of the module docstring;
        limits, equality constraints, tendon friction) is one line naming
        ``physics.refine_steps``."""
        disabled = m.opt.disableflags
        found = []
        if m.ngeom and not disabled & mujoco.mjtDisableBit.mjDSBL_CONTACT:
            if not contacts:
                found.append("contacts")
            else:
                found.extend(_unread_contacts(m))
        if not disabled & mujoco.mjtDisableBit.mjDSBL_LIMIT and (
            m.jnt_limited.any() or m.tendon_limited.any()
        ):
            found.append("joint or tendon limits")
        if m.neq and not disabled & mujoco.mjtDisableBit.mjDSBL_EQUALITY:
            found.append("equality constraints")
        if m.ntendon and (m.tendon_frictionloss > 0).any():
            found.append("tendon friction")
        if found:
            raise ScenarioError(
                f"{s.source}: physics.refine_steps: the compiled model has "
                f"{', '.join(found)}, whose events the detector does not read; give 0"
            )
        dofs = tuple(int(i) for i in np.flatnonzero(m.dof_frictionloss > 0))
        return cls(dofs, tuple(float(m.dof_frictionloss[i]) for i in dofs), contacts)

    def regimes(self, qfrc_constraint: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Regimes (..., n_dof) from (..., nv) constraint forces and velocities."""
        idx = list(self.dofs)
        return regime(qfrc_constraint[..., idx], qvel[..., idx], np.asarray(self.floss))

    def state(self, d: mujoco.MjData, touching: bool) -> tuple:
        """The event state of one data now (module docstring: compared with the sample's
        start's): the regime of each frictional dof from its friction row's force (rows 0 ..
        n-1) and its velocity, and, with ``contacts``, the ``efc_state`` of every contact row
        (the rows after the friction rows) if ``touching`` (the caller evaluated the contact at
        this state), else none (the tool is clear of every face)."""
        f, v = d.efc_force.tolist(), d.qvel.tolist()
        r = tuple(
            [
                regime(f[i], v[a], fl)
                for i, (a, fl) in enumerate(zip(self.dofs, self.floss, strict=True))
            ]
        )
        if not (self.contacts and touching):
            return r, ()
        return r, tuple(d.efc_state[len(self.dofs) :].tolist())


def _unread_contacts(m: mujoco.MjModel) -> list[str]:
    """What of a model's contacts the detector does not read (module docstring)."""
    found = []
    if m.npair:
        found.append("explicit contact pairs")
    if m.nflex:
        found.append("flexes")
    live = np.flatnonzero((m.geom_contype != 0) | (m.geom_conaffinity != 0))
    ct, ca = m.geom_contype[live], m.geom_conaffinity[live]
    # pairs that may touch by their bits (MuJoCo filters more, e.g. within a body: counting
    # those too can only refuse more); each pair once
    touch = ((ct[:, None] & ca[None, :]) | (ca[:, None] & ct[None, :])) != 0
    if np.triu(touch, 1).sum() > 1:
        found.append("more than one pair of geoms that can touch")
    if (m.geom_condim[live] != 1).any():
        found.append("contacts with friction (condim > 1)")
    if (m.geom_solimp[live, 0] != m.geom_solimp[live, 1]).any():
        found.append("contacts of varying impedance (solimp dmin != dmax)")
    if (m.geom_solref[live, 0] >= 0).any():
        found.append("contacts with a time-constant solref (not direct stiffness, damping)")
    return found


def refined_scenario(s: Scenario) -> Scenario:
    """The scenario of a redone sample's model: ``refine_steps`` physics steps a sample (the
    rest of the physics, e.g. the friction rows' time constant in physics steps, follows)."""
    p = s.physics
    return dataclasses.replace(
        s, physics=dataclasses.replace(p, steps_per_sample=p.refine_steps, refine_steps=0)
    )
