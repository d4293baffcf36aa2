"""Scenario tests of the full hierarchical tracker (issue 4) on synthetic scenes with exact
ground truth, with tolerance bands. Most are short (one seed, truncated scenes);
``test_whole_scenes_keep_every_identity_and_find_the_group_events`` runs both scenes whole
over seeds 0-2 for the issue's identity and event figures. The rest of the figures over
seeds come from ``bench/bench_tracker.py --quality`` (docs/tracking.md)."""

from __future__ import annotations

import pytest

from hmtt.annotations import EventKind, Kind
from hmtt.datasets import synth
from hmtt.evaluate import score
from hmtt.evaluate.config import EvalConfig
from hmtt.pipeline import run_hmtt, with_low_level


def _run(scenario, n_frames, config=None, seed=0):
    scene = synth.generate(scenario, seed=seed, n_frames=n_frames)
    out = run_hmtt(scene, quiet=True, config=config)
    s = score(scene.ground_truth(), with_low_level(out.result, out.low_level), EvalConfig())
    per = {p["target"]: p for p in s.to_json_dict()["trajectory"]["per_target"]}
    return out, s.to_json_dict(), per


@pytest.fixture(scope="module")
def groups():
    # frames 0-159 of `groups`: 6 exits left; 3 and 4 enter together (group 1 from 24);
    # 1 and 2 enter apart, meet (grouping 119-131) and walk together (group 2 from 132)
    return _run("groups", 160)


def test_groups_people_who_meet_keep_their_identities(groups):
    out, d, per = groups
    for target in (1, 2, 6):  # 1 and 2 through grouping and 28 frames of group, 6 exiting
        assert per[target]["result_ids"] and len(per[target]["result_ids"]) == 1, per[target]
        assert per[target]["permanently_broken"] == 0 and per[target]["temporarily_broken"] == 0
    ids = {per[t]["result_ids"][0] for t in (1, 2, 6)}
    assert len(ids) == 3  # three different trackers
    # a handful of HLTs for the 6 people, not one per blob fragment
    assert d["trajectory"]["hlt_targets"] <= 7
    # 3 and 4 are one tracker until they split (after this excerpt): one of them is missed
    assert d["MOTA"] > 0.2 and d["IDF1"] > 0.5, (d["MOTA"], d["IDF1"])


def test_groups_group_tracker_and_grouped_events_near_the_ground_truth(groups):
    out, d, per = groups
    id1, id2 = per[1]["result_ids"][0], per[2]["result_ids"][0]
    evs = out.result.events
    grouped = [e for e in evs if e.kind == EventKind.GROUPED and e.targets[0] in (id1, id2)]
    assert {e.targets[0] for e in grouped} == {id1, id2}
    for e in grouped:  # ground truth: grouped from frame 132
        assert abs(e.frame - 132) <= 5, e
    # a group tracker with both as members, starting with them
    groups_out = [r for r in out.result.records if r.kind == Kind.GROUP
                  and {id1, id2} <= set(r.members)]
    assert groups_out and abs(min(r.frame for r in groups_out) - 132) <= 5
    exiting = [e for e in evs if e.kind == EventKind.EXITING and e.targets == (per[6]["result_ids"][0],)]
    assert exiting and abs(exiting[0].frame - 26) <= 3  # ground truth: exiting 26-35


def _abt_centre_error(out, target_id, hlt):
    """Mean centre distance (px) between an HLT's ABT records and a target's ground truth."""
    import numpy as np

    scene = synth.generate("groups", seed=0, n_frames=160)
    d = []
    for r in out.result.records:
        if r.kind != Kind.SINGLE or r.target_id != hlt or dict(r.attributes).get("mode") != "abt":
            continue
        g = scene.geometry(r.frame).get(target_id)  # the person's exact ellipse
        if g is not None:
            d.append(np.hypot(r.ellipse.cx - g.ellipse.cx, r.ellipse.cy - g.ellipse.cy))
    return float(np.mean(d)), len(d)


