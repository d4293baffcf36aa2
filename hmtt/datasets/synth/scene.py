"""The synthetic :class:`~hmtt.datasets.sequence.Sequence` and its exact ground truth."""

from __future__ import annotations

import os
import re
import zlib
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np

from hmtt import __version__
from hmtt.annotations import (Annotation, Kind, Provenance, SequenceInfo, Source, Target,
                              TargetRecord, attrs)
from hmtt.datasets.sequence import Sequence
from hmtt.datasets.synth import render
from hmtt.datasets.synth.events import (EventConfig, EventResult, PersonGeom, derive_events,
                                        group_records)
from hmtt.datasets.synth.people import head_point
from hmtt.datasets.synth.scenarios import BUILDERS, DEFAULT_FRAMES, FPS, SCENARIOS, ScenePlan
from hmtt.errors import ConfigError, SequenceError
from hmtt.frame import Frame
from hmtt.geometry import Box, Mask, Polygon

__all__ = ["SynthScene", "generate", "write_scene", "mask_polygons"]

MIN_SIZE, MAX_SIZE = 64, 4096
_FRAME_NAME = re.compile(r"frame_(\d{6})\.png")


def mask_polygons(mask: Mask) -> tuple[Polygon, ...]:
    """Outer contours of a mask's connected parts as polygons in image pixels (pixel
    centres; a part too small for a 3-vertex contour gives its pixel-square outline)."""
    if mask.bits.size == 0 or not mask.bits.any():
        return ()
    pad = np.pad(mask.bits.astype(np.uint8), 1)
    contours, _ = cv2.findContours(pad, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = []
    for c in contours:
        pts = c.reshape(-1, 2).astype(float) + (mask.x0 - 1, mask.y0 - 1)
        if len(pts) < 3:
            x1, y1 = pts.min(axis=0) - 0.5
            x2, y2 = pts.max(axis=0) + 0.5
            pts = np.array([(x1, y1), (x2, y1), (x2, y2), (x1, y2)])
        out.append(Polygon.from_array(pts))
    out.sort(key=lambda p: (-p.area, p.points))
    return tuple(out)


class SynthScene(Sequence):
    """A generated scene: frames render lazily and deterministically by index.

    Attributes
    ----------
    scenario : str
    seed : int
    plan : ScenePlan
        Trajectories, looks, background and effects.
    roi : Polygon
        Region of interest (the whole image, minus the clock overlay where there is one).
    event_config : EventConfig
        The event definitions' parameters.
    """

    def __init__(self, plan: ScenePlan, seed: int, event_config: EventConfig = EventConfig()):
        self.plan = plan
        self.scenario = plan.scenario
        self.seed = int(seed)
        self.event_config = event_config
        self.name = f"{plan.scenario}-seed{self.seed}"
        self.n_frames = plan.n_frames
        self.width = plan.width
        self.height = plan.height
        self.fps = FPS
        self.first_frame = 0
        W, H = plan.width, plan.height
        self.roi = plan.roi if plan.roi is not None else Box(0, 0, W, H).to_polygon()

    # ------------------------------------------------------------------ frames
    def _read(self, index: int) -> Frame:
        return Frame(index, index, render.render_frame(self.plan, index, self.seed), None)

    def _check(self, index: int) -> int:
        if index < 0:
            index += self.n_frames
        if not 0 <= index < self.n_frames:
            raise SequenceError(f"{self.name}: frame index {index} out of range "
                                f"0..{self.n_frames - 1}.")
        return index

    def geometry(self, index: int) -> dict[int, PersonGeom]:
        """Per-person geometry of frame ``index`` (people at least partly in the image)."""
        index = self._check(index)
        return render.geometry(self.plan, render.layers_at(self.plan, index))

    def masks(self, index: int) -> dict[int, tuple[Mask, Mask]]:
        """Target id → (visible mask, full mask) in frame ``index``, clipped to the image."""
        return {pid: (g.visible, g.full) for pid, g in self.geometry(index).items()}

    def class_truth(self, index: int) -> np.ndarray:
        """(H, W) uint8 per-pixel truth classes: 0 background, 1 person, 2 shadow,
        3 highlight, 4 overlay (the clock; outside the ROI)."""
        return render.class_map(self.plan, self._check(index))

    def background(self, index: int, *, exact: bool = False) -> np.ndarray:
        """The clean background of frame ``index`` (its illumination included; no people,
        shadows, highlights, noise or overlay): (H, W, 3) RGB, uint8 rounded, or float32
        when ``exact``."""
        bg = render.clean_background(self.plan, self._check(index))
        return bg.astype(np.float32) if exact else np.clip(np.rint(bg), 0, 255).astype(np.uint8)

    def illumination(self, index: int) -> float:
        """Global illumination gain of frame ``index`` (1 = nominal)."""
        index = self._check(index)
        return 1.0 if self.plan.gain is None else float(self.plan.gain[index])

    # ------------------------------------------------------------------ ground truth
    @cached_property
    def _truth(self) -> tuple[list[dict[int, PersonGeom]], EventResult, list]:
        geoms, poses = [], []
        for t in range(self.n_frames):
            layers = render.layers_at(self.plan, t)
            geoms.append(render.geometry(self.plan, layers))
            poses.append({layer.pid: layer.pose for layer in layers})
        return geoms, derive_events(geoms, self.event_config), poses

    def events(self) -> EventResult:
        return self._truth[1]

    def ground_truth(self) -> Annotation:
        """Exact ground truth (``Source.SYNTHETIC``, ``first_frame = 0``): per person and
        frame the full ellipse and box, the full silhouette's contour, visibility and
        occlusion flags with the occluded regions, head and feet points; per group and
        frame the union box and members; the derived events."""
        return self._annotation

    @cached_property
    def _annotation(self) -> Annotation:
        geoms, result, poses = self._truth
        cfg = self.event_config
        records: list[TargetRecord] = []
        for t, frame in enumerate(geoms):
            for pid, g in frame.items():
                hidden = g.hidden_fraction
                occluded = pid in result.occluded[t]
                pose = poses[t][pid]
                hx, hy = head_point(pose)
                contour = mask_polygons(g.full)
                a = {"hidden_fraction": f"{hidden:.4f}", "inside": "1" if g.inside else "0"}
                if g.occluders:
                    a["occluded_by"] = " ".join(map(str, g.occluders))
                records.append(TargetRecord(
                    frame=t, target_id=pid, kind=Kind.SINGLE, ellipse=g.ellipse,
                    box=g.full.bounding_box(), contour=contour[0] if contour else None,
                    visible=g.visible.area > 0, occluded=occluded,
                    occluded_regions=mask_polygons(g.full.difference(g.visible)) if occluded
                    else (),
                    parts=(("head", hx, hy), ("feet", pose.x, pose.y)),
                    source=Source.SYNTHETIC, attributes=attrs(a)))
        records.extend(group_records(geoms, result))
        targets = [Target(p.pid, Kind.SINGLE, p.label, attributes=attrs(
            {"torso": _hex(p.look.torso), "legs": _hex(p.look.legs)})) for p in self.plan.people
            if any(p.pid in f for f in geoms)]
        members: dict[int, set[int]] = {}
        for states in result.groups:
            for gid, st in states.items():
                members.setdefault(gid, set()).update(st.members)
        targets += [Target(gid, Kind.GROUP, "group", tuple(sorted(m)))
                    for gid, m in sorted(members.items())]
        info = SequenceInfo(name=self.name, width=self.width, height=self.height, fps=self.fps,
                            first_frame=0, n_frames=self.n_frames)
        prov = Provenance("hmtt.datasets.synth", __version__, attrs({
            "scenario": self.scenario, "seed": self.seed, "size": f"{self.width}x{self.height}",
            "n_frames": self.n_frames, "safety_scale": cfg.safety_scale,
            "group_frames": cfg.group_frames, "occlusion_min": cfg.occlusion_min,
            "occlusion_release": cfg.occlusion_release,
            "touch_gap": cfg.touch_gap}))
        roi = " ".join(f"{x:g},{y:g}" for x, y in self.roi.points)
        return Annotation(info, tuple(targets), tuple(records), result.events, prov,
                          attrs({"roi": roi}))


def _hex(c) -> str:
    return "#" + "".join(f"{int(round(v)):02x}" for v in c)


def generate(scenario: str, *, seed: int = 0, size: tuple[int, int] = (384, 288),
             n_frames: int | None = None, event_config: EventConfig = EventConfig()
             ) -> SynthScene:
    """Generate a built-in synthetic scene.

    Parameters
    ----------
    scenario : str
        One of :data:`SCENARIOS` (``pf-crossing``, ``groups``, ``conditions``).
    seed : int
        Colours, textures, gait phases, background texture and sensor noise; same seed ⇒
        byte-identical frames and ground truth. Trajectories are fixed by the scenario.
    size : (width, height)
        Frame size in pixels (everything scales with it; 384×288 default, 768×576 PAL).
    n_frames : int, optional
        Frame count (default: the scenario's, 300). Past a scenario's script people stand
        still at their last waypoint or are gone.
    event_config : EventConfig
        Parameters of the event definitions.

    Raises
    ------
    ConfigError
        Unknown scenario, or a bad size, seed or frame count.
    """
    if scenario not in BUILDERS:
        raise ConfigError(f"unknown synthetic scenario {scenario!r}; built-in scenarios: "
                          f"{', '.join(sorted(SCENARIOS))}.")
    try:
        W, H = (int(size[0]), int(size[1]))
    except (TypeError, ValueError, IndexError):
        raise ConfigError(f"size must be (width, height). Got {size!r}.") from None
    if not (MIN_SIZE <= W <= MAX_SIZE and MIN_SIZE <= H <= MAX_SIZE):
        raise ConfigError(f"size must be within {MIN_SIZE}..{MAX_SIZE} pixels per side. "
                          f"Got {W}x{H}.")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer. Got {seed!r}.")
    n = DEFAULT_FRAMES[scenario] if n_frames is None else n_frames
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError(f"n_frames must be a positive integer. Got {n_frames!r}.")
    rng = np.random.default_rng([int(seed), zlib.crc32(scenario.encode())])
    plan = BUILDERS[scenario](rng, W, H, int(n))
    return SynthScene(plan, int(seed), event_config)


def _png(image: np.ndarray) -> bytes:
    img = image[..., ::-1] if image.ndim == 3 else image
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(img), [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise OSError("PNG encoding failed")
    return buf.tobytes()


INCOMPLETE_MARKER = ".hmtt-synth-incomplete"  # present while write_scene runs


def write_scene(scene: SynthScene, out_dir: str | os.PathLike[str], *, quiet: bool = False,
                masks: bool = False) -> Path:
    """Write ``out_dir/frames/frame_000000.png`` … (lossless PNG, deterministic bytes) and
    ``out_dir/gt.xml`` (hmtt XML). With ``masks``, also ``out_dir/masks/`` with a full and a
    visible 0/255 mask PNG per target and frame (``000012_003_full.png``,
    ``000012_003_visible.png``), referenced by the records' ``mask_file`` (full) and
    ``visible_mask_file`` attribute.

    Frames ``frame_NNNNNN.png`` left in ``frames/`` by an earlier, longer scene are
    removed (the folder must read as this scene). Returns the output folder. Every file
    is written atomically; while the scene is written the folder holds
    :data:`INCOMPLETE_MARKER` and no ``gt.xml``, so an interrupted run leaves a folder that
    :func:`hmtt.datasets.open_sequence` refuses rather than one mixing two scenes.
    """
    from hmtt._io import atomic_write_bytes
    from hmtt._progress import progress
    from hmtt.datasets.formats import save_annotation  # sibling module, loaded on use

    out = Path(out_dir)
    (out / "frames").mkdir(parents=True, exist_ok=True)
    # an interrupted run must not leave a folder that reads as a scene (new frames beside
    # an earlier run's ground truth): the marker is removed only once gt.xml is written
    atomic_write_bytes(out / INCOMPLETE_MARKER, b"hmtt-data synth is writing this folder\n")
    (out / "gt.xml").unlink(missing_ok=True)
    # frames left by an earlier, longer run would make the folder read as a longer sequence
    for old in (out / "frames").glob("frame_*.png"):
        m = _FRAME_NAME.fullmatch(old.name)
        if m and int(m.group(1)) >= scene.n_frames:
            old.unlink()
    for frame in progress(scene, total=len(scene), desc=f"synth {scene.scenario}", quiet=quiet):
        atomic_write_bytes(out / "frames" / f"frame_{frame.index:06d}.png", _png(frame.image))
    ann = scene.ground_truth()
    if masks:
        (out / "masks").mkdir(exist_ok=True)
        W, H = scene.width, scene.height
        recs = []
        geoms = scene._truth[0]
        for r in ann.records:
            if r.kind != Kind.SINGLE:
                recs.append(r)
                continue
            g = geoms[r.frame][r.target_id]
            stem = f"masks/{r.frame:06d}_{r.target_id:03d}"
            atomic_write_bytes(out / f"{stem}_full.png",
                               _png(g.full.to_full(W, H).astype(np.uint8) * 255))
            atomic_write_bytes(out / f"{stem}_visible.png",
                               _png(g.visible.to_full(W, H).astype(np.uint8) * 255))
            recs.append(r.replace(mask_file=f"{stem}_full.png", attributes=attrs(
                dict(r.attributes) | {"visible_mask_file": f"{stem}_visible.png"})))
        ann = ann.with_records(recs)
    save_annotation(ann, out / "gt.xml", "hmtt")
    (out / INCOMPLETE_MARKER).unlink()
    return out
