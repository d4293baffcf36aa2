"""hmtt: hierarchical multiple-target tracking of people in surveillance video.

Implements the hierarchical architecture (detection level, low-level Kalman trackers,
high-level appearance trackers with event management) of the PhD thesis "Towards robust
multiple-target tracking in unconstrained human-populated environments" (Chapter 5), its
particle-filter approach (Chapter 4), ground-truth annotation and evaluation (Chapter 6).

Subpackages, lowest level first: :mod:`hmtt.geometry`, :mod:`hmtt.annotations`,
:mod:`hmtt.frame` (shared types) ← :mod:`hmtt.detection` ← :mod:`hmtt.lowlevel` ←
:mod:`hmtt.highlevel` ← pipeline; :mod:`hmtt.datasets`, :mod:`hmtt.annotate`,
:mod:`hmtt.evaluate` depend on the shared types only; :mod:`hmtt.reports` and
:mod:`hmtt.cli` are the edges (matplotlib, rerun, argparse).
"""

__version__ = "0.1.0"
