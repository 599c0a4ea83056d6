"""Summaries on hand-made arrays: contact counting and Section IV's three cases."""

from __future__ import annotations

import numpy as np

from hapticsim.results import RunResult, contacts, intra_sample_cases, settled_contact


def test_contacts_need_a_real_separation():
    # In, out by 0.1 mm (a micro-contact: same contact), in, out by 1 mm, in to the end.
    depth = np.array([-1, 1, 2, -0.1, 1, 1, -1, -1, 1, 1, 1, 1, 1, 1, 1, 1]) * 1e-3
    eps = contacts(depth, separation=2e-4)
    assert [(c.start, c.end, c.separated) for c in eps] == [(1, 6, True), (8, 16, False)]
    t = np.arange(len(depth)) * 1e-3
    assert settled_contact(eps, t, settle_time=6e-3).start == 8
    assert settled_contact(eps, t, settle_time=9e-3) is None


def _result(E_true, E_min, f):
    K = len(E_true)
    z = np.zeros((K, 3))
    zk = np.zeros(K)
    return RunResult(
        "s", "v", np.arange(K) * 1e-3, z, z, f, z, zk, zk, zk, np.array(E_true), np.array(E_min)
    )


def test_intra_sample_cases():
    f = np.zeros((5, 3))
    f[:3, 2] = 1.0  # force on over the first three intervals, none over the last
    # Interval 1 gains 1 mJ without a dip (passive), 2 loses 0.5 mJ (active), 3 dips 0.1 mJ
    # below its start and ends 0.1 mJ above it (hidden), 4 carries no force.
    E_true = [0.0, 1e-3, 0.5e-3, 0.6e-3, 0.6e-3]
    E_min = [0.0, 0.0, 0.5e-3, 0.4e-3, 0.6e-3]
    cases = intra_sample_cases(_result(E_true, E_min, f))
    assert cases == {"passive": 1, "active": 1, "hidden": 1, "no_force": 1}
