"""Frame sources: folders of numbered images, video files, MOTChallenge folders.

Every loader implements :class:`hmtt.datasets.sequence.Sequence`: a name, a frame count, a
frame size, a frame rate (``0.0`` when the source does not say), an explicit first frame
number, streaming (iteration) and random access (``seq[i]``, ``seq.frame(number)``), with
lazy decoding. Frames are RGB ``uint8`` ``(H, W, 3)``.

Corrupt frames
--------------
Images are decoded from their bytes with :func:`cv2.imdecode` (``cv2.imread`` silently
grey-fills a truncated JPEG). A file is *corrupt* when it cannot be read, when a JPEG does
not end with its EOI marker ``FF D9`` (trailing zero padding allowed), when a PNG does not
end with its ``IEND`` chunk, when a BMP is shorter than its header says, when OpenCV cannot
decode it, or when its size differs from the sequence's. A corrupt or missing frame raises
:class:`~hmtt.errors.FrameReadError` naming the frame index and the file.

With ``skip_corrupt=True`` a bad frame is *replaced by the nearest earlier good frame*
(the nearest later one when no earlier frame is good) and a :class:`CorruptFrameWarning`
names it. The index → frame number mapping (``number = first_frame + index``) therefore
never shifts, so ground truth stays aligned; ``substituted`` lists what was replaced.

Grey images
-----------
A single-channel image is replicated to three equal channels (R = G = B) and a
:class:`GreyFrameWarning` is issued once per sequence: the tracker's colour models then see
no chroma. An alpha channel is dropped. Images that are not 8-bit are rejected.
"""

from __future__ import annotations

import collections
import configparser
import math
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from hmtt.annotations import Annotation
from hmtt.errors import FormatError, FrameReadError, SequenceError
from hmtt.frame import Frame
from hmtt.datasets.sequence import Sequence

__all__ = [
    "IMAGE_EXTENSIONS",
    "VIDEO_EXTENSIONS",
    "CorruptFrameWarning",
    "GreyFrameWarning",
    "ImagePattern",
    "find_image_pattern",
    "check_image_bytes",
    "decode_image_bytes",
    "ImageFolderSequence",
    "VideoSequence",
    "MOTSequence",
    "MOTDetections",
    "read_mot_detections",
]

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".ppm", ".pgm")
"""Lower-case suffixes treated as frames in an image folder."""

VIDEO_EXTENSIONS = (".mpg", ".mpeg", ".mp4", ".m4v", ".avi", ".mov", ".mkv", ".webm", ".wmv",
                    ".flv", ".ts", ".m2ts", ".mts", ".ogv", ".3gp", ".vob", ".dv", ".mjpeg")
"""Lower-case suffixes :func:`hmtt.datasets.open_sequence` tries as videos first."""

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"
_DIGITS = re.compile(r"(\d+)")
_FORWARD_DECODE_MAX = 16  # a short forward jump decodes on rather than seeking
_SEEK_PROBES = (2, 30, 150, 300)
_COUNT_TOLERANCE = 1  # containers estimating the count from duration x fps are often 1 off  # frames compared between seeking and decoding


_MAX_MISSING = 1_000_000  # frames a folder may lack within its span (each is listed)


class CorruptFrameWarning(UserWarning):
    """A missing, unreadable or truncated frame was replaced (``skip_corrupt=True``)."""


class GreyFrameWarning(UserWarning):
    """A single-channel image was replicated to three channels."""


# ---------------------------------------------------------------------- image bytes
def check_image_bytes(data: bytes, suffix: str) -> str | None:
    """Why an encoded image is incomplete, or None when its framing looks complete.

    Parameters
    ----------
    data : bytes
        The whole file.
    suffix : str
        Its file suffix (``".jpg"``...), which selects the check.

    Returns
    -------
    str or None
        A human-readable reason (``"truncated JPEG: no EOI marker FFD9 at the end"``...).
    """
    suffix = suffix.lower()
    if not data:
        return "empty file"
    if suffix in (".jpg", ".jpeg"):
        if data[:2] != b"\xff\xd8":
            return "not a JPEG: no SOI marker FFD8 at the start"
        if data.rstrip(b"\x00")[-2:] != b"\xff\xd9":
            return "truncated JPEG: no EOI marker FFD9 at the end"
    elif suffix == ".png":
        if data[:8] != _PNG_SIGNATURE:
            return "not a PNG: bad signature"
        if data[-12:] != _PNG_IEND:
            return "truncated PNG: no IEND chunk at the end"
    elif suffix == ".bmp":
        if data[:2] != b"BM" or len(data) < 6:
            return "not a BMP: bad header"
        declared = int.from_bytes(data[2:6], "little")
        if len(data) < declared:
            return f"truncated BMP: {len(data)} bytes, header says {declared}"
    return None


