"""The scripted session of issue 6 on a synthetic scene: import the exact ground truth,
damage it (deleted keyframes, swapped ids, a removed occlusion mark), repair it with edit
commands, interpolation and propagation, and score the result against the original."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hmtt.annotations import Kind, Source
from hmtt.cli.annotate import main
from hmtt.datasets.formats import load_annotation
from hmtt.evaluate import score
from hmtt.geometry import iou_box

EXAMPLES = Path(__file__).resolve().parents[2] / "annotate" / "examples"
REPAIRED = {3: range(40, 61), 4: range(90, 101)}  # frames rebuilt by interpolate / propagate


def _rec(ann, frame, tid):
    return next(r for r in ann.records_at(frame, Kind.SINGLE) if r.target_id == tid)


def test_damage_and_repair_a_synthetic_ground_truth(tmp_path, capsys):
    gt = tmp_path / "GT.xml"
    assert main(["init", "synth:groups:0", "--out", str(gt), "--from-sequence-gt", "-q"]) == 0
    original = load_annotation(gt)
    assert original.stats()["objects"] == 1122

    # ---- damage
    assert main(["apply", str(gt), str(EXAMPLES / "damage-groups.txt"), "-q"]) == 0
    damaged = load_annotation(gt)
    s = score(original, damaged).summary()
    # 32 records deleted (21 + 11), targets 1 and 2 switch once each: MOTA = 1 - 34/1122
    assert (s["FN"], s["FP"], s["IDSW"]) == (32, 0, 2)
    assert s["MOTA"] == pytest.approx(1 - 34 / 1122)
    assert not any(r.occluded for r in damaged.track(3))
    assert main(["review", str(gt), "--json", "--no-unreviewed"]) == 0
    found = {(i["check"], i["frame"], tuple(i["targets"]))
             for i in json.loads(capsys.readouterr().out)["issues"]}
    assert {("id-jump", 200, (1,)), ("id-jump", 200, (2,)), ("unmarked-gap", 40, (3,)),
            ("unmarked-gap", 90, (4,))} <= found

    # ---- repair: the example script, then the hidden parts redrawn frame by frame
    assert main(["apply", str(gt), str(EXAMPLES / "repair-groups.txt"), "-q"]) == 0
    regions = tmp_path / "regions.txt"
    regions.write_text("".join(
        f"occlude 3 {r.frame} " + " ".join(
            "--region '" + " ".join(f"{x!r},{y!r}" for x, y in p.points) + "'"
            for p in r.occluded_regions) + "\n"
        for r in original.track(3) if r.occluded))
    assert main(["apply", str(gt), str(regions), "-q"]) == 0
    repaired = load_annotation(gt)

    s = score(original, repaired).summary()
    assert (s["MOTA"], s["IDF1"], s["IDSW"], s["FN"], s["FP"]) == (1.0, 1.0, 0, 0, 0)
    # everything but the rebuilt frames is exactly the original (ids, occlusion regions,
    # parts, events, targets)
    rebuilt = {(f, Kind.SINGLE, t) for t, fs in REPAIRED.items() for f in fs}
    keep = lambda ann: [r for r in ann.records if (r.frame, r.kind, r.target_id) not in rebuilt]  # noqa: E731
    assert keep(repaired) == keep(original)
    assert repaired.events == original.events and repaired.targets == original.targets
    # the rebuilt frames: interpolated (target 3) and accepted tracker records (target 4)
    ious3 = [iou_box(_rec(original, f, 3).box, _rec(repaired, f, 3).box) for f in REPAIRED[3]]
    ious4 = [iou_box(_rec(original, f, 4).box, _rec(repaired, f, 4).box) for f in REPAIRED[4]]
    assert min(ious3) > 0.75 and min(ious4) > 0.9
    assert {_rec(repaired, f, 3).source for f in REPAIRED[3]} == {Source.INTERPOLATED}
    assert {_rec(repaired, f, 4).source for f in REPAIRED[4]} == {Source.MANUAL}

    # ---- the journal holds the whole session and undoes it
    assert main(["undo", str(gt), "-n", "3", "-q"]) == 0
    assert load_annotation(gt) == original