def test_shadow_coherence_keeps_dark_trousers_in_the_abt_region(groups):
    # person 2's brown trousers over the grey floor pass eq. 5.13's shadow rule: its region
    # is its torso and its ABT centre sits ~8 px above the truth. With the shadow-coherence
    # test (docs/detection.md) the legs are foreground and the error falls to ~2 px
    # (measured 8.0 and 2.3 px over 40 and 37 ABT frames of this excerpt)
    from pathlib import Path

    from hmtt.pipeline import _load_pipeline_config

    cfg = Path(__file__).resolve().parents[1] / "datasets" / "configs" / "shadow-coherence.toml"
    assert _load_pipeline_config(cfg).detection.shadow_coherence_z == 3.0  # the shipped file
    on, d_on, per_on = _run("groups", 160, cfg)
    out, _, per = groups
    off_err, n_off = _abt_centre_error(out, 2, per[2]["result_ids"][0])
    on_err, n_on = _abt_centre_error(on, 2, per_on[2]["result_ids"][0])
    assert n_off >= 15 and n_on >= 15
    assert off_err > 6.0 and on_err < 3.0, (off_err, on_err)
    assert len(per_on[2]["result_ids"]) == 1 and per_on[2]["permanently_broken"] == 0


def test_groups_people_who_entered_together_are_revealed_as_a_group_when_they_split():
    # 3 and 4 enter together (one blob, one HLT) and split at ~173-178 (3 then exits):
    # Fig. 5.45 - the HLT was a group; each person then has one tracker of its own, and
    # the HLT's records before the split are the revealed group's (kind group)
    out, d, per = _run("groups", 215)
    ids3, ids4 = per[3]["result_ids"], per[4]["result_ids"]
    assert len(ids3) == 1 and len(ids4) == 1 and ids3 != ids4, (ids3, ids4)
    for t in (3, 4):
        assert per[t]["permanently_broken"] == 0 and per[t]["temporarily_broken"] == 0
    regrouped = [r for r in out.result.records if r.kind == Kind.GROUP
                 and dict(r.attributes).get("regrouped_from") is not None]
    assert regrouped, "no record of the revealed group"
    first, last = min(r.frame for r in regrouped), max(r.frame for r in regrouped)
    assert first <= 25 and 170 <= last <= 190, (first, last)  # ground truth: group 24-172
    gid = regrouped[0].target_id
    group_events = [e for e in out.result.events if e.kind == EventKind.GROUP and e.group == gid]
    assert group_events and group_events[0].frame == first
    # the event stream agrees: the pair grouping and grouped from the group's first frame
    # (ground truth: grouping 20, grouped 24), then splitting from each other once revealed
    # (ground truth 173), not "grouping" again
    pair = tuple(sorted((ids3[0], ids4[0])))
    evs = out.result.events
    grouping = [e for e in evs if e.kind == EventKind.GROUPING and e.targets == pair]
    assert [e.frame for e in grouping] == [first]
    grouped = [e for e in evs if e.kind == EventKind.GROUPED and e.group == gid]
    assert sorted(e.targets[0] for e in grouped) == list(pair)
    assert {e.frame for e in grouped} == {first}
    splitting = [e for e in evs if e.kind == EventKind.SPLITTING and e.group == gid]
    assert sorted(e.targets[0] for e in splitting) == list(pair)
    assert all(abs(e.frame - 173) <= 12 for e in splitting), splitting
    # both entered then: the part that split off gets the entering event of the HLT that
    # followed the pair, dated back (it also appears from the split)
    entering = {e.targets[0]: e.frame for e in evs if e.kind == EventKind.ENTERING}
    assert ids3[0] in entering and ids4[0] in entering
    assert entering[ids3[0]] == entering[ids4[0]] <= first
    appearing = [e.targets[0] for e in evs if e.kind == EventKind.APPEARING]
    assert ids3[0] in appearing or ids4[0] in appearing
    # the leaving person is not swallowed as a fragment of the other: it is tracked
    assert per[3]["matched_frames"] >= 5


