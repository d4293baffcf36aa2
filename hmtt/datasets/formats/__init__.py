"""Ground-truth file formats: one registry, one reader and one writer per format.

=========  ===========================================  =====================================
name       format                                       holds
=========  ===========================================  =====================================
``hmtt``   canonical hmtt XML (XSD in                   everything in :mod:`hmtt.annotations`
           ``hmtt/datasets/schema/hmtt.xsd``)
``caviar`` CAVIAR CVML XML                              boxes, ids, groups with members,
                                                        orientation, appearance, hypotheses,
                                                        body parts (rest in ``caviar.*``
                                                        attributes)
``pets``   PETS 2009 XML (``box h w xc yc``)            single-target boxes
``mot``    MOTChallenge txt (gt and results)            single-target boxes, confidence,
                                                        class/visibility columns
``cvat``   CVAT for video XML 1.1                       single-target tracks of boxes or
                                                        polygons, outside/occluded/keyframe
=========  ===========================================  =====================================

:func:`load_annotation` infers the format from the content (root element, text layout)
when ``format`` is None; :func:`save_annotation` from the file extension and, for ``.xml``,
defaults to ``hmtt``. A writer returns the list of what the target format could not hold
(empty for a lossless write), so that ``hmtt-annotate convert`` can warn.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from hmtt.annotations import Annotation
from hmtt.datasets.xmlsafe import as_utf8
from hmtt.errors import FormatError

__all__ = ["FORMATS", "FormatSpec", "load_annotation", "save_annotation", "detect_format",
           "losses", "format_names", "output_format"]


@dataclass(frozen=True)
class FormatSpec:
    """One ground-truth format: its name, what it is, its readers and writers.

    ``read(path, **options) -> Annotation``; ``write(ann, path) -> list[str]`` (what was
    dropped); ``losses(ann) -> list[str]`` the same list without writing; ``groups``: the
    format holds group records (with their members).
    """

    name: str
    description: str
    extensions: tuple[str, ...]
    read: Callable[..., Annotation]
    write: Callable[[Annotation, str | os.PathLike[str]], list[str]]
    losses: Callable[[Annotation], list[str]]
    groups: bool = False


def _registry() -> dict[str, FormatSpec]:
    from hmtt.datasets.formats import caviar, cvat, hmtt_xml, mot, pets  # noqa: PLC0415

    specs = [
        FormatSpec("hmtt", "canonical hmtt XML (lossless)", (".xml", ".hmtt.xml"),
                   hmtt_xml.read, hmtt_xml.write, hmtt_xml.losses, groups=True),
        FormatSpec("caviar", "CAVIAR CVML XML", (".xml",), caviar.read, caviar.write,
                   caviar.losses, groups=True),
        FormatSpec("pets", "PETS 2009 XML", (".xml",), pets.read, pets.write, pets.losses),
        FormatSpec("mot", "MOTChallenge txt (gt or results)", (".txt",), mot.read, mot.write,
                   mot.losses),
        FormatSpec("cvat", "CVAT for video XML 1.1", (".xml",), cvat.read, cvat.write,
                   cvat.losses),
    ]
    return {s.name: s for s in specs}


def format_names() -> list[str]:
    return list(FORMATS.keys())


def _spec(name: str) -> FormatSpec:
    if name not in FORMATS:
        raise FormatError(f"unknown ground-truth format {name!r}; valid formats: "
                          f"{', '.join(FORMATS)}")
    return FORMATS[name]


_ROOT_RE = re.compile(rb"<([A-Za-z_][\w.\-]*)")
_HEAD_BYTES = 1 << 16


def _root_tag(head: bytes) -> str | None:
    """Name of the first element in ``head`` (skipping the declaration, comments, PIs and
    DOCTYPE)."""
    pos = 0
    while True:
        i = head.find(b"<", pos)
        if i < 0 or i + 1 >= len(head):
            return None
        nxt = head[i + 1:i + 2]
        if nxt in (b"?", b"!"):
            if head.startswith(b"<!--", i):
                close = head.find(b"-->", i + 4)
                end = -1 if close < 0 else close + 3
            else:
                close = head.find(b">", i)
                end = -1 if close < 0 else close + 1
            if end < 0:  # unclosed comment, declaration or PI: no root element in sight
                return None
            pos = end
            continue
        m = _ROOT_RE.match(head, i)
        return m.group(1).decode("ascii", "replace") if m else None


def detect_format(path: str | os.PathLike[str]) -> str:
    """The format name of a ground-truth file, from its content.

    XML root ``<hmtt>`` → ``hmtt``; ``<annotations>`` → ``cvat``; ``<dataset>`` →
    ``caviar`` when CVML elements (``grouplist``, ``orientation``, ``appearance``,
    ``hypothesislist``) appear in the first 64 KiB, else ``pets``. A text file of
    comma-separated numbers → ``mot``.

    Raises
    ------
    FormatError
        The file cannot be read or matches no format.
    """
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(_HEAD_BYTES)
    except OSError as exc:
        raise FormatError(f"cannot read file: {exc.strerror or exc}", path=str(p)) from None
    head = as_utf8(head)  # UTF-16/32 XML, which xmlsafe reads, looked at as UTF-8
    stripped = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if stripped.startswith(b"<"):
        tag = _root_tag(stripped)
        if tag is None:
            raise FormatError(f"no XML root element in the first {_HEAD_BYTES // 1024} KiB "
                              "(cannot tell the format); name the format explicitly",
                              path=str(p))
        if tag == "hmtt":
            return "hmtt"
        if tag == "annotations":
            return "cvat"
        if tag == "dataset":
            if any(k in head for k in (b"<grouplist", b"<orientation", b"<appearance",
                                       b"<hypothesislist")):
                return "caviar"
            return "pets"
        raise FormatError(f"XML root element <{tag}> matches no ground-truth format "
                          "(expected <hmtt>, <dataset> (CAVIAR/PETS) or <annotations> (CVAT)); "
                          "name the format explicitly", path=str(p))
    first = stripped.split(b"\n", 1)[0].strip()
    if not first and p.suffix.lower() == ".txt":
        return "mot"
    if re.fullmatch(rb"[-+0-9.eE,\s]+", first or b"x") and first.count(b",") >= 5:
        return "mot"
    if p.suffix.lower() == ".txt":
        return "mot"
    raise FormatError("cannot tell the ground-truth format from the content; name it "
                      f"(one of {', '.join(FORMATS)})", path=str(p))


def load_annotation(path: str | os.PathLike[str], format: str | None = None,
                    **options) -> Annotation:
    """Read a ground-truth (or results) file.

    Parameters
    ----------
    path : path
        The file.
    format : str, optional
        One of ``hmtt caviar pets mot cvat``; inferred from the content when None.
    **options
        Reader options (``mot``: ``first_frame``).

    Raises
    ------
    FormatError
        Malformed file (with file, line and element), :class:`UnsafeXMLError` for refused
        XML.
    """
    name = format or detect_format(path)
    return _spec(name).read(path, **options)


def output_format(path: str | os.PathLike[str]) -> str:
    """The format :func:`save_annotation` picks for ``path`` when none is named."""
    path = Path(path)
    name = path.name.lower()
    if name.endswith(".txt"):
        return "mot"
    if name.endswith(".cvat.xml"):
        return "cvat"
    if name.endswith(".caviar.xml") or name.endswith(".cvml.xml"):
        return "caviar"
    if name.endswith(".pets.xml"):
        return "pets"
    if name.endswith(".xml"):
        return "hmtt"
    raise FormatError("cannot tell the output format from the file name; name it "
                      f"(one of {', '.join(FORMATS)})", path=str(path))


def save_annotation(ann: Annotation, path: str | os.PathLike[str],
                    format: str | None = None) -> list[str]:
    """Write ``ann`` atomically (temporary file + rename) in ``format``.

    ``format`` None: ``.txt`` → ``mot``; ``.cvat.xml`` → ``cvat``; ``.caviar.xml`` /
    ``.cvml.xml`` → ``caviar``; ``.pets.xml`` → ``pets``; other ``.xml`` → ``hmtt``.

    Returns
    -------
    list of str
        What the format could not hold and was dropped (empty when lossless).
    """
    name = format or output_format(path)
    return _spec(name).write(ann, path)


def losses(ann: Annotation, format: str) -> list[str]:
    """What writing ``ann`` in ``format`` would drop (empty when lossless)."""
    return _spec(format).losses(ann)


FORMATS: dict[str, FormatSpec] = _registry()
"""Registered formats by name: ``hmtt``, ``caviar``, ``pets``, ``mot``, ``cvat``."""
