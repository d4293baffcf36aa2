"""The trackers of hmtt by name, and the full hierarchical tracker end to end (Fig. 5.1).

:data:`TRACKERS` maps a name to a :class:`TrackerEntry`; calling an entry imports its module
only then and runs it: ``TRACKERS["hmtt"](sequence, quiet=True) -> TrackingOutput``. Every
runner takes the same keyword arguments (``config``: a config object or a TOML path;
``regions``: :class:`~hmtt.detection.regions.SceneRegions` or a TOML path; ``quiet``;
``keep_layers``: keep per-frame internals — blobs, class maps — for recordings) and returns a
:class:`TrackingOutput`. An unknown name raises :class:`~hmtt.errors.ConfigError` listing the
valid ones.

The hierarchical tracker (:func:`run_hmtt`) per frame: detection level (§5.3) → top-down
validation of the observations by the high level (Algorithm 6) → LLT bank (§5.4) → HLT
(§5.5), which sees the frame, the foreground (motion cue) and the learnt background image.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from hmtt import __version__
from hmtt.annotations import (LOW_LEVEL, Annotation, Event, Kind, Provenance, Source, Target,
                              TargetRecord, attrs)
from hmtt.config import config_to_dict, load_config
from hmtt.datasets.sequence import Sequence
from hmtt.errors import ConfigError, SequenceError
from hmtt.geometry import Ellipse

__all__ = ["PipelineConfig", "TrackingOutput", "TrackerEntry", "TRACKERS", "get_tracker",
           "tracker_names", "run_hmtt", "run_llt", "run_pf", "run_baseline", "resolve_regions", "with_low_level",
           "LLT_ID_OFFSET"]

LLT_ID_OFFSET = 1_000_000  # low-level tracks share the single-target namespace above this id


def _detection_config():
    from hmtt.detection.config import DetectionConfig

    return DetectionConfig()


def _lowlevel_config():
    from hmtt.lowlevel.config import LowLevelConfig

    # In the hierarchy the LLT bank runs the thesis's track management (§5.4.4, Fig. 5.23):
    # a split or regrown blob starts a new LLT, and the high level joins them (multiple LLT
    # correspondence, §5.5.9.2). The coasting/grow-back extensions help the motion-only
    # tracker but cost identities here: synth groups + pf-crossing seeds 0-2, permanently
    # broken IDs 2 with them off vs 4 on (measured at 2b372a3).
    return LowLevelConfig(split_coast_frames=0, keep_grown_blob=False)


def _highlevel_config():
    from hmtt.highlevel.config import HighLevelConfig

    return HighLevelConfig()


@dataclass(frozen=True)
class PipelineConfig:
    """Parameters of the hierarchical tracker: TOML tables ``[detection]`` (§5.3),
    ``[lowlevel]`` (§5.4) and ``[highlevel]`` (§5.5)."""

    detection: Any = field(default_factory=_detection_config)  # hmtt.detection.config.DetectionConfig
    lowlevel: Any = field(default_factory=_lowlevel_config)  # hmtt.lowlevel.config.LowLevelConfig
    highlevel: Any = field(default_factory=_highlevel_config)  # hmtt.highlevel.config.HighLevelConfig


def _load_pipeline_config(config: Any) -> PipelineConfig:
    if config is None:
        return PipelineConfig()
    if isinstance(config, PipelineConfig):
        return config
    if isinstance(config, (str, Path)):
        from hmtt.config import config_from_dict, read_toml
        from hmtt.detection.config import DetectionConfig
        from hmtt.highlevel.config import HighLevelConfig
        from hmtt.lowlevel.config import LowLevelConfig

        p = Path(config)
        data = read_toml(p)
        unknown = sorted(set(data) - {"detection", "lowlevel", "highlevel"})
        if unknown:
            raise ConfigError(f"{p}: unknown table(s) {unknown}; valid tables are "
                              "['detection', 'highlevel', 'lowlevel'].")
        base = PipelineConfig()

        def table(name: str, cls):
            # keys the file leaves out keep the pipeline's own defaults, not the class's
            given = data.get(name, {})
            if not isinstance(given, dict):
                raise ConfigError(f"[{name}] must be a table. Got {type(given).__name__}.")
            return config_from_dict(cls, {**config_to_dict(getattr(base, name)), **given},
                                    where=name)

        try:
            return PipelineConfig(detection=table("detection", DetectionConfig),
                                  lowlevel=table("lowlevel", LowLevelConfig),
                                  highlevel=table("highlevel", HighLevelConfig))
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from exc
    raise ConfigError(f"config must be a PipelineConfig or a TOML path. Got {type(config).__name__}.")


@dataclass(frozen=True, eq=False)
class TrackingOutput:
    """What a tracker returns.

    Attributes
    ----------
    result : Annotation — the tracks (``Source.TRACKER``), groups and events
    low_level : Annotation or None — the confirmed low-level tracks, when the tracker has them
    blobs : mapping frame number -> tuple of Ellipse, or None (``keep_layers``)
    class_maps : mapping frame number -> (H, W) uint8 class map, or None (``keep_layers``)
    class_names : mapping class id -> name for the class maps
    parameters : the configuration used, as plain data
    summary : counts and timing (``frames``, ``seconds``, ``fps`` …)
    """

    result: Annotation
    low_level: Annotation | None = None
    blobs: Mapping[int, tuple[Ellipse, ...]] | None = None
    class_maps: Mapping[int, np.ndarray] | None = None
    class_names: Mapping[int, str] = field(default_factory=dict)
    parameters: Mapping[str, Any] = field(default_factory=dict)
    summary: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TrackerEntry:
    """A registered tracker: ``target`` is ``"module:function"``, imported when called."""

    name: str
    target: str
    description: str
    class_maps: bool = True  # whether it runs the detection level, so has class maps to keep
    regions: bool = True  # whether it uses scene regions (ROI, ignore zones): `regions=`

    def __call__(self, sequence: Sequence, **kwargs) -> TrackingOutput:
        mod, func = self.target.split(":")
        return getattr(importlib.import_module(mod), func)(sequence, **kwargs)


TRACKERS: dict[str, TrackerEntry] = {}


def register_tracker(name: str, target: str, description: str, *,
                     class_maps: bool = True, regions: bool = True) -> None:
    """Add a tracker to :data:`TRACKERS` (``class_maps``: it produces the detection level's
    class maps; ``regions``: it uses the scene regions it is given, which the command lines
    refuse to pass to one that would ignore them)."""
    if ":" not in target:
        raise ValueError(f"tracker target must be 'module:function'. Got {target!r}.")
    TRACKERS[name] = TrackerEntry(name, target, description, class_maps, regions)


register_tracker("hmtt", "hmtt.pipeline:run_hmtt",
                 "the hierarchical tracker: detection, LLT, HLT with appearance and events (Ch. 5)")
register_tracker("llt", "hmtt.pipeline:run_llt",
                 "detection level + low-level Kalman trackers only (§5.3-5.4)")
register_tracker("pf", "hmtt.pipeline:run_pf",
                 "the particle filter of Chapter 4, initialised from the first frame's ground truth",
                 class_maps=False, regions=False)
register_tracker("baseline", "hmtt.pipeline:run_baseline",
                 "OpenCV MOG2 background subtraction + SORT-style Kalman/Hungarian tracker",
                 class_maps=False, regions=False)


def get_tracker(name: str) -> TrackerEntry:
    if name not in TRACKERS:
        raise ConfigError(f"unknown tracker {name!r}; valid trackers are "
                          f"{', '.join(tracker_names())}")
    return TRACKERS[name]


def tracker_names() -> list[str]:
    return sorted(TRACKERS)


def resolve_regions(sequence: Sequence, regions: Any = None):
    """Scene regions: a SceneRegions, a TOML path, or None for the sequence's own ROI
    (synthetic scenes declare one) or the whole image."""
    from hmtt.detection.regions import SceneRegions, load_regions
    from hmtt.geometry import Polygon

    if isinstance(regions, SceneRegions):
        return regions
    if isinstance(regions, (str, Path)):
        return load_regions(regions)
    if regions is not None:
        raise ConfigError(f"regions must be SceneRegions or a TOML path. Got {type(regions).__name__}.")
    roi = getattr(sequence, "roi", None)
    if roi is not None:
        return SceneRegions(roi=roi if isinstance(roi, Polygon) else roi.to_polygon())
    return SceneRegions()


def _llt_record(frame: int, t) -> TargetRecord:
    return TargetRecord(frame=frame, target_id=LLT_ID_OFFSET + t.track_id, kind=Kind.SINGLE,
                        ellipse=t.ellipse, box=t.box, source=Source.TRACKER,
                        attributes=attrs({"llt.uncertainty_ratio": f"{t.uncertainty_ratio:.4g}"}))


def with_low_level(result: Annotation, low_level: Annotation | None) -> Annotation:
    """The result with the low-level tracks added as targets marked ``level = "llt"`` (the
    evaluation counts them for Table 6.6 and never scores them as tracks)."""
    if low_level is None:
        return result
    targets = list(result.targets) + [Target(t.target_id, t.kind, attributes=attrs([LOW_LEVEL]))
                                      for t in low_level.targets]
    return result.replace(targets=tuple(targets), records=result.records + low_level.records)


def _check_length(sequence: Sequence, need: int, cfg) -> None:
    if len(sequence) < need:
        raise SequenceError(
            f"{sequence.name}: {len(sequence)} frames, shorter than the detection level's "
            f"training window (training_frames={cfg.training_frames} + threshold_frames="
            f"{cfg.threshold_frames} = {need}); lower them in the [detection] table of the config")


def _regroup(records: list[TargetRecord], single: int, gid: int, first: int, now: int) -> None:
    """Fig. 5.45 in the output: the single HLT ``single`` followed people who entered
    together until they split at frame ``now``; its records from ``first`` to ``now - 1``
    become records of the revealed group ``gid`` (members unknown then: none listed)."""
    for k, r in enumerate(records):
        if r.target_id == single and r.kind is Kind.SINGLE and first <= r.frame < now:
            a = dict(r.attributes)
            a["mode"] = "group"
            a["regrouped_from"] = single
            records[k] = TargetRecord(r.frame, gid, Kind.GROUP, box=r.box, source=r.source,
                                      attributes=attrs(a))


def run_hmtt(sequence: Sequence, *, config: Any = None, regions: Any = None, quiet: bool = False,
             keep_layers: bool = False, clock: Any = time.perf_counter) -> TrackingOutput:
    """Run the hierarchical tracker (Chapter 5) over a sequence.

    ``clock`` times the per-frame stages of ``summary["stage_seconds"]`` (wall time by
    default; ``time.process_time`` gives the CPU time a benchmark on a shared machine
    wants)."""
    from hmtt._progress import progress
    from hmtt.detection.classes import PixelClass
    from hmtt.detection.detector import Detector
    from hmtt.highlevel.tracker import HighLevelTracker
    from hmtt.lowlevel.ghosts import GhostMonitor
    from hmtt.lowlevel.tracker import LowLevelTracker

    cfg = _load_pipeline_config(config)
    regs = resolve_regions(sequence, regions)
    det = Detector(cfg.detection, regs)
    _check_length(sequence, det.frames_needed, cfg.detection)
    t0 = clock()
    det.fit(sequence.iter_range(0, det.frames_needed))
    masks = regs.masks(sequence.width, sequence.height)
    llt = LowLevelTracker(cfg.lowlevel)
    ghosts = GhostMonitor(cfg.lowlevel)
    hlt = HighLevelTracker(cfg.highlevel, roi=masks.roi, roi_border=masks.border)
    records: list[TargetRecord] = []
    llt_records: list[TargetRecord] = []
    events: list[Event] = []
    blobs: dict[int, tuple[Ellipse, ...]] = {}
    class_maps: dict[int, np.ndarray] = {}
    n = 0
    stage = {"detection": 0.0, "lowlevel": 0.0, "highlevel": 0.0}  # per-frame work, seconds
    t_train = clock() - t0
    for frame in progress(sequence, total=len(sequence), desc=f"hmtt {sequence.name}", quiet=quiet):
        n += 1
        ta = clock()
        d = det.update(frame)
        tb = clock()
        obs = hlt.merge_observations(d.observations, sequence.width, sequence.height)
        refuse = hlt.validation(obs, sequence.width, sequence.height)
        tc = clock()
        lr = llt.update(obs, frame=frame.number, not_validated=refuse)
        td = clock()
        hr = hlt.update(frame.image, frame.number, lr, foreground=d.foreground,
                        background=det.model.mean_image)
        # ghosts go back to the background from the next frame on (§5.5 top-down); the
        # people of a group standing on one stay foreground, its followers go with it
        found = ghosts.find(det, frame.image, d, lr)
        followers: list[int] = []
        spare = {}
        for t in found:
            fol, spare[t.track_id] = hlt.ghost_members(
                t.track_id, t.blob.mask, lambda m: ghosts.ghost_like(det, frame.image, m),
                sequence.width, sequence.height)
            followers.extend(fol)
        handed = ghosts.hand_back(det, frame.image, d, found, llt, spare)
        gone = hlt.hand_back(handed, followers) if handed else ()
        stage["detection"] += tb - ta
        stage["lowlevel"] += td - tc
        stage["highlevel"] += (tc - tb) + (clock() - td)
        left = {e.targets[0] for e in gone}  # handed back with their ghosts this frame
        for s in hr.trackers:
            if not s.tracked or s.hlt_id in left:
                continue
            inter = s.interaction
            a = {"mode": s.mode.value, "scene": s.scene.value, "interaction": inter.name,
                 "updating": int(s.updating), "llts": " ".join(map(str, s.llts))}
            if inter.grouping:
                a["grouping_partners"] = " ".join(map(str, sorted(inter.grouping)))
            if inter.splitting:
                a["splitting_partners"] = " ".join(map(str, sorted(inter.splitting)))
            if inter.group is not None:
                a["group"] = inter.group
            if s.is_group:
                records.append(TargetRecord(frame.number, s.hlt_id, Kind.GROUP, box=s.box,
                                            members=s.members, source=Source.TRACKER,
                                            attributes=attrs(a)))
            else:
                records.append(TargetRecord(frame.number, s.hlt_id, Kind.SINGLE, ellipse=s.ellipse,
                                            box=s.box, occluded=s.occluded, source=Source.TRACKER,
                                            attributes=attrs(a)))
        for single, gid, first in hr.regrouped:
            _regroup(records, single, gid, first, frame.number)
        for e in (*hr.events, *gone):
            events.append(Event(e.kind, e.frame, e.targets, e.partners, e.group, e.end_frame))
        for t in lr.confirmed:
            llt_records.append(_llt_record(frame.number, t))
        if keep_layers:
            blobs[frame.number] = tuple(b.ellipse for b in d.blobs)
            if d.class_map is not None:
                class_maps[frame.number] = d.class_map
    for e in hlt.finish():
        events.append(Event(e.kind, e.frame, e.targets, e.partners, e.group, e.end_frame))
    events.sort(key=lambda e: (e.frame, e.kind.value, e.targets))
    seconds = clock() - t0  # the stage clock: wall time by default
    params = {"tracker": "hmtt", **config_to_dict(cfg)}
    prov = Provenance(tool="hmtt", version=__version__, parameters=attrs({"tracker": "hmtt"}))
    result = Annotation(sequence=sequence.info(), records=tuple(records), events=tuple(events),
                        provenance=prov)
    low = Annotation(sequence=sequence.info(), records=tuple(llt_records), provenance=prov)
    summary = {"tracker": "hmtt", "frames": n, "seconds": round(seconds, 3),
               "fps": round(n / seconds, 2) if seconds > 0 else None,
               "hlt_targets": len(result.target_ids(Kind.SINGLE)),
               "hlt_groups": len(result.target_ids(Kind.GROUP)),
               "llts_confirmed": len(low.target_ids(Kind.SINGLE)), "events": len(events),
               # [frame, LLT id] of every ghost handed back to the background (GhostMonitor)
               "ghosts_handed_back": [list(g) for g in ghosts.handed_back],
               "training_seconds": round(t_train, 3),
               "stage_seconds": {k: round(v, 3) for k, v in stage.items()},
               # frames per second of the per-frame work (training and frame decoding excluded)
               "tracking_fps": round(n / sum(stage.values()), 2) if sum(stage.values()) > 0 else None,
               "motion_fps": (round(n / (stage["detection"] + stage["lowlevel"]), 2)
                              if stage["detection"] + stage["lowlevel"] > 0 else None)}
    names = {int(c): c.name for c in PixelClass}
    return TrackingOutput(result, low, blobs if keep_layers else None,
                          class_maps if keep_layers else None, names, params, summary)


def run_llt(sequence: Sequence, *, config: Any = None, regions: Any = None, quiet: bool = False,
            keep_layers: bool = False) -> TrackingOutput:
    """Detection + LLT bank only (§5.3–5.4): the confirmed low-level tracks are the result."""
    from hmtt._progress import progress
    from hmtt.detection.classes import PixelClass
    from hmtt.lowlevel.pipeline import MotionTrackingConfig, track_sequence

    if config is None:
        mcfg = MotionTrackingConfig()
    elif isinstance(config, MotionTrackingConfig):
        mcfg = config
    elif isinstance(config, (str, Path)):
        mcfg = load_config(MotionTrackingConfig, config)
    else:
        raise ConfigError(f"config must be a MotionTrackingConfig or a TOML path. Got {type(config).__name__}.")
    regs = resolve_regions(sequence, regions)
    t0 = time.perf_counter()
    records: list[TargetRecord] = []
    blobs: dict[int, tuple[Ellipse, ...]] = {}
    class_maps: dict[int, np.ndarray] = {}
    created: set[int] = set()
    ghosts: list[list[int]] = []
    n = 0
    for step in progress(track_sequence(sequence, mcfg, regs), total=len(sequence),
                         desc=f"llt {sequence.name}", quiet=quiet):
        n += 1
        created.update(step.tracks.created)
        ghosts.extend([step.frame.number, g] for g in step.ghosts)
        for t in step.tracks.confirmed:
            records.append(TargetRecord(step.frame.number, t.track_id, Kind.SINGLE,
                                        ellipse=t.ellipse, box=t.box, source=Source.TRACKER,
                                        attributes=attrs({"llt.uncertainty_ratio": f"{t.uncertainty_ratio:.4g}"})))
        if keep_layers:
            blobs[step.frame.number] = tuple(b.ellipse for b in step.detection.blobs)
            if step.detection.class_map is not None:
                class_maps[step.frame.number] = step.detection.class_map
    seconds = time.perf_counter() - t0
    prov = Provenance(tool="hmtt", version=__version__, parameters=attrs({"tracker": "llt"}))
    result = Annotation(sequence=sequence.info(), records=tuple(records), provenance=prov)
    summary = {"tracker": "llt", "frames": n, "seconds": round(seconds, 3),
               "fps": round(n / seconds, 2) if seconds > 0 else None,
               "llts_created": len(created), "llts_confirmed": len(result.target_ids()),
               # [frame, LLT id] of every ghost handed back to the background (GhostMonitor)
               "ghosts_handed_back": ghosts}
    names = {int(c): c.name for c in PixelClass}
    return TrackingOutput(result, None, blobs if keep_layers else None,
                          class_maps if keep_layers else None, names,
                          {"tracker": "llt", **config_to_dict(mcfg)}, summary)


def _timed_annotation_tracker(name: str, run, sequence: Sequence, cfg, **kwargs) -> TrackingOutput:
    t0 = time.perf_counter()
    result = run(sequence, cfg, **kwargs)
    seconds = time.perf_counter() - t0
    n = len(sequence)
    summary = {"tracker": name, "frames": n, "seconds": round(seconds, 3),
               "fps": round(n / seconds, 2) if seconds > 0 else None,
               "tracks": len(result.target_ids(Kind.SINGLE))}
    return TrackingOutput(result, parameters={"tracker": name, **config_to_dict(cfg)},
                          summary=summary)


def _config_of(cls, config: Any):
    if config is None:
        return cls()
    if isinstance(config, cls):
        return config
    if isinstance(config, (str, Path)):
        return load_config(cls, config)
    raise ConfigError(f"config must be a {cls.__name__} or a TOML path. Got {type(config).__name__}.")


def run_pf(sequence: Sequence, *, config: Any = None, regions: Any = None, quiet: bool = False,
           keep_layers: bool = False) -> TrackingOutput:
    """The particle filter (Chapter 4), initialised from the sequence's ground truth at its
    first annotated frame (the thesis's protocol, §6.2). Scene regions do not apply."""
    from hmtt.pf.config import PFConfig
    from hmtt.pf.filter import run_tracker

    if sequence.ground_truth() is None:
        raise ConfigError(f"{sequence.name}: the pf tracker is initialised from the first "
                          "frame's ground truth, and this sequence has none")
    return _timed_annotation_tracker("pf", run_tracker, sequence, _config_of(PFConfig, config),
                                     quiet=quiet)


def run_baseline(sequence: Sequence, *, config: Any = None, regions: Any = None,
                 quiet: bool = False, keep_layers: bool = False) -> TrackingOutput:
    """MOG2 + SORT-style baseline; it initialises itself from its detections."""
    from hmtt.baseline.config import BaselineConfig
    from hmtt.baseline.tracker import run_tracker

    return _timed_annotation_tracker("baseline", run_tracker, sequence,
                                     _config_of(BaselineConfig, config), quiet=quiet)