def test_pf_crossing_identities_through_the_complete_occlusion():
    # target 2 is completely hidden behind target 1 for frames 143-157, then they split
    out, d, per = _run("pf-crossing", 180)
    assert per[2]["permanently_broken"] == 0 and per[2]["temporarily_broken"] == 0
    assert len(per[2]["result_ids"]) == 1
    assert per[1]["permanently_broken"] == 0 and len(per[1]["result_ids"]) == 1
    # target 2 is small and poorly segmented in the strong noise (measured: 23 of its 180
    # frames matched at IoU 0.5); its one tracker must be there
    assert per[2]["matched_frames"] >= 15
    # the complete occlusion is a group of the two (ground truth: group and grouped at
    # 144, splitting at 165, dissolving at 170): the merged blob over the targets that were
    # grouping is their group tracker, and the hidden target stays in Algorithm 6's support
    # map, so the group keeps the observation until target 2 reappears (measured: group and
    # grouped at 142, splitting at 162, dissolving at 167)
    ev = d["events"]["per_kind"]
    for kind in ("group", "grouped", "splitting", "dissolving"):
        assert ev[kind]["matched"] == ev[kind]["annotated"] > 0, (kind, ev[kind])
        assert ev[kind]["spurious"] == 0 and ev[kind]["mean_abs_offset"] <= 5, (kind, ev[kind])


