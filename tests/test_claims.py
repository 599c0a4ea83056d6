"""The seed paper's claims (Figs. 5-8, Section IV), measured on the run arrays of the one
shipped configuration, and their robustness to +-20% changes of four parameters."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hapticsim.claims import FIGURE_VARIANTS
from hapticsim.reproduce import claims_for, paper_scenario, reproduce
from hapticsim.scenario import with_changes

LITERAL = (
    "Fig. 8 taken literally does not reproduce: as the handle leaves the wall after the first "
    "impact it is still accelerating (dx grows from 164 to 186 um in one sample), so the "
    "constant-velocity prediction under-shoots and by eq. (11) W = 2.31 mJ (1 - 186/164) = "
    "-0.31 mJ; E_true dips to -0.32 mJ, 27x less than Fig. 7 but below zero (see README)"
)
EXPECTED_FALSE = {"fig8.above_zero_literal": LITERAL}


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    return out, reproduce(out)


def test_outputs_written(reproduction):
    out, rep = reproduction
    for name in ("fig5", "fig6", "fig7", "fig8", "section4", "resolution"):
        assert (out / f"{name}.png").stat().st_size > 10_000
    for v in ("none", "old", "sampled", "predictive"):
        assert (out / "runs" / f"{v}.npz").is_file()
    data = json.loads((out / "claims.json").read_text())
    ids = [c["id"] for c in data["claims"]]
    assert ids == [c.id for c in rep.claims] and len(ids) == len(set(ids))
    for c in data["claims"]:
        assert set(c) >= {"figure", "words", "measured", "threshold", "holds"}


def test_only_the_variant_changes(reproduction):
    """One configuration: every run starts identically and follows the same hand script."""
    _, rep = reproduction
    runs = list(rep.runs.values())
    assert {r.scenario for r in runs} == {rep.scenario.name}
    assert len({r.variant for r in runs}) == 4
    first = np.array([r.x_true[:15] for r in runs])  # before the first contact
    assert np.all(first == first[0])


def _ids():
    s = paper_scenario()
    _, claims = claims_for(s)
    return [c.id for c in claims]


CLAIM_IDS = _ids()


@pytest.mark.parametrize(
    "cid",
    [
        pytest.param(c, marks=pytest.mark.xfail(strict=True, reason=EXPECTED_FALSE[c]))
        if c in EXPECTED_FALSE
        else c
        for c in CLAIM_IDS
    ],
)
def test_claim_holds(reproduction, cid):
    _, rep = reproduction
    claim = next(c for c in rep.claims if c.id == cid)
    assert claim.holds, f"{cid}: measured {claim.measured} {claim.unit}, needs {claim.threshold}"


def test_figure_runs_are_the_claimed_variants():
    assert FIGURE_VARIANTS == {
        "fig5": "old",
        "fig6": "old",
        "fig7": "sampled",
        "fig8": "predictive",
    }


def _perturbed(key: str, factor: float):
    s = paper_scenario()
    change = {
        "wall stiffness": {"environment.stiffness": s.environment.stiffness * factor},
        "hand damping": {
            "hand.grasp_damping": s.hand.grasp_damping * factor,
            "hand.arm_damping": s.hand.arm_damping * factor,
        },
        "device damping": {"device.damping": 9.0 * factor},  # the MJCF's 9 N s/m
        "encoder resolution": {"encoder.resolution": s.encoder.resolution * factor},
    }[key]
    return with_changes(s, **change)


SOFT_WALL = (
    "at K = 96 kN/m (-20%) the predictive PO's first-impact dip is 0.77 mJ against Fig. 7's "
    "6.6 mJ: 8.6x, under the 10x threshold (every other claim holds); see README"
)
PERTURBATIONS = [
    pytest.param(k, f, marks=pytest.mark.xfail(strict=True, reason=SOFT_WALL))
    if (k, f) == ("wall stiffness", 0.8)
    else (k, f)
    for k in ("wall stiffness", "hand damping", "device damping", "encoder resolution")
    for f in (0.8, 1.2)
]


@pytest.mark.parametrize(("key", "factor"), PERTURBATIONS)
def test_claims_hold_within_20_percent(key, factor):
    """Not a knife-edge: every claim that holds at the nominal values still holds."""
    _, claims = claims_for(_perturbed(key, factor))
    failing = [
        f"{c.id} ({c.measured:.3g} {c.unit}; needs {c.threshold})"
        for c in claims
        if not c.holds and c.id not in EXPECTED_FALSE
    ]
    assert not failing, failing


def test_resolution_dependence(reproduction):
    """At Excalibur's reported 0.1 mm the predictive PO's advantage is gone (REFERENCE.md
    found it needs counts of about 10 µm or finer); the figure shows where it ends."""
    _, rep = reproduction
    table = {row["resolution_m"]: row for row in rep.resolution_table}
    assert table[1e-6]["claims"]["fig8.above_zero"]
    assert not table[1e-4]["claims"]["fig8.above_zero"]
