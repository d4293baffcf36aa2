"""The built-in synthetic scenes: determinism, exact ground truth and each scenario's story."""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
import pytest

from hmtt.annotations import EventKind, Kind, Source
from hmtt.datasets.sequence import Sequence
from hmtt.datasets.synth import (HIGHLIGHT, OVERLAY, PERSON, SCENARIOS, SHADOW, SynthScene,
                                 generate, write_scene)
from hmtt.errors import ConfigError
from hmtt.geometry import ellipse_from_mask


@pytest.fixture(scope="module")
def pf():
    return generate("pf-crossing")


@pytest.fixture(scope="module")
def groups():
    return generate("groups")


@pytest.fixture(scope="module")
def conditions():
    return generate("conditions")


def frames_hash(scene, indices) -> str:
    h = hashlib.sha256()
    for i in indices:
        h.update(scene[i].image.tobytes())
    return h.hexdigest()


def gt_hash(ann) -> str:
    return hashlib.sha256(repr((ann.sequence, ann.targets, ann.records, ann.events,
                                ann.provenance, ann.attributes)).encode()).hexdigest()


def test_scenarios_listed_and_defaults():
    assert set(SCENARIOS) == {"pf-crossing", "groups", "conditions"}
    s = generate("groups", n_frames=3)
    assert isinstance(s, SynthScene) and isinstance(s, Sequence)
    assert (s.width, s.height, s.n_frames, s.first_frame, s.fps) == (384, 288, 3, 0, 25.0)
    assert s[0].image.shape == (288, 384, 3) and s[0].image.dtype == np.uint8
    assert generate("pf-crossing").n_frames == 300


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_same_seed_byte_identical_and_random_access(scenario):
    a = generate(scenario, seed=7, n_frames=40)
    b = generate(scenario, seed=7, n_frames=40)
    idx = [0, 13, 39]
    assert frames_hash(a, idx) == frames_hash(b, idx)
    assert gt_hash(a.ground_truth()) == gt_hash(b.ground_truth())
    # frame i does not depend on frames rendered before it
    c = generate(scenario, seed=7, n_frames=40)
    for f in c.iter_range(0, 14):
        pass
    assert np.array_equal(c[13].image, generate(scenario, seed=7, n_frames=40)[13].image)
    other = generate(scenario, seed=8, n_frames=40)
    assert frames_hash(other, idx) != frames_hash(a, idx)


def test_frames_beyond_the_script_keep_people_standing():
    ann = generate("conditions", n_frames=305).ground_truth()
    last = ann.track(3)[-5:]
    assert [r.frame for r in last] == [300, 301, 302, 303, 304]
    assert len({r.feet for r in last}) == 1  # standing still at the last waypoint
    assert not ann.track(2) or ann.track(2)[-1].frame < 300  # 2 left the image before


def test_bad_parameters():
    with pytest.raises(ConfigError, match="groups"):
        generate("nope")
    with pytest.raises(ConfigError, match="10x10"):
        generate("groups", size=(10, 10))
    with pytest.raises(ConfigError, match="n_frames"):
        generate("groups", n_frames=0)
    with pytest.raises(ConfigError, match="seed"):
        generate("groups", seed=-1)


