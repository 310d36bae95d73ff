"""The figures' palette: one colour (and line style) per meaning, for every figure of the package.

No units: names of matplotlib colours and styles.  A meaning drawn in two figures (Guduru's
solution, condition (12), condition (13), the BEM's approach...) takes its colour from here, so
that a reader who learnt it in one figure reads it right in the next.
"""

from __future__ import annotations

from matplotlib import patheffects

__all__ = [
    "APPROACH",
    "AXISYM",
    "BEM_BOUNDARY",
    "COND12",
    "COND13",
    "EQUILIBRIUM",
    "FFT2D",
    "GUDURU",
    "GUDURU_HALO",
    "GUDURU_HOLDS",
    "GUDURU_LW",
    "HALO",
    "KESARI",
    "LABEL_12_HIGH",
    "LABEL_12_LOW",
    "LABEL_13",
    "RETRACTION",
    "SNAPSHOT",
    "SURROGATE",
    "TRAINING",
]

#: The BEM's approach branch (F-Delta curve, pressures recorded on approach).
APPROACH = "tab:blue"
#: The BEM's retraction branch.
RETRACTION = "tab:red"
#: The marker of a recorded pressure snapshot on the F-Delta curve (edge; face: its branch's colour).
SNAPSHOT = "k"
#: The whole equilibrium curve (stable and unstable branches): neither approach nor retraction.
EQUILIBRIUM = "0.45"
#: Guduru's zero-range (JKR-limit) solution: his curve, his pull-off, his phase boundary, his star.
GUDURU = "goldenrod"
#: Guduru's line over a coloured map: wide, with a white halo, under the BEM's black line, so
#: that where the two agree the black line runs inside the gold one and neither hides the other.
GUDURU_LW = 3.0
GUDURU_HALO = [patheffects.withStroke(linewidth=GUDURU_LW + 1.6, foreground="w")]
#: A thin white halo for a line drawn over cells of its own hue (condition (13) over magma).
HALO = [patheffects.withStroke(linewidth=2.8, foreground="w")]
#: Kesari and Lew's envelope of Guduru's oscillating curve.
KESARI = "tab:brown"
#: Condition (12), the monotonicity limits of the gap (beta = -1 and beta = beta*).
COND12 = "tab:green"
#: Condition (13), Johnson's jump-to-contact limit of the troughs.
COND13 = "tab:purple"
#: The BEM's regime boundary P(strengthening) = 0.5 (through its GP) and its 95% band.
BEM_BOUNDARY = "k"
#: The BEM runs a surrogate was trained on.
TRAINING = "k"
#: The surrogate's answers (work-precision chart).
SURROGATE = "tab:pink"
#: The axisymmetric (radial) BEM's resolution ladders.
AXISYM = "tab:blue"
#: The 2D FFT BEM.
FFT2D = "tab:orange"

#: The conditions' legend entries, the same in every figure that draws them.
LABEL_12_LOW = "(12) β = −1: gap monotonic for −1 ≤ β ≤ β*"
LABEL_12_HIGH = "(12) β = β* = 4.603, with β = 4ξ1²ξ2 / 3π"
LABEL_13 = "(13) ξ1ξ2² = 3.08: troughs jump in at smaller |ξ2|"
#: What a reader needs to read the conditions' lines: which side is Guduru's.
GUDURU_HOLDS = "Guduru's full-contact solution holds where (12) or (13) holds"
