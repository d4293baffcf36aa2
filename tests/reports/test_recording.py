"""Rerun recordings: written headlessly, read back with rerun's own reader."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.annotations import Annotation, Event, EventKind, Kind, Source, TargetRecord
from hmtt.datasets.sequence import Sequence
from hmtt.errors import HmttError
from hmtt.frame import Frame
from hmtt.geometry import Box, Ellipse, Polygon
from hmtt.reports.recording import (
    TargetErrors,
    TrackerLayers,
    default_blueprint,
    id_colour,
    read_recording_index,
    write_recording,
)

rerun_chunk = pytest.importorskip("rerun.chunk")


class _Tiny(Sequence):
    """Five 32×24 frames numbered 10..14 (a non-zero first frame number on purpose)."""

    def __init__(self, n: int = 5, first: int = 10) -> None:
        self.name, self.n_frames, self.width, self.height = "tiny", n, 32, 24
        self.fps, self.first_frame = 25.0, first

    def _read(self, index: int) -> Frame:
        img = np.zeros((24, 32, 3), np.uint8)
        img[:, index] = (255, 128, 0)
        return Frame(index, self.first_frame + index, img)


def _gt() -> Annotation:
    recs = [TargetRecord(f, 1, box=Box(2, 3, 5, 9)) for f in range(10, 15)]
    recs += [TargetRecord(f, 2, ellipse=Ellipse(20, 12, 10, 4, 1.5)) for f in (10, 11)]
    recs += [TargetRecord(12, 7, Kind.GROUP, box=Box(1, 1, 20, 20))]
    recs += [TargetRecord(13, 3, contour=Polygon(((1, 1), (5, 1), (5, 6))), occluded=True)]
    events = [Event(EventKind.ENTERING, 10, (1,)), Event(EventKind.GROUPING, 12, (1, 2), group=7)]
    return Annotation(records=recs, events=events)


def _result() -> Annotation:
    recs = [TargetRecord(f, 40, box=Box(2.5, 3, 5, 9), source=Source.TRACKER)
            for f in (10, 11, 12, 14)]  # nothing at frame 13: the overlay must be cleared there
    return Annotation(records=recs, events=[Event(EventKind.EXITING, 14, (40,))])


def _column(path, entity: str, component: str) -> dict[int, object]:
    """frame → value of one component of one entity, from the file."""
    out: dict[int, object] = {}
    for chunk in rerun_chunk.RrdReader(str(path)).stream():
        if chunk.entity_path.lstrip("/") != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        for f, v in zip(batch.column("frame").to_pylist(), batch.column(component).to_pylist()):
            out[f] = v
    return out


def test_recording_entities_and_frame_range(tmp_path):
    errs = [TargetErrors(1, np.array([10, 11, 12]), {"x": [0.5, -1.0, 2.0], "y": [0, 0, 1.0]})]
    summary = write_recording(tmp_path / "r.rrd", sequence=_Tiny(), gt=_gt(), result=_result(),
                              errors=errs)
    assert summary.path.is_file()
    assert (summary.n_frames, summary.first_frame, summary.last_frame) == (5, 10, 14)
    assert not list(tmp_path.glob(".*tmp"))  # the temporary file was renamed
    idx = read_recording_index(summary.path)
    assert set(idx) == {
        "image", "gt/targets", "gt/targets/ellipses", "gt/targets/contours", "gt/groups",
        "result/targets", "events/gt", "events/result", "counts/gt", "counts/result",
        "errors/x/1", "errors/y/1"}
    assert set(idx) == set(summary.entities)
    # one image per frame over the sequence's own frame numbers
    assert idx["image"] == (5, 10, 14)
    # overlays logged at every frame (empty batches clear frames without records)
    assert idx["gt/targets"] == (5, 10, 14)
    assert idx["result/targets"] == (5, 10, 14)
    assert idx["events/gt"] == (2, 10, 12)
    assert idx["events/result"] == (1, 14, 14)
    # 3 scalars + 1 static SeriesLines row
    assert idx["errors/x/1"] == (4, 10, 12)


def test_recording_contents_labels_colours_images(tmp_path):
    path = tmp_path / "r.rrd"
    write_recording(path, sequence=_Tiny(), gt=_gt(), result=_result())
    labels = _column(path, "gt/targets", "Boxes2D:labels")
    assert labels[10] == ["1", "2"]
    assert labels[13] == ["1", "3 (occl.)"]
    assert _column(path, "gt/groups", "Boxes2D:labels")[12] == ["G7"]
    res = _column(path, "result/targets", "Boxes2D:labels")
    assert res[12] == ["40"] and res[13] == []
    colours = _column(path, "gt/targets", "Boxes2D:colors")[10]
    r, g, b = id_colour(1)
    assert colours[0] == (r << 24) | (g << 16) | (b << 8) | 255  # packed RGBA
    centres = _column(path, "gt/targets", "Boxes2D:centers")[14]
    assert centres == [[4.5, 7.5]]  # box (2, 3, 5, 9) -> centre (4.5, 7.5)
    # frames are JPEG: decode one back and find the bright column of frame index 2
    import cv2

    blob = _column(path, "image", "EncodedImage:blob")[12]
    img = cv2.imdecode(np.frombuffer(bytes(blob[0]), np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (24, 32, 3)
    assert int(np.argmax(img[:, :, 2].mean(axis=0))) == 2  # red channel (BGR) peaks at x = 2
    texts = _column(path, "events/gt", "TextLog:text")
    assert texts[12] == ["frame 12: grouping, targets 1,2, group G7"]
    counts = _column(path, "counts/gt", "Scalars:scalars")
    assert [counts[f] for f in range(10, 15)] == [[2.0], [2.0], [1.0], [2.0], [1.0]]


def test_recording_tracker_layers_and_blueprint(tmp_path):
    llt = Annotation(records=[TargetRecord(f, 5, ellipse=Ellipse(8, 8, 6, 3, 0.0),
                                           source=Source.TRACKER) for f in (10, 11)])
    cmap = np.zeros((24, 32), np.uint8)
    cmap[5:10, 5:10] = 1
    cmap[10:12, 5:10] = 2
    layers = TrackerLayers(low_level=llt, blobs={10: [Ellipse(8, 8, 6, 3, 0.0)]},
                           class_map=lambda f: cmap if f != 14 else None,
                           class_names={0: "background", 1: "foreground", 2: "shadow"})
    path = tmp_path / "r.rrd"
    write_recording(path, sequence=_Tiny(), result=_result(), layers=layers)
    idx = read_recording_index(path)
    assert idx["result/llt"] == (5, 10, 14)
    assert idx["result/llt/ellipses"][0] == 5
    assert idx["result/blobs"] == (5, 10, 14)
    # 1 static annotation context + 4 class maps + 1 clear at frame 14
    assert idx["result/segmentation"] == (6, 10, 14)
    assert "gt/targets" not in idx
    assert _column(path, "result/llt", "Boxes2D:labels")[10] == ["L5"]
    reader = rerun_chunk.RrdReader(str(path))
    assert [r.application_id for r in reader.recordings()] == ["hmtt"]
    assert len(reader.blueprints()) == 1
    ctx = [c for c in reader.stream() if c.entity_path == "/result/segmentation" and c.is_static]
    text = str(ctx[0].to_record_batch().column("AnnotationContext:context").to_pylist())
    assert "foreground" in text and "shadow" in text


def test_recording_without_frames_spans_annotations(tmp_path):
    s = write_recording(tmp_path / "o.rrd", gt=_gt())
    assert (s.first_frame, s.last_frame, s.n_frames) == (10, 14, 5)
    assert "image" not in read_recording_index(s.path)


def test_recording_bad_input(tmp_path):
    with pytest.raises(HmttError, match="nothing to record"):
        write_recording(tmp_path / "e.rrd", gt=Annotation())
    with pytest.raises(ValueError, match="jpeg_quality"):
        write_recording(tmp_path / "q.rrd", gt=_gt(), jpeg_quality=0)
    with pytest.raises(HmttError, match="3 values for 2 frames"):
        TargetErrors(1, [1, 2], {"x": [1, 2, 3]})
    with pytest.raises(HmttError, match="strictly increasing"):
        TargetErrors(1, [2, 1], {"x": [1, 2]})
    bad = TrackerLayers(class_map=lambda f: np.zeros((2, 2, 2), np.uint8))
    with pytest.raises(HmttError, match="frame 10: the segmentation class map must be 2-D"):
        write_recording(tmp_path / "b.rrd", sequence=_Tiny(), layers=bad)
    assert list(tmp_path.iterdir()) == []  # no partial file left behind


def test_id_colours_distinct_and_deterministic():
    cols = [id_colour(i) for i in range(20)]
    assert len(set(cols)) == 20
    assert cols == [id_colour(i) for i in range(20)]
    assert id_colour(3, Kind.GROUP) != id_colour(3)
    assert all(0 <= c <= 255 for col in cols for c in col)


def test_default_blueprint_builds():
    import rerun.blueprint as rrb

    assert isinstance(default_blueprint(), rrb.Blueprint)


def test_recording_ids_differ_per_file(tmp_path):
    a = write_recording(tmp_path / "a" / "recording.rrd", gt=_gt())
    b = write_recording(tmp_path / "b" / "recording.rrd", gt=_gt())
    again = write_recording(tmp_path / "a" / "recording.rrd", gt=_gt())
    ids = [rerun_chunk.RrdReader(str(s.path)).recordings()[0].recording_id for s in (a, b, again)]
    assert ids[0] != ids[1] and ids[0] == ids[2]