def test_ground_truth_is_exact_geometry(groups):
    ann = groups.ground_truth()
    assert ann.sequence.first_frame == 0 and ann.sequence.n_frames == 300
    assert all(r.source == Source.SYNTHETIC for r in ann.records)
    r3 = next(r for r in ann.records_at(160) if r.target_id == 3)
    vis3, full3 = groups.masks(160)[3]
    hidden3 = full3.area - vis3.area
    assert r3.occluded and hidden3 > 0.5 * full3.area
    assert 0.7 * hidden3 < sum(p.area for p in r3.occluded_regions) <= hidden3
    for t in (40, 140, 160, 200, 245):
        masks = groups.masks(t)
        recs = {r.target_id: r for r in ann.records_at(t, Kind.SINGLE)}
        assert set(recs) == set(masks)
        union_full = np.zeros((288, 384), bool)
        union_vis = np.zeros((288, 384), int)
        for pid, (vis, full) in masks.items():
            r = recs[pid]
            assert r.ellipse == ellipse_from_mask(full)
            assert r.box == full.bounding_box()
            assert vis.difference(full).area == 0
            assert r.visible == (vis.area > 0)
            hidden = 1 - vis.area / full.area
            cfg = groups.event_config
            if hidden >= cfg.occlusion_min:
                assert r.occluded
            if hidden < cfg.occlusion_release:
                assert not r.occluded
            union_full |= full.to_full(384, 288)
            union_vis += vis.to_full(384, 288)
            assert r.head is not None and r.feet is not None
            assert r.head[1] < r.feet[1]
        # visible masks partition the union of the silhouettes (exact depth order)
        assert union_vis.max() <= 1
        assert np.array_equal(union_vis.astype(bool), union_full)
        assert np.array_equal(groups.class_truth(t) == PERSON, union_full)
        # group records: box = union of member boxes
        for g in ann.records_at(t, Kind.GROUP):
            boxes = [recs[m].box for m in g.members]
            assert g.box.x == min(b.x for b in boxes)
            assert g.box.y + g.box.h == max(b.y + b.h for b in boxes)


def test_people_pixels_are_the_rendered_silhouettes(groups):
    # inside a silhouette the frame shows the person, outside it the background (+noise)
    t = 140
    img = groups[t].image.astype(float)
    bg = groups.background(t, exact=True)
    person = groups.class_truth(t) == PERSON
    diff = np.abs(img - bg).mean(axis=2)
    assert diff[~person].mean() < 4.0  # sensor noise sigma 3
    assert diff[person].mean() > 25.0


def test_pf_crossing_story(pf):
    ann = pf.ground_truth()
    assert ann.sequence.n_frames == 300 and ann.target_ids() == [1, 2]
    hidden = [r.frame for r in ann.track(2) if not r.visible]
    assert len(hidden) >= 5 and hidden == list(range(hidden[0], hidden[0] + len(hidden)))
    r = next(r for r in ann.track(2) if not r.visible)
    assert r.occluded and dict(r.attributes)["occluded_by"] == "1"
    assert abs(sum(p.area for p in r.occluded_regions) - r.contour.area) < 0.05 * r.contour.area
    occ = [e for e in ann.events if e.kind == EventKind.OCCLUDED and e.targets == (2,)]
    assert len(occ) == 1 and occ[0].partners == (1,)
    assert dict(occ[0].attributes)["max_hidden"] == "1.0000"
    assert any(e.kind == EventKind.OCCLUSION_END and e.targets == (2,) for e in ann.events)
    # changing size and aspect ratio
    for pid in (1, 2):
        boxes = [r.box for r in ann.track(pid)]
        hs = np.array([b.h for b in boxes])
        ar = np.array([b.w / b.h for b in boxes])
        assert hs.max() / hs.min() > 1.2 and ar.max() / ar.min() > 1.3
    # non-linear dynamics: the velocity changes sign or magnitude strongly
    xs = np.array([r.feet[0] for r in ann.track(1)])
    v = np.diff(xs)
    assert v.max() > 2.0 * max(v.min(), 0.1)
    # strong sensor noise: residual std about 20 grey levels away from people
    img = pf[10].image.astype(float)
    res = (img - pf.background(10, exact=True))[pf.class_truth(10) == 0]
    inner = res[np.abs(res) < 200]
    assert 17.0 < inner.std() < 21.0


def test_pf_crossing_strips_mimic_the_targets(pf):
    bg = pf.background(0, exact=True)
    img = pf[0].image.astype(float)
    full1 = pf.masks(0)[1][1].to_full(384, 288)
    target_mean = img[full1].mean(axis=0)
    strip = bg[:, int(0.26 * 384):int(0.34 * 384)].reshape(-1, 3).mean(axis=0)
    other = bg[:, int(0.66 * 384):int(0.74 * 384)].reshape(-1, 3).mean(axis=0)
    assert np.abs(strip - target_mean).max() < 20.0
    assert np.abs(other - target_mean).max() > 40.0


