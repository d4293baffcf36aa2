"""Quality bands on the synthetic `conditions` scene (exact truth): foreground F1 against
the visible masks, shadow/highlight pixels classed as such, no identity switch of
confirmed LLTs on isolated targets, on `conditions` and `pf-crossing`. The figures measured when the bands were set are in
docs/detection.md (bench/bench_llt_quality.py prints them)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from hmtt.detection.classes import PixelClass
from hmtt.detection.regions import SceneRegions
from hmtt.geometry import iou_boxes
from hmtt.lowlevel.pipeline import track_sequence

pytestmark = pytest.mark.slow


def _run(scenario: str):
    synth = pytest.importorskip("hmtt.datasets.synth")
    scene = synth.generate(scenario, seed=0)
    w, h = scene.width, scene.height
    gt = scene.ground_truth()
    n = dict(tp=0, fp=0, fn=0, ctp=0, cfp=0, cfn=0, sh=0, sh_ok=0, hl=0, hl_ok=0)
    switches, isolated = 0, 0
    last: dict[int, int | None] = {}
    for step in track_sequence(scene, regions=SceneRegions(roi=scene.roi)):
        i = step.frame.index
        truth = scene.class_truth(i)
        inroi = truth != synth.OVERLAY
        vis = np.zeros((h, w), bool)
        for v, _ in scene.masks(i).values():
            vis |= v.to_full(w, h)
        for key, m in (("", step.detection.foreground), ("c", step.detection.blob_mask)):
            n[key + "tp"] += int((m & vis & inroi).sum())
            n[key + "fp"] += int((m & ~vis & inroi).sum())
            n[key + "fn"] += int((~m & vis & inroi).sum())
        cm = step.detection.class_map
        n["sh"] += int((truth == synth.SHADOW).sum())
        n["sh_ok"] += int(((truth == synth.SHADOW) & (cm == PixelClass.S)).sum())
        n["hl"] += int((truth == synth.HIGHLIGHT).sum())
        n["hl_ok"] += int(((truth == synth.HIGHLIGHT) & (cm == PixelClass.H)).sum())
        boxes = {r.target_id: r.box.xywh for r in gt.records_at(step.frame.number)
                 if r.kind.value == "single" and r.box is not None}
        preds = {t.track_id: t.box.xywh for t in step.tracks.confirmed}
        match = {}
        if boxes and preds:
            g, p = list(boxes), list(preds)
            iou = iou_boxes([boxes[k] for k in g], [preds[k] for k in p])
            r, c = linear_sum_assignment(-iou)
            match = {g[a]: p[b] for a, b in zip(r, c) if iou[a, b] >= 0.5}
        for tid, (x, y, bw, bh) in boxes.items():
            inside = x >= 1 and y >= 1 and x + bw <= w - 1 and y + bh <= h - 1
            alone = all(not (x - 10 < ox + ow and ox - 10 < x + bw and y - 10 < oy + oh
                             and oy - 10 < y + bh)
                        for oid, (ox, oy, ow, oh) in boxes.items() if oid != tid)
            if not (inside and alone):
                last[tid] = None
                continue
            isolated += 1
            if tid in match:
                if last.get(tid) is not None and last[tid] != match[tid]:
                    switches += 1
                last[tid] = match[tid]
    return n, switches, isolated


@pytest.fixture(scope="module")
def conditions_run():
    return _run("conditions")


def _f1(tp, fp, fn):
    p, r = tp / (tp + fp), tp / (tp + fn)
    return 2 * p * r / (p + r)


def test_foreground_f1_against_visible_masks(conditions_run):
    n, _, _ = conditions_run
    # measured 0.801 (fused mask) and 0.862 (filtered mask)
    assert 0.78 <= _f1(n["tp"], n["fp"], n["fn"]) <= 0.83
    assert 0.84 <= _f1(n["ctp"], n["cfp"], n["cfn"]) <= 0.89


def test_shadows_and_highlights_classed_as_such(conditions_run):
    n, _, _ = conditions_run
    assert n["sh"] > 10000 and n["hl"] > 10000
    assert 0.87 <= n["sh_ok"] / n["sh"] <= 0.92  # measured 0.894
    assert 0.61 <= n["hl_ok"] / n["hl"] <= 0.67  # measured 0.637


def test_no_identity_switch_on_isolated_targets(conditions_run):
    _, switches, isolated = conditions_run
    # measured 0 (409 isolated frames). At the illumination ramp (frames 140-160) target
    # 3's knees turn into shadow and its blob splits into torso and feet: the fragments
    # are merged inside its LLT's gate, and once the feet are gone too the confirmed LLT
    # coasts two frames and keeps the torso (LowLevelConfig.merge_fragments,
    # split_coast_frames); without them a new LLT took over (1 switch)
    assert isolated > 400 and switches == 0


def test_no_identity_switch_on_the_noisy_crossing_scene():
    # pf-crossing (Chapter 4 scene, strong sensor noise, camouflage strips): measured 0
    # switches in 536 isolated frames (4 before fragments merging / split rules, 2 before
    # the split rule covered once-confirmed tentative LLTs, 1 before ghosts were handed
    # back): target 1 sways during training, so the model learns it; the ghost it leaves
    # is handed back at frame 67 (GhostMonitor), before the target sways back over it at
    # frame 72 (the merged blob used to start a new LLT)
    _, switches, isolated = _run("pf-crossing")
    assert isolated > 500 and switches == 0