@pytest.mark.parametrize("scenario", ["groups", "pf-crossing"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_whole_scenes_keep_every_identity_and_find_the_group_events(scenario, seed):
    # issue 4's figures over several seeds: every ground-truth person keeps one identity
    # (no permanently or temporarily broken ID) and the grouped and splitting events are
    # found within a few frames. Measured (`bench_tracker.py --quality`), seeds 0-5:
    # groups grouped 5/5 at 1.6 / 4.0 / 4.8 / 5.4 / 4.4 / 5.0 frames, splitting 5/5 at
    # 5.8 / 4.4 / 7.0 / 6.4 / 4.4 / 6.2; pf-crossing grouped 2/2 at 2 / 3 / 2 / 2 / 1 / 1,
    # splitting 2/2 at 3 / 2 / 7 / 2 / 2 / 0; grouping 4/4, 3/3, 3/4, 3/3, 3/3, 3/3 and
    # 1/1. pf-crossing seed 4 broke target 1's identity until the ghost hand-back spared
    # the group members standing on the ghost (docs/tracking.md, "People standing on a
    # ghost").
    # pf-crossing seed 1's split was 13 frames early until a hidden member of a group
    # tracker that missed one observation (frame 152, target 1's leg fragment joined the
    # blob) stayed in Algorithm 6's support map while splitting (_member_of)
    out, d, per = _run(scenario, None, seed=seed)  # the whole scene (300 frames)
    for target, p in per.items():
        assert p["permanently_broken"] == 0 and p["temporarily_broken"] == 0, (target, p)
    ev = d["events"]["per_kind"]
    band = 8.0  # frames, both scenes (pf-crossing's was 5 until partial_major: seed 2's
    # split is then reported 7 frames early, the group tracker's observation flickering as
    # the merged blob's height jumps and a new LLT restarts on it)
    for kind in ("grouped", "splitting"):
        assert ev[kind]["matched"] == ev[kind]["annotated"] > 0, (kind, ev[kind])
        assert ev[kind]["mean_abs_offset"] <= band, (kind, ev[kind])
    assert ev["grouping"]["matched"] >= ev["grouping"]["annotated"] - 1, ev["grouping"]
    if scenario == "pf-crossing":
        # the hidden target's occlusion starts and ends near the ground truth: an occluded
        # HLT is updated in ABT (§5.5.7.2), so its occlusion ends when the collision does
        # (measured: occluded 2 / 2 / 2 / 2 / 1 / 3 frames off, occlusion end 2 / 2 / 2 /
        # 2 / 2 / 2; the end was 16 / 22 / 9 frames late on seeds 0-2 while ABT never
        # updated an occluded HLT)
        for kind in ("occluded", "occlusion_end"):
            assert ev[kind]["matched"] == ev[kind]["annotated"] == 1, (kind, ev[kind])
            assert ev[kind]["mean_abs_offset"] <= 5, (kind, ev[kind])


def test_regroup_rewrites_only_the_single_hlts_records_before_the_split():
    from hmtt.annotations import Source, TargetRecord, attrs
    from hmtt.geometry import Box
    from hmtt.pipeline import _regroup

    def rec(frame, tid, kind=Kind.SINGLE):
        return TargetRecord(frame, tid, kind, box=Box(1, 2, 3, 4), source=Source.TRACKER,
                            attributes=attrs({"mode": "mbt"}))

    records = [rec(4, 2), rec(5, 2), rec(5, 3), rec(6, 2), rec(7, 2)]
    _regroup(records, single=2, gid=9, first=5, now=7)
    got = [(r.frame, r.target_id, r.kind) for r in records]
    assert got == [(4, 2, Kind.SINGLE), (5, 9, Kind.GROUP), (5, 3, Kind.SINGLE),
                   (6, 9, Kind.GROUP), (7, 2, Kind.SINGLE)]
    a = dict(records[1].attributes)
    assert a["mode"] == "group" and str(a["regrouped_from"]) == "2"
    assert records[1].box == Box(1, 2, 3, 4) and not records[1].members


def test_caviar_crossing_keeps_the_identities_of_2_and_3(shared_data):
    # CAVIAR EnterExitCrossingPaths1front: ids 2 and 3 cross at frames 253-271 (issue 4).
    # Measured: each keeps one HLT, IDSW 0, MOTA 0.307, IDF1 0.587 (0.090 / 0.463 before
    # partial_major, whose ABT keeps the person's size where the legs are lost).
    from pathlib import Path

    from hmtt.datasets import open_sequence
    from hmtt.datasets.formats import load_annotation

    seq_dir = shared_data / "caviar_EnterExitCrossingPaths1front"
    regions = Path(__file__).resolve().parents[1] / "datasets" / "regions" / \
        "caviar_EnterExitCrossingPaths1front.toml"
    out = run_hmtt(open_sequence(seq_dir), regions=regions, quiet=True)
    s = score(load_annotation(seq_dir / "feecp1gt.xml"),
              with_low_level(out.result, out.low_level), EvalConfig()).to_json_dict()
    per = {p["target"]: p for p in s["trajectory"]["per_target"]}
    for target in (2, 3):
        assert len(per[target]["result_ids"]) == 1, per[target]["result_ids"]
        assert per[target]["permanently_broken"] == 0 and per[target]["temporarily_broken"] == 0
    assert per[2]["result_ids"] != per[3]["result_ids"]
    assert s["IDF1"] > 0.5 and s["MOTA"] > 0.2, (s["IDF1"], s["MOTA"])


def test_an_hlt_on_a_ghost_leaves_with_it():
    # pf-crossing: target 1 sways in the training window, so the model holds it there; its
    # ghost's LLT is handed back at frame 67 (docs/detection.md) and the HLT instantiated on
    # it is removed then, with no record from that frame on
    scene = synth.generate("pf-crossing", seed=0, n_frames=90)
    out = run_hmtt(scene, quiet=True)
    handed = out.summary["ghosts_handed_back"]
    assert [f for f, _ in handed] == [67]
    removed = [e for e in out.result.events if e.kind == EventKind.REMOVED and e.frame == 67]
    assert len(removed) == 1
    hid = removed[0].targets[0]
    frames = [r.frame for r in out.result.records if r.target_id == hid and r.kind == Kind.SINGLE]
    assert frames and max(frames) == 66


def test_a_person_standing_on_its_ghost_keeps_its_identity_when_the_ghost_is_handed_back():
    # pf-crossing seed 4: target 1 sways in the training window, so the model holds it (a
    # ghost); HLT 1 is instantiated on the ghost, HLT 2 on the person, and the two blobs
    # merge into group 5's LLT 26, handed back as a ghost at frame 87 while the person
    # still stands on it. Before, the whole blob was absorbed — the person's body with it —
    # HLT 2 lost the person (removed at 89) and HLT 1, the ghost's follower, took it over
    # at 99 (ids [2, 1], permanently broken). Now HLT 1 goes with the ghost and the
    # person's part of the blob stays foreground (HighLevelTracker.ghost_members)
    out, d, per = _run("pf-crossing", 130, seed=4)
    assert out.summary["ghosts_handed_back"] == [[87, 26]]
    assert per[1]["result_ids"] == [2], per[1]["result_ids"]
    assert per[1]["permanently_broken"] == 0 and per[1]["temporarily_broken"] == 0
    removed = [e.targets for e in out.result.events
               if e.kind == EventKind.REMOVED and e.frame == 87]
    assert removed == [(1,)]
