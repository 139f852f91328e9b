"""Evaluation of motions: comparison with ground truth and position-quality metrics.

* :mod:`.compare` — :func:`compare` and :class:`ComparisonReport`: per-segment angular deviation
  (with its swing and twist parts) and joint position error, as in the paper's §V.
* :mod:`.align` — temporal (none, resample, banded DTW) and spatial (root position and heading)
  alignment of a candidate with a reference.
* :mod:`.report` — tables (Markdown, CSV, rich console), plots (PNG/PDF) and the HTML report.
* :mod:`.metrics` — ground penetration, floating, foot skating, bone-length constancy, jerk: pure
  functions of a Motion (and the humanoid's capsules), returning JSON-ready dicts.

``report`` is not imported here (it is the only part that draws); ``compare`` and ``align`` are.
"""

from .align import Alignment, align, dtw
from .compare import PAPER_GROUPS, ComparisonReport, compare
from .metrics import bone_length_variation, floating, foot_skating, ground_penetration, jerk, lowest_points

__all__ = [
    "PAPER_GROUPS",
    "Alignment",
    "ComparisonReport",
    "align",
    "bone_length_variation",
    "compare",
    "dtw",
    "floating",
    "foot_skating",
    "ground_penetration",
    "jerk",
    "lowest_points",
]
