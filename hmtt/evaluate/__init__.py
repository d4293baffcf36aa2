"""Scoring any tracker's output against ground truth (issue 5).

``score(gt, pred, config=EvalConfig())`` → :class:`Scores` with CLEAR MOT, IDF1/IDP/IDR
(py-motmetrics' conventions), HOTA and its sub-metrics (TrackEval's algorithm) and the
thesis's measures (Chapter 6). Definitions: ``docs/evaluation.md``.
"""

from hmtt.evaluate.clear import ClearResult
from hmtt.evaluate.config import ClearBackend, EvalConfig, Extent, MatchKind
from hmtt.evaluate.hota import HotaResult
from hmtt.evaluate.matching import EvaluationWarning, FrameData, build_frames
from hmtt.evaluate.score import SUMMARY_KEYS, Scores, score
from hmtt.evaluate.thesis import ErrorSeries, EventMatch, ThesisMeasures

__all__ = ["score", "Scores", "SUMMARY_KEYS", "EvalConfig", "MatchKind", "Extent",
           "ClearBackend", "EvaluationWarning", "FrameData", "build_frames", "ClearResult",
           "HotaResult", "ThesisMeasures", "ErrorSeries", "EventMatch"]