def decode_image_bytes(data: bytes, suffix: str) -> tuple[np.ndarray, bool]:
    """Decode an encoded image to RGB ``uint8``.

    Parameters
    ----------
    data : bytes
        The whole file.
    suffix : str
        Its file suffix, for the completeness check of :func:`check_image_bytes`.

    Returns
    -------
    image : (H, W, 3) uint8 ndarray
        RGB pixels.
    grey : bool
        True when the file had a single channel (replicated to R = G = B).

    Raises
    ------
    ValueError
        With the reason when the bytes are incomplete or undecodable (callers wrap it in a
        :class:`~hmtt.errors.FrameReadError` naming the frame).
    """
    reason = check_image_bytes(data, suffix)
    if reason is not None:
        raise ValueError(reason)
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError("OpenCV cannot decode the image (corrupt or unsupported)")
    if img.dtype != np.uint8:
        raise ValueError(f"{img.dtype} pixels: only 8-bit images are supported "
                         "(convert the frames to 8-bit first)")
    grey = img.ndim == 2 or img.shape[2] == 1
    if grey:
        img = cv2.cvtColor(img.reshape(img.shape[0], img.shape[1]), cv2.COLOR_GRAY2RGB)
    elif img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)  # alpha dropped
    else:
        raise ValueError(f"{img.shape[2]}-channel image: expected 1, 3 or 4 channels")
    return np.ascontiguousarray(img), grey


# ---------------------------------------------------------------------- naming patterns
@dataclass(frozen=True, slots=True)
class ImagePattern:
    """The naming pattern of a folder of numbered frames.

    Attributes
    ----------
    prefix, suffix : str
        Text before and after the frame number (suffix includes the extension), e.g.
        ``"EnterExitCrossingPaths1front"`` and ``".jpg"``.
    width : int
        Zero-padded width of the number (0 when the numbers are not padded).
    numbers : tuple of int
        Sorted frame numbers present.
    files : tuple of str
        File names, in the order of ``numbers``.
    """

    prefix: str
    suffix: str
    width: int
    numbers: tuple[int, ...]
    files: tuple[str, ...]

    def name_of(self, number: int) -> str:
        """The file name frame ``number`` has (or would have) under this pattern."""
        return f"{self.prefix}{number:0{self.width}d}{self.suffix}" if self.width else \
            f"{self.prefix}{number}{self.suffix}"

    @property
    def display(self) -> str:
        """``prefix%04d.jpg`` style description."""
        return f"{self.prefix}%0{self.width}d{self.suffix}" if self.width else \
            f"{self.prefix}%d{self.suffix}"


def _describe_structure(texts: tuple[str, ...], ext: str) -> str:
    return "#".join(texts) + ext


