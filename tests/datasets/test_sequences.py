"""Frame sources: image folders (naming patterns, gaps, corrupt frames), videos, MOTChallenge."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _shared import write_video
from hmtt.errors import FormatError, FrameReadError, SequenceError
from hmtt.datasets.sequences import (CorruptFrameWarning, GreyFrameWarning, ImageFolderSequence,
                                     MOTSequence, VideoSequence, check_image_bytes,
                                     find_image_pattern, read_mot_detections)

def require(path: Path) -> Path:
    """Skip when a file of the shared data is absent."""
    if not path.exists():
        pytest.skip(f"shared data file missing: {path}")
    return path


CAVIAR = "caviar_EnterExitCrossingPaths1front"


def _colour_image(value: int, size=(12, 8)) -> np.ndarray:
    """(H, W, 3) RGB image whose pixel (0, 0) encodes ``value`` in R, with G, B fixed."""
    w, h = size
    img = np.zeros((h, w, 3), np.uint8)
    img[..., 0] = value  # R
    img[..., 1] = 40  # G
    img[..., 2] = 200  # B
    return img


def _write(path: Path, rgb: np.ndarray) -> None:
    ok, buf = cv2.imencode(path.suffix, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    path.write_bytes(buf.tobytes())


def _folder(tmp_path: Path, names: list[str], values: list[int] | None = None) -> Path:
    d = tmp_path / "seq"
    d.mkdir()
    values = values or [10 * (i + 1) for i in range(len(names))]
    for n, v in zip(names, values):
        _write(d / n, _colour_image(v))
    return d


# ---------------------------------------------------------------------- naming patterns
@pytest.mark.parametrize("names, prefix, suffix, first, width", [
    ([f"EnterExitCrossingPaths1front{i:04d}.jpg" for i in range(3)],
     "EnterExitCrossingPaths1front", ".jpg", 0, 4),
    ([f"frame_{i:04d}.png" for i in range(1, 4)], "frame_", ".png", 1, 4),
    ([f"{i:06d}.jpg" for i in range(1, 5)], "", ".jpg", 1, 6),
    (["img7.bmp", "img8.bmp", "img9.bmp", "img10.bmp", "img11.bmp"], "img", ".bmp", 7, 0),
    ([f"cam2_t{i:03d}_left.tif" for i in (5, 6, 7)], "cam2_t", "_left.tif", 5, 3),
    (["shot.0001.JPG", "shot.0002.JPG"], "shot.", ".JPG", 1, 4),
])
def test_pattern_detection(names, prefix, suffix, first, width):
    p = find_image_pattern(names)
    assert (p.prefix, p.suffix, p.width) == (prefix, suffix, width)
    assert p.numbers[0] == first
    assert p.name_of(first) in names
    assert p.numbers == tuple(sorted(p.numbers)) and len(p.numbers) == len(names)


# a prefix ending in a digit would glue onto the number ("a7" + "10" reads as 710)
_TEXT = st.text(alphabet="abcXYZ_-. 7", max_size=6).filter(lambda t: not t[-1:].isdigit())


@settings(max_examples=150, deadline=None)
@given(prefix=_TEXT, middle=st.text(alphabet="abc_-", max_size=3), width=st.integers(0, 6),
       first=st.integers(0, 5000), count=st.integers(2, 30),
       ext=st.sampled_from([".jpg", ".PNG", ".bmp", ".tif"]))
def test_pattern_roundtrip_property(prefix, middle, width, first, count, ext):
    """Any prefix (even with constant digits), any padding: names map back to numbers."""
    suffix = middle + ext
    names = [f"{prefix}{n:0{width}d}{suffix}" for n in range(first, first + count)]
    p = find_image_pattern(names)
    assert p.numbers == tuple(range(first, first + count))
    assert [p.name_of(n) for n in p.numbers] == list(p.files)
    assert sorted(p.files) == sorted(names)


def test_pattern_numbers_follow_values_not_text_order():
    p = find_image_pattern(["f9.png", "f10.png", "f8.png"])
    assert p.numbers == (8, 9, 10)
    assert p.files == ("f8.png", "f9.png", "f10.png")


@pytest.mark.parametrize("names, message", [
    (["frame_0001.jpg", "frame_0002.jpg", "img_0003.jpg"], "mixed naming patterns"),
    (["frame_0001.jpg", "frame_0002.png"], "mixed naming patterns"),
    (["cam1_0001.jpg", "cam2_0002.jpg"], "2 numbers vary"),
    (["frame_001.jpg", "frame_0002.jpg"], "inconsistent zero padding"),
    (["frame_1.jpg", "frame_02.jpg", "frame_03.jpg"], "inconsistent zero padding"),
    (["a.jpg", "b.jpg"], "mixed naming patterns"),
    (["still.jpg"], "no frame number"),
    ([], "no image files"),
])
def test_pattern_rejections(names, message):
    with pytest.raises(SequenceError, match=message):
        find_image_pattern(names, folder="/x")


def test_duplicated_numbers_rejected():
    # "7" and "007" would be one frame number twice (the padding check names it first
    # when padded names exist; unpadded duplicates can only come from different widths)
    with pytest.raises(SequenceError, match="padding|duplicated"):
        find_image_pattern(["f7.png", "f007.png", "f008.png"])


def test_folder_first_frame_and_pixels(tmp_path):
    d = _folder(tmp_path, [f"frame_{i:04d}.png" for i in (3, 4, 5)], [30, 40, 50])
    (d / "notes.txt").write_text("not a frame")
    seq = ImageFolderSequence(d)
    assert (seq.n_frames, seq.first_frame, seq.last_frame) == (3, 3, 5)
    assert (seq.width, seq.height, seq.fps) == (12, 8, 0.0)
    f = seq.frame(4)
    assert (f.index, f.number) == (1, 4)
    assert f.image.dtype == np.uint8 and f.image.shape == (8, 12, 3)
    assert tuple(f.image[0, 0]) == (40, 40, 200)  # RGB, not BGR
    assert f.source.endswith("frame_0004.png")
    assert seq[-1].number == 5
    with pytest.raises(SequenceError, match="out of range"):
        seq.frame(6)
    with pytest.raises(SequenceError, match="out of range"):
        seq[3]


def test_glob_selects_one_pattern(tmp_path):
    d = _folder(tmp_path, ["a_01.png", "a_02.png", "b_01.png"])
    with pytest.raises(SequenceError, match="mixed"):
        ImageFolderSequence(d)
    seq = ImageFolderSequence(d, glob="a_*.png")
    assert seq.n_frames == 2


def test_random_access_equals_streaming(tmp_path):
    d = _folder(tmp_path, [f"{i:06d}.jpg" for i in range(1, 8)], [20 * i for i in range(1, 8)])
    seq = ImageFolderSequence(d)
    streamed = [f.image.copy() for f in seq]
    for i in (6, 0, 3, 5, 1):
        np.testing.assert_array_equal(seq[i].image, streamed[i])
    assert [f.number for f in seq.iter_range(2, 4)] == [3, 4]
    # JPEG is lossy but a flat colour survives within a few levels
    assert abs(int(streamed[3][4, 4, 0]) - 80) <= 3


# ---------------------------------------------------------------------- gaps and corruption
def test_missing_frame_is_an_error_naming_it(tmp_path):
    d = _folder(tmp_path, [f"frame_{i:04d}.png" for i in (0, 1, 3)])
    with pytest.raises(FrameReadError, match="frame_0002.png") as err:
        ImageFolderSequence(d)
    assert err.value.index == 2 and err.value.path.endswith("frame_0002.png")


def test_absurd_frame_span_is_refused_without_listing_it(tmp_path):
    # a stray far-off number (or a wrong seqLength) would list a billion missing frames
    d = _folder(tmp_path, ["frame_0000.png", "frame_0001.png", "frame_3000000.png"])
    with pytest.raises(SequenceError, match="only 3 images are present"):
        ImageFolderSequence(d, skip_corrupt=True)


def test_missing_frame_skipped_keeps_numbers(tmp_path):
    d = _folder(tmp_path, [f"frame_{i:04d}.png" for i in (0, 1, 3)], [10, 20, 40])
    with pytest.warns(CorruptFrameWarning, match="frame_0002.png"):
        seq = ImageFolderSequence(d, skip_corrupt=True)
    assert seq.n_frames == 4 and seq.missing == (2,)
    f = seq.frame(2)
    assert f.number == 2 and f.image[0, 0, 0] == 20  # the previous good frame's pixels
    assert seq.frame(3).image[0, 0, 0] == 40  # later frames keep their own number
    assert 2 in seq.substituted


def test_check_image_bytes_reasons():
    ok, buf = cv2.imencode(".jpg", np.zeros((4, 4, 3), np.uint8))
    jpg = buf.tobytes()
    assert check_image_bytes(jpg, ".jpg") is None
    assert check_image_bytes(jpg + b"\x00\x00", ".jpg") is None  # zero padding tolerated
    assert "EOI" in check_image_bytes(jpg[:-1], ".JPG")
    assert "SOI" in check_image_bytes(b"GIF89a" + jpg, ".jpg")
    ok, buf = cv2.imencode(".png", np.zeros((4, 4, 3), np.uint8))
    png = buf.tobytes()
    assert check_image_bytes(png, ".png") is None
    assert "IEND" in check_image_bytes(png[:-4], ".png")
    ok, buf = cv2.imencode(".bmp", np.zeros((4, 4, 3), np.uint8))
    assert "truncated BMP" in check_image_bytes(buf.tobytes()[:-5], ".bmp")
    assert check_image_bytes(b"", ".tif") == "empty file"


def _copy_caviar(shared_data: Path, tmp_path: Path, n: int = 4) -> Path:
    src = require(shared_data / CAVIAR / "frames")
    d = tmp_path / "frames"
    d.mkdir()
    for i in range(n):
        name = f"EnterExitCrossingPaths1front{i:04d}.jpg"
        shutil.copyfile(src / name, d / name)
    return d


def test_truncated_real_jpeg_detected(shared_data, tmp_path):
    d = _copy_caviar(shared_data, tmp_path)
    bad = d / "EnterExitCrossingPaths1front0002.jpg"
    data = bad.read_bytes()
    bad.write_bytes(data[: len(data) * 2 // 3])
    # the trap this guards against: imread returns a grey-filled image, no error
    assert cv2.imread(str(bad)) is not None
    seq = ImageFolderSequence(d)
    seq[1]
    with pytest.raises(FrameReadError, match="truncated JPEG") as err:
        seq[2]
    assert err.value.index == 2 and err.value.path == str(bad)
    with pytest.warns(CorruptFrameWarning, match="EnterExitCrossingPaths1front0002.jpg"):
        lenient = ImageFolderSequence(d, skip_corrupt=True)
        f = lenient[2]
    assert f.number == 2
    np.testing.assert_array_equal(f.image, lenient[1].image)
    with pytest.raises(FrameReadError):
        lenient.decode(2)  # the strict decoder still reports it


def test_corrupt_first_frame_skipped_uses_next(tmp_path):
    d = _folder(tmp_path, [f"f{i:03d}.png" for i in range(3)], [10, 20, 30])
    (d / "f000.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    with pytest.raises(FrameReadError, match="IEND"):
        ImageFolderSequence(d)
    with pytest.warns(CorruptFrameWarning, match="f000.png"):
        seq = ImageFolderSequence(d, skip_corrupt=True)
    assert seq.width == 12 and seq[0].image[0, 0, 0] == 20 and seq[0].number == 0


def test_size_change_is_an_error(tmp_path):
    d = _folder(tmp_path, ["f1.png", "f2.png"])
    _write(d / "f2.png", np.zeros((5, 5, 3), np.uint8))
    seq = ImageFolderSequence(d)
    with pytest.raises(FrameReadError, match="size 5x5 differs"):
        seq[1]


def test_grey_image_replicated_with_warning(tmp_path):
    d = tmp_path / "g"
    d.mkdir()
    grey = np.full((6, 7), 77, np.uint8)
    cv2.imwrite(str(d / "g01.png"), grey)
    cv2.imwrite(str(d / "g02.png"), grey)
    with pytest.warns(GreyFrameWarning, match="R=G=B"):
        seq = ImageFolderSequence(d)
    img = seq[1].image
    assert img.shape == (6, 7, 3) and (img == 77).all()


def test_sixteen_bit_rejected(tmp_path):
    d = tmp_path / "s"
    d.mkdir()
    cv2.imwrite(str(d / "x1.png"), np.zeros((4, 4, 3), np.uint16))
    with pytest.raises(FrameReadError, match="8-bit"):
        ImageFolderSequence(d)


def test_alpha_dropped(tmp_path):
    d = tmp_path / "a"
    d.mkdir()
    bgra = np.zeros((4, 4, 4), np.uint8)
    bgra[..., 0], bgra[..., 2], bgra[..., 3] = 255, 9, 128  # blue, R=9, half alpha
    cv2.imwrite(str(d / "x1.png"), bgra)
    seq = ImageFolderSequence(d)
    assert tuple(seq[0].image[0, 0]) == (9, 0, 255)


# ---------------------------------------------------------------------- real folders
def test_caviar_frames_folder(shared_data):
    seq = ImageFolderSequence(require(shared_data / CAVIAR / "frames"))
    assert (seq.n_frames, seq.first_frame, seq.width, seq.height) == (383, 0, 384, 288)
    assert seq.name == CAVIAR
    assert seq.pattern.display == "EnterExitCrossingPaths1front%04d.jpg"
    assert seq.frame(382).source.endswith("EnterExitCrossingPaths1front0382.jpg")


def test_tud_campus_mot(shared_data):
    seq = MOTSequence(require(shared_data / "tud_campus"))
    assert (seq.n_frames, seq.first_frame, seq.width, seq.height) == (71, 1, 640, 480)
    assert seq.frame(71).source.endswith("000071.jpg")
    det = seq.detections()
    lines = [l for l in (shared_data / "tud_campus/det/det.txt").read_text().splitlines() if l.strip()]
    assert len(det) == len(lines)
    first = lines[0].split(",")
    boxes, scores = det.at(int(first[0]))
    np.testing.assert_allclose(boxes[0], [float(v) for v in first[2:6]])
    assert scores[0] == pytest.approx(float(first[6]))


def test_tud_campus_ground_truth(shared_data):
    seq = MOTSequence(require(shared_data / "tud_campus"))
    gt = seq.ground_truth()
    assert gt.sequence.n_frames == 71 and gt.sequence.width == 640
    stats = gt.stats()
    assert (stats["objects"], stats["targets"]) == (359, 8)


def _mot_folder(tmp_path: Path, n: int, seqinfo: str | None) -> Path:
    root = tmp_path / "MOT-01"
    (root / "img1").mkdir(parents=True)
    for i in range(1, n + 1):
        _write(root / "img1" / f"{i:06d}.jpg", _colour_image(10 * i))
    if seqinfo is not None:
        (root / "seqinfo.ini").write_text(seqinfo)
    return root


def test_mot_seqinfo_used(tmp_path):
    root = _mot_folder(tmp_path, 3, "[Sequence]\nname=Walk\nimDir=img1\nframeRate=14\n"
                                    "seqLength=3\nimWidth=12\nimHeight=8\nimExt=.jpg\n")
    seq = MOTSequence(root)
    assert (seq.name, seq.fps, seq.n_frames, seq.first_frame) == ("Walk", 14.0, 3, 1)
    assert seq.ground_truth() is None and seq.detections() is None


def test_mot_seqinfo_detects_missing_last_frames(tmp_path):
    root = _mot_folder(tmp_path, 3, "[Sequence]\nseqLength=5\n")
    with pytest.raises(FrameReadError, match="000004.jpg"):
        MOTSequence(root)


def test_mot_seqinfo_size_mismatch(tmp_path):
    root = _mot_folder(tmp_path, 2, "[Sequence]\nimWidth=640\nimHeight=480\n")
    with pytest.raises(SequenceError, match="imwidth=640"):
        MOTSequence(root)


def test_mot_without_seqinfo_and_bad_det(tmp_path):
    root = _mot_folder(tmp_path, 2, None)
    (root / "det").mkdir()
    (root / "det" / "det.txt").write_text("1,-1,1,2,3,4,0.5\n2,-1,1,2,x,4,0.5\n")
    seq = MOTSequence(root)
    assert (seq.name, seq.fps) == ("MOT-01", 0.0)
    with pytest.raises(FormatError, match="line 2"):
        seq.detections()
    with pytest.raises(FormatError, match="at least 7"):
        (root / "d.txt").write_text("1,2,3\n")
        read_mot_detections(root / "d.txt")


def test_mot_missing_image_dir(tmp_path):
    (tmp_path / "gt").mkdir()
    with pytest.raises(SequenceError, match="img1 or frames"):
        MOTSequence(tmp_path)


# ---------------------------------------------------------------------- video
_write_video = write_video


def test_small_video(tmp_path):
    path = tmp_path / "clip.avi"
    written = _write_video(path, 20)
    seq = VideoSequence(path)
    assert (seq.n_frames, seq.width, seq.height, seq.fps, seq.first_frame) == (20, 64, 48, 10.0, 0)
    streamed = [f.image.copy() for f in seq]
    assert len(streamed) == 20
    for i, img in enumerate(streamed):  # MJPEG is lossy; the right frame is far the nearest
        errs = [np.abs(img.astype(int) - w).mean() for w in written]
        assert int(np.argmin(errs)) == i and errs[i] < 4
    fresh = VideoSequence(path, cache_mb=0)
    for i in (15, 3, 19, 0, 7, 8):
        np.testing.assert_array_equal(fresh[i].image, streamed[i])
        assert fresh[i].number == i


@pytest.mark.parametrize("max_decoders", [1, 2, 4])
def test_video_forced_sequential_equals_seeking(tmp_path, max_decoders):
    path = tmp_path / "clip.avi"
    _write_video(path, 12)
    seek = VideoSequence(path, cache_mb=0)
    assert seek.seekable
    seq = VideoSequence(path, cache_mb=0, verify="always", max_decoders=max_decoders)
    seq.seekable = False  # exercise the decode-forward fallback
    assert seq.count_verified and seq.n_frames == 12
    for i in (9, 2, 11, 4, 5, 0, 10, 3):
        np.testing.assert_array_equal(seq[i].image, seek[i].image)
        assert seq[i].number == i
    assert len(seq._decoders) <= max_decoders


def test_truncated_video_reported(tmp_path):
    path = tmp_path / "clip.avi"
    written = _write_video(path, 20)
    cut = tmp_path / "cut.avi"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) * 6 // 10])
    with pytest.raises(FrameReadError, match="announces 20 frames.*--skip-corrupt") as err:
        VideoSequence(cut)
    assert err.value.path == str(cut)
    with pytest.warns(CorruptFrameWarning, match="announces 20 frames"):
        seq = VideoSequence(cut, skip_corrupt=True)
    assert seq.count_verified and 0 < seq.n_frames < 20 and seq.truncation
    last = seq[seq.n_frames - 1].image.astype(int)
    errs = [np.abs(last - w).mean() for w in written]
    assert int(np.argmin(errs)) == seq.n_frames - 1  # what decodes is numbered right
    trusting = VideoSequence(cut, verify="never")  # believes the container: 20 frames
    assert trusting.n_frames == 20
    with pytest.raises(FrameReadError, match="cannot decode") as err:
        trusting.decode(seq.n_frames)
    assert err.value.index == seq.n_frames and err.value.path == str(cut)
    with pytest.warns(CorruptFrameWarning, match=f"replaced by frame index {seq.n_frames - 1}"):
        lenient = VideoSequence(cut, verify="never", skip_corrupt=True)
        np.testing.assert_array_equal(lenient[seq.n_frames].image, seq[seq.n_frames - 1].image)


def test_video_errors(tmp_path):
    with pytest.raises(SequenceError, match="no such video"):
        VideoSequence(tmp_path / "none.mp4")
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"\x00" * 100)
    with pytest.raises(SequenceError, match="cannot"):
        VideoSequence(bad)
    with pytest.raises(ValueError, match="verify"):
        VideoSequence(bad, verify="sometimes")
    good = tmp_path / "good.avi"
    _write_video(good, 3)
    with pytest.raises(ValueError, match="max_decoders"):
        VideoSequence(good, max_decoders=0)


def test_caviar_video(shared_data):
    path = require(shared_data / CAVIAR / "EnterExitCrossingPaths1front.mpg")
    seq = VideoSequence(path)
    # The MPEG program stream's header claims a wrong count; the counting pass finds 383.
    assert (seq.n_frames, seq.width, seq.height, seq.fps) == (383, 384, 288, 25.0)
    assert seq.count_verified
    frames = ImageFolderSequence(shared_data / CAVIAR / "frames")
    # JPEG N was decoded from video frame N: it is the nearest of its neighbours (frames
    # with people moving: id 2 walks from frame 94 on, id 3 enters at 180).
    for k in (120, 260, 200):
        v = seq[k].image.astype(int)
        errs = {j: np.abs(v - frames[j].image).mean() for j in (k - 2, k - 1, k, k + 1, k + 2)}
        assert min(errs, key=errs.get) == k, errs
    streamed = [f.image for f in seq.iter_range(255, 260)]
    np.testing.assert_array_equal(seq[257].image, streamed[2])


def test_mot_detections_share_the_mot_text_checks(tmp_path):
    # det.txt goes through the MOTChallenge text reader: BOM dropped, ids may repeat,
    # columns named in errors, non-finite values refused
    p = tmp_path / "det.txt"
    p.write_bytes("\ufeff1,-1,1,2,3,4,0.5,-1,-1,-1\n1,-1,5,6,7,8,0.25\n".encode())
    det = read_mot_detections(p)
    assert det.frames.tolist() == [1, 1] and det.scores.tolist() == [0.5, 0.25]
    np.testing.assert_array_equal(det.boxes_xywh, [[1, 2, 3, 4], [5, 6, 7, 8]])
    p.write_text("1,-1,1,2,3,4,0.5\n2,-1,1,2,nan,4,0.5\n")
    with pytest.raises(FormatError) as ei:
        read_mot_detections(p)
    assert (ei.value.line, ei.value.element) == (2, "column 5") and "finite" in str(ei.value)
    p.write_text("1.5,-1,1,2,3,4,0.5\n")
    with pytest.raises(FormatError, match="column 1 must be an integer"):
        read_mot_detections(p)
    p.write_text("1,-1,1,2,3,-4,0.5\n")
    with pytest.raises(FormatError, match="non-negative") as ei:
        read_mot_detections(p)
    assert ei.value.element == "column 6"
