"""``hapticsim reproduce``: the seed paper's Section V experiments redone in simulation.

One configuration (``scenarios/excalibur_wall_120k.yaml``); only the PO/PC variant changes
between the runs, as in the paper. Writes ``fig5.png`` ... ``fig8.png``, ``section4.png``,
``resolution.png``, ``claims.json`` and the runs as ``runs/<variant>.npz``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import figures
from .claims import FIGURE_VARIANTS, Claim, evaluate
from .loop import simulate_variants
from .results import RunResult, write_json
from .scenario import Scenario, load_scenario, shipped_scenario, with_changes

VARIANTS = ("none", "old", "sampled", "predictive")
RESOLUTIONS = (1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4)  # m per count: 1 µm to 0.1 mm


@dataclass(frozen=True)
class Reproduction:
    scenario: Scenario
    runs: dict[str, RunResult]
    claims: list[Claim]
    resolution_table: list[dict]


def paper_scenario() -> Scenario:
    """The one configuration all four experiments share."""
    return load_scenario(shipped_scenario("excalibur_wall_120k"))


def claims_for(s: Scenario) -> tuple[dict[str, RunResult], list[Claim]]:
    """Run the variants the figures need and evaluate every claim."""
    runs = simulate_variants(s, VARIANTS)
    return runs, evaluate(runs, s)


def resolution_sweep(s: Scenario, resolutions=RESOLUTIONS) -> list[dict]:
    """The claims at each encoder resolution, everything else as in ``s``."""
    table = []
    for res in resolutions:
        sr = with_changes(s, **{"encoder.resolution": res})
        runs = simulate_variants(sr, ("old", "sampled", "predictive"))
        table.append(
            {
                "resolution_m": res,
                "claims": {c.id: c.holds for c in evaluate(runs, sr)},
                "min_E_true_J": {v: float(r.E_true.min()) for v, r in runs.items()},
            }
        )
    return table


def reproduce(out: Path, s: Scenario | None = None) -> Reproduction:
    """Run everything and write the figures, claims.json and the runs."""
    s = s or paper_scenario()
    runs, claims = claims_for(s)
    table = resolution_sweep(s)
    out = Path(out)
    for v, r in runs.items():
        r.save(out / "runs" / f"{v}.npz")
    k_kn = s.environment.stiffness / 1e3
    figures.contact_figure(
        runs[FIGURE_VARIANTS["fig5"]],
        s,
        f"Fig. 5: contact with the previous PO/PC, K = {k_kn:g} kN/m",
        ["W_old"],
        out / "fig5.png",
    )
    figures.energy_figure(
        runs[FIGURE_VARIANTS["fig6"]],
        s,
        "Fig. 6: new sampled-time passivity measure for the run of Fig. 5",
        out / "fig6.png",
    )
    figures.contact_figure(
        runs[FIGURE_VARIANTS["fig7"]],
        s,
        f"Fig. 7: sampled-time measure (eq. 5) as PO and PC, K = {k_kn:g} kN/m",
        ["W_sampled", "E_true"],
        out / "fig7.png",
    )
    figures.contact_figure(
        runs[FIGURE_VARIANTS["fig8"]],
        s,
        f"Fig. 8: new PO/PC (eqs. 7, 9), K = {k_kn:g} kN/m",
        ["W_pred", "W_sampled", "E_true"],
        out / "fig8.png",
    )
    figures.section4_figure(runs, out / "section4.png")
    figures.resolution_figure(table, out / "resolution.png")
    write_json(
        out / "claims.json",
        {
            "scenario": s.name,
            "source": s.source,
            "figure_variants": FIGURE_VARIANTS,
            "claims": [c.as_dict() for c in claims],
            "resolution_sweep": table,
        },
    )
    return Reproduction(s, runs, claims, table)


def claims_table(claims: list[Claim]) -> str:
    """A plain-text table of the claims."""
    lines = [f"{'claim':<34}{'measured':>14}  {'threshold':<34}holds"]
    for c in claims:
        m = "n/a" if c.measured is None else f"{c.measured:.4g}"
        lines.append(f"{c.id:<34}{m:>14}  {c.threshold:<34}{'yes' if c.holds else 'NO'}")
    return "\n".join(lines)