def find_image_pattern(names: Iterable[str], *, folder: str = "") -> ImagePattern:
    """Find the one numbering pattern of a set of image file names.

    Each stem is split into text and digit runs. All files must share the same text runs and
    extension (case-insensitive); exactly one digit run may vary, and it is the frame
    number (with a single file, the last digit run is). Constant digit runs belong to the
    prefix/suffix (``EnterExitCrossingPaths1front0000.jpg`` → prefix
    ``EnterExitCrossingPaths1front``).

    Parameters
    ----------
    names : iterable of str
        Image file names (no directories).
    folder : str
        For error messages.

    Raises
    ------
    SequenceError
        No names, mixed patterns (different text, extension, or two varying numbers),
        inconsistent zero padding, or two files with the same number.
    """
    names = sorted(names)
    where = f"{folder}: " if folder else ""
    if not names:
        raise SequenceError(f"{where}no image files ({', '.join(IMAGE_EXTENSIONS)})")
    groups: dict[tuple, list[tuple[str, list[str]]]] = collections.defaultdict(list)
    for n in names:
        stem, ext = os.path.splitext(n)
        parts = _DIGITS.split(stem)
        texts, digits = tuple(parts[0::2]), parts[1::2]
        groups[(texts, ext.lower())].append((n, digits))
    if len(groups) > 1:
        desc = sorted(((len(v), _describe_structure(*k), v[0][0]) for k, v in groups.items()),
                      reverse=True)
        listing = "; ".join(f"{c} file(s) like {ex!r}" for c, _, ex in desc[:5])
        raise SequenceError(f"{where}mixed naming patterns, cannot tell which files are frames: "
                            f"{listing}. Put the frames of one sequence alone in a folder.")
    (texts, ext), items = next(iter(groups.items()))
    n_fields = len(texts) - 1
    if n_fields == 0:
        raise SequenceError(f"{where}image file names carry no frame number "
                            f"(e.g. {items[0][0]!r})")
    varying = [k for k in range(n_fields) if len({d[k] for _, d in items}) > 1]
    if len(varying) > 1:
        raise SequenceError(f"{where}mixed naming patterns: {len(varying)} numbers vary "
                            f"between file names (e.g. {items[0][0]!r} and {items[-1][0]!r}); "
                            "only the frame number may vary")
    field = varying[0] if varying else n_fields - 1
    strings = [d[field] for _, d in items]
    padded = {len(s) for s in strings if len(s) > 1 and s[0] == "0"}
    if len(padded) > 1:
        raise SequenceError(f"{where}inconsistent zero padding of frame numbers "
                            f"(widths {sorted(padded)})")
    width = padded.pop() if padded else 0
    if width:
        short = [n for (n, d) in items if len(d[field]) < width]
        if short:
            raise SequenceError(f"{where}inconsistent zero padding: {short[0]!r} is not padded "
                                f"to {width} digits like the other frames")
    elif len({len(s) for s in strings}) == 1 and len(strings[0]) > 1:
        width = len(strings[0])  # e.g. all of 1000..1999: any padding rule names them right
    by_number: dict[int, str] = {}
    for (n, d) in items:
        num = int(d[field])
        if num in by_number:
            raise SequenceError(f"{where}duplicated frame number {num}: {by_number[num]!r} "
                                f"and {n!r}")
        by_number[num] = n
    first_name, first_digits = items[0]
    stem, real_ext = os.path.splitext(first_name)
    # Rebuild prefix/suffix from the first file, so constant digit runs and case are kept.
    parts = _DIGITS.split(stem)
    cut = 2 * field + 1  # index of the frame-number digit run in parts
    prefix = "".join(parts[:cut])
    suffix = "".join(parts[cut + 1:]) + real_ext
    numbers = tuple(sorted(by_number))
    return ImagePattern(prefix=prefix, suffix=suffix, width=width, numbers=numbers,
                        files=tuple(by_number[k] for k in numbers))


def _list_images(folder: Path) -> list[str]:
    try:
        entries = list(os.scandir(folder))
    except OSError as exc:
        raise SequenceError(f"{folder}: cannot list the folder ({exc.strerror or exc})") from exc
    return [e.name for e in entries
            if not e.name.startswith(".") and os.path.splitext(e.name)[1].lower() in IMAGE_EXTENSIONS
            and e.is_file()]


# ---------------------------------------------------------------------- helpers
def _warn(message: str, category: type[Warning]) -> None:
    warnings.warn(message, category, stacklevel=3)


class _Substituting:
    """Shared ``skip_corrupt`` logic: replace a bad frame by the nearest good one."""

    name: str
    n_frames: int
    skip_corrupt: bool
    substituted: dict[int, str]

    def decode(self, index: int) -> Frame:  # pragma: no cover - implemented by subclasses
        raise NotImplementedError

    def _path_of(self, index: int) -> str | None:  # pragma: no cover
        raise NotImplementedError

    def _read_substituting(self, index: int) -> Frame:
        try:
            return self.decode(index)
        except FrameReadError as exc:
            if not self.skip_corrupt:
                raise
            first_error = exc
        order = list(range(index - 1, -1, -1)) + list(range(index + 1, self.n_frames))
        for j in order:
            if j in self.substituted:
                continue
            try:
                good = self.decode(j)
            except FrameReadError as exc:
                self._record_bad(j, str(exc))
                continue
            self._record_bad(index, str(first_error), replacement=j)
            return Frame(index=index, number=good.number - j + index, image=good.image,
                         source=good.source)
        raise FrameReadError(f"no readable frame in the whole sequence (first error: "
                             f"{first_error})", index=index, path=self._path_of(index))

    def _record_bad(self, index: int, reason: str, replacement: int | None = None) -> None:
        if index in self.substituted:
            return
        self.substituted[index] = reason
        instead = "" if replacement is None else f"; replaced by frame index {replacement}"
        _warn(f"{self.name}: skipping corrupt {reason}{instead}", CorruptFrameWarning)


