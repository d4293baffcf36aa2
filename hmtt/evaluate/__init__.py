"""Scoring any tracker's output against ground truth (issue 5).

``score(gt, pred, config=EvalConfig())`` → :class:`Scores` with CLEAR MOT, IDF1/IDP/IDR
(py-motmetrics' conventions), HOTA and its sub-metrics (TrackEval's algorithm) and the
thesis's measures (Chapter 6). Definitions: ``docs/evaluation.md``.
"""

from hmtt.evaluate.config import ClearBackend, EvalConfig, Extent, MatchKind
from hmtt.evaluate.matching import EvaluationWarning, FrameData, build_frames

__all__ = ["EvalConfig", "MatchKind", "Extent", "ClearBackend", "EvaluationWarning",
           "FrameData", "build_frames"]