def test_pf_crossing_scales_with_size():
    big = generate("pf-crossing", size=(768, 576)).ground_truth()
    hidden = [r.frame for r in big.track(2) if not r.visible]
    small = generate("pf-crossing").ground_truth()
    assert hidden == [r.frame for r in small.track(2) if not r.visible]
    a, b = big.records_at(100)[0].ellipse, small.records_at(100)[0].ellipse
    assert abs(a.major / b.major - 2.0) < 0.03 and abs(a.cx / b.cx - 2.0) < 0.01


def ev(ann, kind, **match):
    out = []
    for e in ann.events:
        if e.kind != kind:
            continue
        if all(getattr(e, k) == v for k, v in match.items()):
            out.append(e)
    return out


def test_groups_story(groups):
    ann = groups.ground_truth()
    assert len(ann.target_ids()) >= 5
    enter = {e.targets[0]: e for e in ev(ann, EventKind.ENTERING)}
    exits = {e.targets[0]: e for e in ev(ann, EventKind.EXITING)}
    # two enter apart (through the left and the bottom borders), meet, walk together
    g12 = [e for e in ev(ann, EventKind.GROUP) if {1, 2} <= set(e.targets)]
    assert len(g12) == 1
    assert enter[1].end_frame < g12[0].frame and enter[2].end_frame < g12[0].frame
    first_grouping = min(e.frame for e in ev(ann, EventKind.GROUPING, targets=(1, 2)))
    assert first_grouping > max(enter[1].end_frame, enter[2].end_frame)
    # ... and become a group of three with 5, which dissolves
    assert set(g12[0].targets) == {1, 2, 5}
    gid = g12[0].group
    sizes = [len(r.members) for r in ann.track(gid, Kind.GROUP)]
    assert max(sizes) == 3
    assert ev(ann, EventKind.DISSOLVING, group=gid)
    assert {e.targets[0] for e in ev(ann, EventKind.SPLITTING, group=gid)} == {1, 2, 5}
    # a pair enters together (grouped while still entering) and later splits
    g34 = [e for e in ev(ann, EventKind.GROUP) if set(e.targets) == {3, 4}]
    assert len(g34) == 1 and g34[0].frame <= enter[4].end_frame
    assert {e.targets[0] for e in ev(ann, EventKind.SPLITTING, group=g34[0].group)} == {3, 4}
    assert ev(ann, EventKind.DISSOLVING, group=g34[0].group)
    # one exits (6, present from frame 0) before another enters through the same border
    last6 = ann.track(6)[-1].frame
    assert ann.track(6)[0].frame == 0 and 6 not in enter and 6 in exits
    assert exits[6].end_frame == last6 < enter[1].frame
    assert 3 in exits and ann.track(3)[-1].frame < 299
    # group records carry members; targets declare them
    assert ann.target(gid, Kind.GROUP).members == (1, 2, 5)


def test_conditions_photometry(conditions):
    s = conditions
    t = 60
    cls = s.class_truth(t)
    assert (cls == SHADOW).sum() > 200 and (cls == HIGHLIGHT).sum() > 100
    # shadows and highlights lie beside the people (touching a dilated silhouette)
    person = (cls == PERSON).astype(np.uint8)
    near = cv2.dilate(person, np.ones((7, 7), np.uint8)).astype(bool)
    assert (near & (cls == SHADOW)).any() and (near & (cls == HIGHLIGHT)).any()
    img = s[t].image.astype(float)
    bg = s.background(t, exact=True)
    sh = cls == SHADOW
    ratio = img[sh].sum(axis=0) / bg[sh].sum(axis=0)
    assert np.allclose(ratio, 0.55, atol=0.02)  # darker, same chromaticity
    hi = cls == HIGHLIGHT
    assert np.allclose(img[hi].sum(axis=0) / bg[hi].sum(axis=0), 1.35, atol=0.03)
    # global illumination change
    assert s.illumination(0) == 1.0 and abs(s.illumination(200) - 0.7) < 1e-6
    assert np.allclose(s.background(200, exact=True), 0.7 * s.background(0, exact=True),
                       atol=1e-3)
    # the clock changes every frame, lies outside the ROI, and nothing else is there
    box = s.plan.clock
    x1, y1 = int(box.x + box.w), int(box.y + box.h)
    a, b = s[0].image[:y1, :x1], s[1].image[:y1, :x1]
    assert not np.array_equal(a, b)
    assert (s.class_truth(0)[:y1, :x1] == OVERLAY).all()
    assert not s.roi.contains(box.centre[0], box.centre[1])
    assert not s.roi.contains(x1 - 1, y1 - 1)
    assert s.roi.contains(192, 150)
    assert dict(s.ground_truth().attributes)["roi"]