# ---------------------------------------------------------------------- image folders
class ImageFolderSequence(_Substituting, Sequence):
    """A folder of numbered image files, in any naming pattern.

    Frame numbers are the numbers in the file names: ``first_frame`` is the smallest
    (0 for CAVIAR's ``…0000.jpg``, 1 for MOTChallenge's ``000001.jpg``). Numbers must be
    contiguous: a gap is an error naming the missing file, or, with ``skip_corrupt``, a
    frame replaced by the previous good one (see the module docstring).

    Parameters
    ----------
    folder : path
        The folder holding the images (other files in it are ignored).
    skip_corrupt : bool
        Replace missing/corrupt frames instead of raising (with a warning).
    name : str, optional
        Sequence name; default the folder's name, or its parent's when the folder is called
        ``frames``, ``img1``, ``images`` or ``img``.
    fps : float
        Frame rate when known (image folders do not say; 0.0 = unknown).
    glob : str, optional
        Only files matching this :mod:`fnmatch` pattern (e.g. ``"frame_*.png"``) are frames:
        use it when a folder mixes several patterns.
    expected_range : (int, int), optional
        Inclusive frame numbers the folder must cover (e.g. from ``seqinfo.ini``); frames
        missing at either end are then detected too.
    ground_truth_path : path, optional
        A ground-truth file :meth:`ground_truth` loads with
        :func:`hmtt.datasets.formats.load_annotation`.
    ground_truth_format : str, optional
        Its format name (inferred when None).
    """

    def __init__(self, folder: str | os.PathLike[str], *, skip_corrupt: bool = False,
                 name: str | None = None, fps: float = 0.0, glob: str | None = None,
                 expected_range: tuple[int, int] | None = None,
                 ground_truth_path: str | os.PathLike[str] | None = None,
                 ground_truth_format: str | None = None) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise SequenceError(f"{self.folder}: not a folder")
        names = _list_images(self.folder)
        if glob is not None:
            import fnmatch

            names = [n for n in names if fnmatch.fnmatchcase(n, glob)]
        self.pattern = find_image_pattern(names, folder=str(self.folder))
        self.skip_corrupt = bool(skip_corrupt)
        if name is None:
            generic = self.folder.name.lower() in ("frames", "img1", "images", "img")
            name = (self.folder.resolve().parent.name if generic else self.folder.resolve().name)
        self.name = name
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps >= 0):
            raise SequenceError(f"{self.folder}: fps must be a finite number >= 0. Got {fps!r}.")
        self.fps = float(fps)
        numbers = self.pattern.numbers
        lo, hi = numbers[0], numbers[-1]
        if expected_range is not None:
            lo, hi = int(expected_range[0]), int(expected_range[1])
            outside = [n for n in numbers if not lo <= n <= hi]
            if outside:
                raise SequenceError(f"{self.folder}: frame {self.pattern.name_of(outside[0])} is "
                                    f"outside the expected frame numbers {lo}..{hi}")
        if hi - lo + 1 - len(numbers) > _MAX_MISSING:
            raise SequenceError(
                f"{self.folder}: the frame numbers span {lo}..{hi} ({hi - lo + 1} frames) but "
                f"only {len(numbers)} images are present (more than {_MAX_MISSING} missing): a "
                "wrong seqLength, or a stray file with a far-off number?")
        self.first_frame = lo
        self.n_frames = hi - lo + 1
        present = dict(zip(numbers, self.pattern.files))
        self._files: list[str | None] = [present.get(n) for n in range(lo, hi + 1)]
        self.missing: tuple[int, ...] = tuple(n for n in range(lo, hi + 1) if n not in present)
        self.substituted: dict[int, str] = {}
        self._grey_warned = False
        self._gt_path = None if ground_truth_path is None else Path(ground_truth_path)
        self._gt_format = ground_truth_format
        self._gt_cache: Annotation | None = None
        if self.missing:
            shown = ", ".join(f"{n} ({self.pattern.name_of(n)})" for n in self.missing[:10])
            more = f" and {len(self.missing) - 10} more" if len(self.missing) > 10 else ""
            msg = (f"{len(self.missing)} missing frame(s) in {self.folder} "
                   f"(pattern {self.pattern.display}): {shown}{more}")
            if not self.skip_corrupt:
                first = self.missing[0]
                raise FrameReadError(msg + ". Pass skip_corrupt=True (--skip-corrupt on "
                                     "the command line) to replace each by the previous frame.", index=first - lo,
                                     path=str(self.folder / self.pattern.name_of(first)))
            for n in self.missing:
                self.substituted[n - lo] = (f"frame {n - lo} ({self.folder / self.pattern.name_of(n)}): "
                                            "missing file")
            _warn(f"{self.name}: {msg}; each is replaced by the previous good frame",
                  CorruptFrameWarning)
        # The size comes from the first decodable frame (the others are decoded lazily).
        self.width = self.height = 0
        probe = self._read_substituting(0)
        self.height, self.width = probe.height, probe.width

    # -------------------------------------------------------------- decoding
    def _path_of(self, index: int) -> str | None:
        f = self._files[index]
        return str(self.folder / (f if f is not None else self.pattern.name_of(self.first_frame + index)))

    def path(self, index: int) -> Path:
        """The file of the frame at 0-based ``index`` (it may be missing)."""
        return Path(self._path_of(index))

    def decode(self, index: int) -> Frame:
        """Decode frame ``index`` strictly: never substitutes, whatever ``skip_corrupt``.

        Raises
        ------
        FrameReadError
            Missing, unreadable, truncated or wrongly sized frame.
        """
        path = self._path_of(index)
        if self._files[index] is None:
            raise FrameReadError("missing file", index=index, path=path)
        try:
            with open(path, "rb") as fh:
                data = fh.read()
        except OSError as exc:
            raise FrameReadError(f"cannot read the file ({exc.strerror or exc})", index=index,
                                 path=path) from exc
        try:
            image, grey = decode_image_bytes(data, os.path.splitext(path)[1])
        except ValueError as exc:
            raise FrameReadError(str(exc), index=index, path=path) from None
        if self.width and (image.shape[1], image.shape[0]) != (self.width, self.height):
            raise FrameReadError(f"size {image.shape[1]}x{image.shape[0]} differs from the "
                                 f"sequence's {self.width}x{self.height}", index=index, path=path)
        if grey and not self._grey_warned:
            self._grey_warned = True
            _warn(f"{self.name}: {path} is a grey (single-channel) image; it is replicated to "
                  "R=G=B, so colour models see no chroma", GreyFrameWarning)
        return Frame(index=index, number=self.first_frame + index, image=image, source=path)

    def _read(self, index: int) -> Frame:
        return self._read_substituting(index)

    # -------------------------------------------------------------- ground truth
    def ground_truth(self) -> Annotation | None:
        """The ground truth given at construction (e.g. a synth folder's ``gt.xml``)."""
        if self._gt_path is None:
            return None
        if self._gt_cache is None:
            from hmtt.datasets.formats import load_annotation  # sibling module, loaded on use

            self._gt_cache = load_annotation(self._gt_path, self._gt_format)
        return self._gt_cache


