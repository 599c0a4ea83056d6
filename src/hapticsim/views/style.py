"""One colour, name and line style per quantity, for every figure (:mod:`.figures`) and the
rerun viewer (:mod:`.viewer`). No plotting import here, so that both can read it.

Names are the arrays' (``W_pred``, not ``W_c``) with the paper's equation. The seed's variants
(``none``, ``old``, ``sampled``, ``predictive``) and energies have their styles here; any other
registered method (:mod:`hapticsim.sampled.methods`) and observer it declares is drawn with its
declared description and a colour of its own from :data:`METHOD_COLOURS` or
:data:`OBSERVER_COLOURS` (by registration order), so it needs no entry here. The quantities draw
in distinct colours, so a colour means one thing wherever it appears: a variant's colour is its
position, force and PC force; an energy's colour is that energy, whichever variant computed it.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..sampled import methods as registry


@dataclass(frozen=True)
class Style:
    """How one quantity is drawn: ``rgb`` 0-255, ``line`` and ``marker`` in matplotlib's
    notation (the viewer uses the colour and ``width``), ``label`` its name (the array's, with
    its equation), ``description`` a few words for legends."""

    label: str
    description: str
    rgb: tuple[int, int, int]
    line: str = "-"
    marker: str = "o"
    width: float = 1.2

    @property
    def color(self) -> tuple[float, float, float]:
        """The colour as matplotlib takes it (0-1)."""
        return (self.rgb[0] / 255, self.rgb[1] / 255, self.rgb[2] / 255)

    @property
    def legend(self) -> str:
        return f"{self.label}: {self.description}"


VARIANTS: dict[str, Style] = {
    "none": Style("none", "no PO/PC", (110, 110, 110), "-", "o", 2.4),
    "old": Style("old", "2002 PO/PC (eq. 6)", (214, 39, 40), "--", "s", 1.2),
    "sampled": Style("sampled", "sampled-time PO/PC (eq. 5)", (255, 127, 14), "-", "^", 1.2),
    "predictive": Style("predictive", "predictive PO/PC (eqs. 7, 9)", (31, 119, 180), "-", "D"),
}
"""The PO/PC variants; ``none`` is the widest (drawn first, with open markers, where curves
can coincide) so that a variant drawn exactly over it (``old`` on a spring wall, where the old
PO never acts) leaves it visible."""

ENERGIES: dict[str, Style] = {
    "W_old": Style("W_old (eq. 6)", "2002 PO", (148, 103, 189), "-", "s", 1.2),
    "W_sampled": Style("W_sampled (eq. 5/8)", "sampled-time PO", (140, 86, 75), "-", "^", 1.6),
    "W_pred": Style("W_pred (eq. 7)", "predictive PO", (227, 119, 194), "--", "D", 1.2),
    "E_true": Style("E_true (eq. 4)", "true continuous energy", (44, 160, 44), ":", "o", 2.4),
    "E_min_intra": Style(
        "E_min_intra", "least true energy inside a sample", (188, 189, 34), "-.", "v", 1.0
    ),
}
"""The energies of a run (:class:`hapticsim.results.RunResult`), in J."""

SERIES: dict[str, tuple[str, str]] = {
    "position": ("-", "position"),
    "force": ("-", "force on the handle"),
    "pc_force": ("--", "PC part"),
}
"""Per-variant series (in the variant's colour): line style and name."""

MARKS: dict[str, Style] = {
    "threshold": Style("threshold", "a claim's threshold", (0, 0, 0), ":", "", 1.0),
    "settled": Style("continuous contact", "shaded from its start", (200, 200, 200), "", ""),
    "ratio": Style("dip ratio", "Fig. 7 worst dip / Fig. 8 worst dip", (0, 0, 0), "-", "o"),
    "zoh": Style("exact ZOH eigenvalue boundary", "linear, no PC", (0, 0, 0), "-", "", 1.3),
    "colgate": Style("Colgate-Schenkel", "b = KT/2 + |B|", (0, 0, 0), "--", "", 1.2),
}
"""Lines that are not quantities of a run: thresholds, theory, shading."""

VERDICTS: dict[str, Style] = {
    "yes": Style("yes", "holds", (0, 0, 0), "", "o", 1.0),
    "no": Style("no", "fails", (150, 150, 150), "", "x", 1.0),
    "diverged": Style("diverged", "the run diverged", (0, 0, 0), "", "X", 1.0),
}
"""Markers of a verdict or claim (maps and the resolution figure)."""


METHOD_COLOURS = (
    (23, 190, 207),
    (0, 128, 128),
    (128, 0, 128),
    (0, 0, 128),
    (128, 128, 0),
    (205, 0, 205),
    (0, 160, 60),
    (160, 82, 45),
)
"""Colours of the registered methods that have no entry in :data:`VARIANTS`, in order."""

OBSERVER_COLOURS = (
    (174, 199, 232),
    (152, 223, 138),
    (255, 152, 150),
    (197, 176, 213),
    (196, 156, 148),
    (219, 219, 141),
    (158, 218, 229),
    (247, 182, 210),
    (199, 199, 199),
    (255, 187, 120),
)
"""Colours of the methods' observers that have no entry in :data:`ENERGIES`, in order."""


def variant(name: str) -> Style:
    """A variant's style: the seed's from :data:`VARIANTS`, another registered method's from
    its description and :data:`METHOD_COLOURS`; an unknown name draws in black."""
    if name in VARIANTS:
        return VARIANTS[name]
    others = [n for n in registry.names() if n not in VARIANTS]
    if name not in others:
        return Style(name, name, (0, 0, 0))
    rgb = METHOD_COLOURS[others.index(name) % len(METHOD_COLOURS)]
    return Style(name, registry.method_class(name).description or name, rgb, "-", "P", 1.2)


def energy(name: str) -> Style:
    """An energy's style: the seed's from :data:`ENERGIES`, a method's observer from its
    declaration and :data:`OBSERVER_COLOURS`; an unknown name draws in black."""
    if name in ENERGIES:
        return ENERGIES[name]
    declared = [o for m in registry.methods().values() for o in m.observers if o not in ENERGIES]
    if name not in declared:
        return Style(name, name, (0, 0, 0))
    rgb = OBSERVER_COLOURS[declared.index(name) % len(OBSERVER_COLOURS)]
    return Style(name, registry.observer_description(name) or name, rgb, "-.", "X", 1.4)
