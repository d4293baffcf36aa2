"""Quality figures of the detection level and the low-level trackers (issue 3).

Synthetic scenes (exact truth): foreground precision/recall/F1 against the visible
ground-truth masks (inside the ROI), of the fused foreground mask (``fg_*``) and of the
filtered mask whose pixels are grouped into blobs (``filtered_*``), the share of ground-truth shadow (highlight) pixels
classed as shadow (highlight), and identity switches of confirmed LLTs on isolated
targets (fully inside the image, no other person within 10 px; a switch is a change of
the matched LLT between consecutive matched frames of one isolated stretch).

Real sequences: MOTA and IDF1 of the confirmed LLTs against the ground truth (boxes,
IoU 0.5, via hmtt.evaluate), LLTs created per ground-truth person, and distinct
confirmed LLTs matched per person. They are read from the real data (``--shared-data
DIR``, else ``$SHARED_DATA``, else ../shared/data); an absent one is skipped with a line on
stderr.

Usage::

    python bench/bench_llt_quality.py [--synthetic] [--real] [--json] [--seeds 0,1,2] [--switches]
    python bench/bench_llt_quality.py --real --shared-data DIR
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

ROOT = Path(__file__).resolve().parents[1]


def _match(gt_boxes: dict[int, tuple], pred_boxes: dict[int, tuple], thr: float = 0.5):
    from hmtt.geometry import iou_boxes

    if not gt_boxes or not pred_boxes:
        return {}
    g, p = list(gt_boxes), list(pred_boxes)
    iou = iou_boxes([gt_boxes[k] for k in g], [pred_boxes[k] for k in p])
    r, c = linear_sum_assignment(-iou)
    return {g[i]: p[j] for i, j in zip(r, c) if iou[i, j] >= thr}


def synthetic(scenario: str, seed: int = 0, config=None, *, show_switches: bool = False) -> dict:
    from hmtt.datasets.synth import HIGHLIGHT, OVERLAY, SHADOW, generate
    from hmtt.detection.classes import PixelClass
    from hmtt.detection.regions import SceneRegions
    from hmtt.lowlevel.pipeline import track_sequence

    scene = generate(scenario, seed=seed)
    w, h = scene.width, scene.height
    gt = scene.ground_truth()
    tp = fp = fn = 0
    ctp = cfp = cfn = 0
    sh = sh_ok = hl = hl_ok = 0
    runs: dict[int, list] = {}
    switches = 0
    isolated_frames = 0
    created = set()
    for step in track_sequence(scene, config, regions=SceneRegions(roi=scene.roi)):
        i = step.frame.index
        truth = scene.class_truth(i)
        inroi = truth != OVERLAY
        vis = np.zeros((h, w), bool)
        for _, (v, _f) in scene.masks(i).items():
            vis |= v.to_full(w, h)
        fg = step.detection.foreground
        tp += int((fg & vis & inroi).sum())
        fp += int((fg & ~vis & inroi).sum())
        fn += int((~fg & vis & inroi).sum())
        bm = step.detection.blob_mask
        ctp += int((bm & vis & inroi).sum())
        cfp += int((bm & ~vis & inroi).sum())
        cfn += int((~bm & vis & inroi).sum())
        cm = step.detection.class_map
        m = truth == SHADOW
        sh += int(m.sum())
        sh_ok += int((m & (cm == PixelClass.S)).sum())
        m = truth == HIGHLIGHT
        hl += int(m.sum())
        hl_ok += int((m & (cm == PixelClass.H)).sum())
        created.update(step.tracks.created)
        recs = [r for r in gt.records_at(step.frame.number) if r.kind.value == "single"]
        boxes = {r.target_id: r.box.xywh for r in recs if r.box is not None}
        preds = {t.track_id: t.box.xywh for t in step.tracks.confirmed}
        matched = _match(boxes, preds)
        for tid, (x, y, bw, bh) in boxes.items():
            inside = x >= 1 and y >= 1 and x + bw <= w - 1 and y + bh <= h - 1
            alone = all(not (x - 10 < ox + ow and ox - 10 < x + bw and y - 10 < oy + oh
                             and oy - 10 < y + bh)
                        for oid, (ox, oy, ow, oh) in boxes.items() if oid != tid)
            run = runs.setdefault(tid, [None])
            if not (inside and alone):
                run[0] = None  # the stretch ends
                continue
            isolated_frames += 1
            llt = matched.get(tid)
            if llt is None:
                continue
            if run[0] is not None and run[0] != llt:
                switches += 1
                if show_switches:
                    print(f"switch: {scenario} seed {seed} person {tid} frame {step.frame.number}: "
                          f"LLT {run[0]} -> {llt}, box {[round(v) for v in (x, y, bw, bh)]}",
                          file=sys.stderr)
            run[0] = llt
    p = tp / max(tp + fp, 1)
    r = tp / max(tp + fn, 1)
    cp = ctp / max(ctp + cfp, 1)
    cr = ctp / max(ctp + cfn, 1)
    return {"scenario": scenario, "seed": seed, "fg_precision": round(p, 4),
            "fg_recall": round(r, 4), "fg_f1": round(2 * p * r / max(p + r, 1e-12), 4),
            "filtered_precision": round(cp, 4), "filtered_recall": round(cr, 4),
            "filtered_f1": round(2 * cp * cr / max(cp + cr, 1e-12), 4),
            "shadow_share": round(sh_ok / sh, 4) if sh else None,
            "highlight_share": round(hl_ok / hl, 4) if hl else None,
            "isolated_target_frames": isolated_frames,
            "isolated_identity_switches": switches, "llts_created": len(created),
            "gt_people": len(gt.target_ids())}


def real(name: str, spec: str, gt_path: str | None, regions: str | None, config=None) -> dict:
    from hmtt.annotations import Annotation, Kind, Source, TargetRecord
    from hmtt.datasets import open_sequence
    from hmtt.datasets.formats import load_annotation
    from hmtt.detection.regions import load_regions
    from hmtt.evaluate import EvalConfig, score
    from hmtt.lowlevel.pipeline import track_sequence

    seq = open_sequence(spec)
    gt = load_annotation(gt_path) if gt_path else seq.ground_truth()
    reg = load_regions(regions) if regions else None
    records, created = [], set()
    t0 = time.perf_counter()
    for step in track_sequence(seq, config, regions=reg):
        created.update(step.tracks.created)
        for t in step.tracks.confirmed:
            records.append(TargetRecord(frame=step.frame.number, target_id=t.track_id,
                                        kind=Kind.SINGLE, ellipse=t.ellipse, box=t.box,
                                        source=Source.TRACKER))
    secs = time.perf_counter() - t0
    ids = sorted({r.target_id for r in records})
    # not marked level=llt: hmtt.evaluate would leave LLTs out as auxiliary tracks
    pred = Annotation(sequence=seq.info(), records=tuple(records))
    gt = gt.replace(sequence=seq.info()) if gt.sequence.n_frames is None else gt
    sc = score(gt, pred, config=EvalConfig(threshold=0.5))
    s = sc.summary()
    per = sc.trajectory.per_target
    n_people = len(per)
    matched_ids = [len(set(t["result_ids"])) for t in per]
    return {"sequence": name, "frames": len(seq), "MOTA": round(s["MOTA"], 4),
            "IDF1": round(s["IDF1"], 4), "FP": s["FP"], "FN": s["FN"], "IDSW": s["IDSW"],
            "gt_people": n_people, "llts_created": len(created),
            "llts_created_per_person": round(len(created) / max(n_people, 1), 2),
            "llts_confirmed": len(ids),
            "confirmed_llts_matched_per_person": matched_ids, "seconds": round(secs, 2)}


def main(argv=None) -> int:
    from hmtt.datasets.shared_data import SHARED_DATA_HELP, absent_reason, shared_data_dir

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--synthetic", action="store_true", help="only the synthetic scenes")
    ap.add_argument("--real", action="store_true", help="only CAVIAR and TUD-Campus")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--seeds", default="0",
                    help="seeds of the synthetic scenes, comma-separated (default 0: the figures of issue 3)")
    ap.add_argument("--config", default=None,
                    help="a TOML with [detection] and [lowlevel] tables instead of the defaults")
    ap.add_argument("--switches", action="store_true",
                    help="print each isolated-target identity switch (person, frame, LLTs) on stderr")
    ap.add_argument("--shared-data", type=Path, metavar="DIR", help=SHARED_DATA_HELP)
    a = ap.parse_args(argv)
    config = None
    if a.config:
        from hmtt.config import load_config
        from hmtt.lowlevel.pipeline import MotionTrackingConfig

        from hmtt.errors import ConfigError

        try:
            config = load_config(MotionTrackingConfig, a.config)
        except (ConfigError, OSError) as e:
            ap.error(f"--config: {e}")
    try:
        seeds = [int(v) for v in a.seeds.split(",")]
    except ValueError:
        ap.error(f"--seeds must be integers separated by commas. Got {a.seeds!r}.")
    both = not (a.synthetic or a.real)
    out: dict = {"synthetic": [], "real": []}
    if a.synthetic or both:
        for sc in ("conditions", "groups", "pf-crossing"):
            for seed in seeds:
                out["synthetic"].append(synthetic(sc, seed, config, show_switches=a.switches))
                if not a.json:
                    print(json.dumps(out["synthetic"][-1]), flush=True)
    if a.real or both:
        data = shared_data_dir(a.shared_data, root=ROOT)
        cav = data / "caviar_EnterExitCrossingPaths1front"
        tud = data / "tud_campus"
        cases = (("caviar_EnterExitCrossingPaths1front", cav, str(cav / "feecp1gt.xml"),
                  str(ROOT / "datasets/regions/caviar_EnterExitCrossingPaths1front.toml")),
                 ("tud_campus", tud, None, None))
        for name, folder, gt_path, regions in cases:
            if not folder.is_dir():
                print(f"{name}: skipped, {absent_reason(folder)}", file=sys.stderr)
                continue
            out["real"].append(real(name, str(folder), gt_path, regions, config))
            if not a.json:
                print(json.dumps(out["real"][-1]), flush=True)
    if a.json:
        print(json.dumps(out, indent=2))
    return 1 if a.real and not out["real"] else 0  # --real with no real sequence measured nothing


if __name__ == "__main__":
    sys.exit(main())