# ---------------------------------------------------------------------- videos
class _Decoder:
    """An open ``cv2.VideoCapture`` and the index its next read returns."""

    __slots__ = ("cap", "next", "used")

    def __init__(self, cap: cv2.VideoCapture, next_index: int) -> None:
        self.cap, self.next, self.used = cap, next_index, 0


class VideoSequence(_Substituting, Sequence):
    """A video file decoded by OpenCV (``cv2.VideoCapture``).

    Frames are numbered from ``first_frame`` (default 0) in decoding order.

    Container metadata is checked before it is trusted: the frame count is verified by
    seeking to the claimed last frame (a grab there must succeed and the next must fail);
    when that fails (MPEG program streams often claim a wrong count) one pass grabs every
    frame to count them; ``n_frames`` is then the number of frames that decode, and when that
    is more than one short of the container's count the file is reported as truncated
    (:class:`FrameReadError`; with ``skip_corrupt`` the frames that decode are used, with
    ``truncation`` set, a :class:`CorruptFrameWarning`, and a failure of
    ``hmtt-data info --verify``). Random access seeks (``CAP_PROP_POS_FRAMES``) when seeking was found
    frame-accurate (a probe frame reached by seeking equals the one reached by decoding);
    otherwise it decodes forward from the nearest earlier position among up to
    ``max_decoders`` open decoders (restarting the least recently used one from frame 0 when
    all are past the target). Sequential reads never seek. Recently decoded frames are kept in an LRU
    cache of ``cache_mb`` MiB.

    Parameters
    ----------
    path : path
        The video file.
    skip_corrupt : bool
        Replace an undecodable frame by the nearest good one (with a warning).
    name : str, optional
        Default: the file's stem.
    first_frame : int
        Number of the first frame (0: CAVIAR's JPEG N is video frame N).
    verify : {"auto", "always", "never"}
        Counting pass: when the container's count fails the check, always, or never.
    cache_mb : float
        Size of the decoded-frame cache in MiB (0 disables it).
    max_decoders : int
        Decoders kept open at different positions when the video cannot seek, so that
        random access decodes forward from the nearest earlier one.
    """

    def __init__(self, path: str | os.PathLike[str], *, skip_corrupt: bool = False,
                 name: str | None = None, first_frame: int = 0, verify: str = "auto",
                 cache_mb: float = 64.0, max_decoders: int = 4) -> None:
        self.path = Path(path)
        if verify not in ("auto", "always", "never"):
            raise ValueError(f"verify must be 'auto', 'always' or 'never'. Got {verify!r}.")
        if not self.path.is_file():
            raise SequenceError(f"{self.path}: no such video file")
        self.skip_corrupt = bool(skip_corrupt)
        self.name = name if name is not None else self.path.stem
        self.first_frame = int(first_frame)
        self.substituted: dict[int, str] = {}
        cap = self._open()
        claimed = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        fps = cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if math.isfinite(fps) and 0 < fps < 1000 else 0.0
        self.container_frames = int(claimed) if math.isfinite(claimed) and claimed > 0 else 0
        ok, bgr = cap.read()
        if not ok or bgr is None:
            raise SequenceError(f"{self.path}: OpenCV opens the video but cannot decode its "
                                "first frame")
        self.height, self.width = int(bgr.shape[0]), int(bgr.shape[1])
        self._frame_bytes = max(1, bgr.nbytes)
        if not (isinstance(max_decoders, int) and max_decoders >= 1):
            raise ValueError(f"max_decoders must be an int >= 1. Got {max_decoders!r}.")
        self.max_decoders = max_decoders
        self._decoders: list[_Decoder] = [_Decoder(cap, 1)]  # next read returns frame 1
        self._clock = 0
        self._cache: collections.OrderedDict[int, Frame] = collections.OrderedDict()
        self._cache_max = max(0, int(cache_mb * 2**20 // self._frame_bytes))
        self.count_verified = False
        n = self.container_frames
        if verify == "always" or (verify == "auto" and not self._count_checks_out(n)):
            n, probe = self._counting_pass()
            self.count_verified = True
        else:
            probe = None
        if n <= 0:
            raise SequenceError(f"{self.path}: no decodable frame")
        self.n_frames = n
        self.truncation: str | None = None
        if self.count_verified and self.container_frames > n + _COUNT_TOLERANCE:
            # Fewer frames decode than the container announces: most likely a cut file.
            self.truncation = (f"the container announces {self.container_frames} frames but "
                               f"decoding stops after {n}: the file looks truncated")
            if not self.skip_corrupt:
                for d in self._decoders:
                    d.cap.release()
                raise FrameReadError(f"{self.truncation}. Pass skip_corrupt=True "
                                     f"(--skip-corrupt) to use the {n} frames that decode.",
                                     index=n, path=str(self.path))
            _warn(f"{self.path}: {self.truncation}", CorruptFrameWarning)
        self.seekable = self._seek_is_accurate(probe)

    # -------------------------------------------------------------- opening and checks
    def _open(self) -> cv2.VideoCapture:
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise SequenceError(f"{self.path}: OpenCV cannot open it as a video "
                                f"(backends tried by cv2.VideoCapture)")
        return cap

    def _count_checks_out(self, n: int) -> bool:
        """Seek to claimed frame ``n - 1``: it must exist and be the last."""
        if n <= 0:
            return False
        cap = self._open()
        try:
            if n > 1 and not cap.set(cv2.CAP_PROP_POS_FRAMES, n - 1):
                return False
            if not cap.grab():
                return False
            if int(round(cap.get(cv2.CAP_PROP_POS_FRAMES))) != n:
                return False
            return not cap.grab()
        finally:
            cap.release()

    def _counting_pass(self) -> tuple[int, tuple[int, bytes] | None]:
        """Grab every frame; also keep the bytes of a probe frame for the seek check."""
        cap = self._open()
        n, probe = 0, None
        try:
            while cap.grab():
                if n in _SEEK_PROBES:
                    ok, bgr = cap.retrieve()
                    if ok:
                        probe = (n, bgr.tobytes())
                n += 1
        finally:
            cap.release()
        if probe is not None and probe[0] >= n - 1:
            probe = None
        return n, probe

    def _seek_is_accurate(self, probe: tuple[int, bytes] | None) -> bool:
        if self.n_frames < 4:
            return False
        if probe is None:
            # Count verified by seeking: check one middle frame against sequential decoding.
            k = max(p for p in _SEEK_PROBES if p < self.n_frames - 1)
            cap = self._open()
            try:
                for _ in range(k):
                    if not cap.grab():
                        return False
                ok, bgr = cap.read()
                if not ok:
                    return False
                probe = (k, bgr.tobytes())
            finally:
                cap.release()
        k, expected = probe
        cap = self._open()
        try:
            if not cap.set(cv2.CAP_PROP_POS_FRAMES, k):
                return False
            ok, bgr = cap.read()
            return bool(ok) and bgr.tobytes() == expected
        finally:
            cap.release()

    # -------------------------------------------------------------- decoding
    def _path_of(self, index: int) -> str | None:
        return str(self.path)

    def _decoder_for(self, index: int) -> _Decoder:
        """The decoder to read frame ``index`` with, positioned at or before it.

        Sequential reads reuse the decoder that stopped just before ``index``. Otherwise a
        frame-accurate video seeks (short forward jumps decode on); a video that cannot seek
        uses the pooled decoder nearest *before* ``index`` and decodes forward from there,
        or (re)starts a decoder at frame 0.
        """
        pool = self._decoders
        before = [d for d in pool if d.next <= index]
        best = max(before, key=lambda d: d.next) if before else None
        if best is not None and (index - best.next <= _FORWARD_DECODE_MAX or not self.seekable):
            return best
        if self.seekable:
            d = max(pool, key=lambda d: d.used) if pool else None
            if d is None:
                d = _Decoder(self._open(), 0)
                pool.append(d)
            if index > 0 and d.cap.set(cv2.CAP_PROP_POS_FRAMES, index):
                d.next = index
                return d
            d.cap.release()
            d.cap, d.next = self._open(), 0
            return d
        if len(pool) < self.max_decoders:
            d = _Decoder(self._open(), 0)
            pool.append(d)
            return d
        d = min(pool, key=lambda d: d.used)  # least recently used restarts from the beginning
        d.cap.release()
        d.cap, d.next = self._open(), 0
        return d

    def _drop(self, d: _Decoder) -> None:
        d.cap.release()
        self._decoders.remove(d)

    def decode(self, index: int) -> Frame:
        """Decode frame ``index`` strictly (never substitutes)."""
        cached = self._cache.get(index)
        if cached is not None:
            self._cache.move_to_end(index)
            return cached
        d = self._decoder_for(index)
        self._clock += 1
        d.used = self._clock
        while d.next < index:  # decode forward from the nearest earlier position
            if not d.cap.grab():
                stopped = d.next
                self._drop(d)
                raise FrameReadError(f"the decoder stopped at frame {stopped} before "
                                     "reaching this frame", index=index, path=str(self.path))
            d.next += 1
        ok, bgr = d.cap.read()
        if not ok or bgr is None:
            self._drop(d)
            raise FrameReadError("OpenCV cannot decode this frame", index=index,
                                 path=str(self.path))
        d.next = index + 1
        if bgr.shape[:2] != (self.height, self.width):
            raise FrameReadError(f"size {bgr.shape[1]}x{bgr.shape[0]} differs from the first "
                                 f"frame's {self.width}x{self.height}", index=index,
                                 path=str(self.path))
        frame = Frame(index=index, number=self.first_frame + index,
                      image=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), source=str(self.path))
        if self._cache_max:
            self._cache[index] = frame
            if len(self._cache) > self._cache_max:
                self._cache.popitem(last=False)
        return frame

    def _read(self, index: int) -> Frame:
        return self._read_substituting(index)

    def close(self) -> None:
        """Release the decoders (they are reopened on the next read)."""
        for d in self._decoders:
            d.cap.release()
        self._decoders.clear()

    def __del__(self) -> None:
        for d in getattr(self, "_decoders", ()):
            d.cap.release()


# ---------------------------------------------------------------------- MOTChallenge
@dataclass(frozen=True, slots=True, eq=False)
class MOTDetections:
    """The public detections of a MOTChallenge sequence (``det/det.txt``).

    Attributes
    ----------
    frames : (N,) int64 ndarray
        Frame number of each detection.
    boxes_xywh : (N, 4) float64 ndarray
        Top-left x, y, width, height in pixels.
    scores : (N,) float64 ndarray
        Detector confidence (column 7).
    """

    frames: np.ndarray
    boxes_xywh: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return int(self.frames.shape[0])

    def at(self, number: int) -> tuple[np.ndarray, np.ndarray]:
        """``(boxes_xywh (K, 4), scores (K,))`` of frame ``number``."""
        sel = self.frames == number
        return self.boxes_xywh[sel], self.scores[sel]


def read_mot_detections(path: str | os.PathLike[str]) -> MOTDetections:
    """Parse a MOTChallenge ``det.txt`` (``frame,id,x,y,w,h,conf[,x,y,z]``, id usually -1),
    with the MOTChallenge text reader of :mod:`hmtt.datasets.formats.mot` (same size bound,
    encoding and number checks; ids may repeat, as detections have none).

    Raises
    ------
    FormatError
        With the file, the 1-based line and the column of the first bad row.
    """
    from hmtt.datasets.formats import mot  # sibling module, loaded on use

    p = str(path)
    frames, boxes, scores = [], [], []
    for lineno, toks in mot.iter_rows(mot.read_text(p), p, min_columns=7, max_columns=None,
                                      layout="frame,id,x,y,w,h,conf"):
        frame = int(mot.parse_number(toks[0], 1, p, lineno, integer=True))
        x, y, w, h, conf = (mot.parse_number(toks[i], i + 1, p, lineno) for i in range(2, 7))
        if w < 0 or h < 0:
            raise FormatError(f"box size must be non-negative. Got w={toks[4]}, h={toks[5]}.",
                              path=p, line=lineno, element="column 5" if w < 0 else "column 6")
        frames.append(frame)
        boxes.append((x, y, w, h))
        scores.append(conf)
    return MOTDetections(frames=np.asarray(frames, dtype=np.int64),
                         boxes_xywh=np.asarray(boxes, dtype=np.float64).reshape(-1, 4),
                         scores=np.asarray(scores, dtype=np.float64))


def _read_seqinfo(path: Path) -> dict[str, str]:
    parser = configparser.ConfigParser(interpolation=None)
    try:
        with open(path, encoding="utf-8") as fh:
            parser.read_file(fh)
    except (OSError, UnicodeDecodeError, configparser.Error) as exc:
        raise SequenceError(f"{path}: cannot parse seqinfo.ini ({exc})") from exc
    if not parser.has_section("Sequence"):
        raise SequenceError(f"{path}: no [Sequence] section")
    return {k.lower(): v.strip() for k, v in parser.items("Sequence")}


def _int_field(info: dict[str, str], key: str, path: Path) -> int | None:
    if key not in info:
        return None
    try:
        return int(info[key])
    except ValueError:
        raise SequenceError(f"{path}: {key}={info[key]!r} is not an integer") from None


class MOTSequence(ImageFolderSequence):
    """A MOTChallenge sequence folder.

    Layout: images in ``img1/`` (MOTChallenge) or ``frames/`` (the TUD-Campus copy in the
    shared data), or the ``imDir`` named by ``seqinfo.ini``; optional ``gt/gt.txt``,
    ``det/det.txt`` and ``seqinfo.ini``. When ``seqinfo.ini`` is present its ``name``,
    ``frameRate`` and ``seqLength`` are used (frames must then cover ``1..seqLength``) and
    ``imWidth``/``imHeight`` are checked against the images; it is never required.

    Parameters
    ----------
    folder : path
        The sequence folder (the one holding ``img1/``).
    skip_corrupt : bool
        As for :class:`ImageFolderSequence`.
    """

    def __init__(self, folder: str | os.PathLike[str], *, skip_corrupt: bool = False) -> None:
        root = Path(folder)
        if not root.is_dir():
            raise SequenceError(f"{root}: not a folder")
        self.root = root
        ini = root / "seqinfo.ini"
        info = _read_seqinfo(ini) if ini.is_file() else {}
        self.seqinfo = info
        candidates = ([info["imdir"]] if "imdir" in info else []) + ["img1", "frames"]
        image_dir = next((root / c for c in candidates if (root / c).is_dir()), None)
        if image_dir is None:
            raise SequenceError(f"{root}: not a MOTChallenge folder (no {' or '.join(candidates)}/ "
                                "image folder)")
        fps = 0.0
        if "framerate" in info:
            try:
                fps = float(info["framerate"])
            except ValueError:
                raise SequenceError(f"{ini}: frameRate={info['framerate']!r} is not a number") from None
        length = _int_field(info, "seqlength", ini)
        ext = info.get("imext")
        super().__init__(image_dir, skip_corrupt=skip_corrupt,
                         name=info.get("name") or root.resolve().name, fps=fps,
                         glob=f"*{ext}" if ext else None,
                         expected_range=(1, length) if length is not None else None)
        for key, actual in (("imwidth", self.width), ("imheight", self.height)):
            declared = _int_field(info, key, ini)
            if declared is not None and declared != actual:
                raise SequenceError(f"{ini}: {key}={declared} but the images are "
                                    f"{self.width}x{self.height}")
        gt = root / "gt" / "gt.txt"
        det = root / "det" / "det.txt"
        self.gt_path = gt if gt.is_file() else None
        self.det_path = det if det.is_file() else None

    def ground_truth(self) -> Annotation | None:
        """``gt/gt.txt`` as an Annotation (None when the folder has none), with this
        sequence's metadata."""
        if self.gt_path is None:
            return None
        if self._gt_cache is None:
            from hmtt.datasets.formats import load_annotation  # sibling module, loaded on use

            ann = load_annotation(self.gt_path, "mot")
            self._gt_cache = ann.replace(sequence=self.info())
        return self._gt_cache

    def detections(self) -> MOTDetections | None:
        """``det/det.txt`` (None when the folder has none)."""
        return None if self.det_path is None else read_mot_detections(self.det_path)