def test_conditions_camouflage(conditions):
    s = conditions
    # target 1 crosses a panel painted in its own torso colour: its pixels there differ
    # from the background far less than elsewhere
    close = []
    for t in range(100, 200, 10):
        vis = s.masks(t)[1][0].to_full(384, 288)
        d = np.abs(s[t].image.astype(float) - s.background(t, exact=True)).mean(axis=2)
        camo = vis & (d < 30)
        close.append(camo.sum() / vis.sum())
    assert max(close) > 0.3 and min(close) < 0.1


def test_write_scene(tmp_path):
    from hmtt.datasets.formats import load_annotation

    s = generate("groups", n_frames=3)
    out = write_scene(s, tmp_path / "g", quiet=True, masks=True)
    names = sorted(p.name for p in (out / "frames").iterdir())
    assert names == ["frame_000000.png", "frame_000001.png", "frame_000002.png"]
    img = cv2.imread(str(out / "frames" / "frame_000001.png"))[..., ::-1]
    assert np.array_equal(img, s[1].image)
    ann = load_annotation(out / "gt.xml", "hmtt")
    assert ann.stats() == s.ground_truth().stats()
    r = ann.records_at(1, Kind.SINGLE)[0]
    m = cv2.imread(str(out / r.mask_file), cv2.IMREAD_GRAYSCALE) > 0
    assert np.array_equal(m, s.masks(1)[r.target_id][1].to_full(384, 288))
    # same content twice: byte-identical files
    out2 = write_scene(generate("groups", n_frames=3), tmp_path / "h", quiet=True)
    for name in names:
        assert (out / "frames" / name).read_bytes() == (out2 / "frames" / name).read_bytes()
    assert not (out2 / "masks").exists()
    # rewriting a shorter scene into the same folder leaves no stale frames behind
    (out / "frames" / "notes.txt").write_text("mine")
    write_scene(generate("groups", n_frames=2), out, quiet=True)
    assert sorted(p.name for p in (out / "frames").iterdir()) == [
        "frame_000000.png", "frame_000001.png", "notes.txt"]


def test_interrupted_write_scene_leaves_a_folder_that_is_refused(tmp_path, monkeypatch):
    from hmtt.datasets import open_sequence
    from hmtt.datasets.synth import scene as scene_mod
    from hmtt.errors import SequenceError

    out = write_scene(generate("groups", n_frames=3), tmp_path / "g", quiet=True)
    assert open_sequence(out).n_frames == 3 and not (out / scene_mod.INCOMPLETE_MARKER).exists()
    calls = {"n": 0}
    real = scene_mod._png

    def interrupted(image):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(image)

    monkeypatch.setattr(scene_mod, "_png", interrupted)
    with pytest.raises(KeyboardInterrupt):  # frame 0 rewritten with seed 9, then stopped
        write_scene(generate("groups", seed=9, n_frames=3), out, quiet=True)
    assert not (out / "gt.xml").exists()  # the earlier run's ground truth is gone
    with pytest.raises(SequenceError, match="interrupted `hmtt-data synth`"):
        open_sequence(out)
    monkeypatch.setattr(scene_mod, "_png", real)
    write_scene(generate("groups", seed=9, n_frames=3), out, quiet=True)  # rerun: whole again
    assert open_sequence(out).n_frames == 3
