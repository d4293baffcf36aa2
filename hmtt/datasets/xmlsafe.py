"""The only way hmtt parses XML: lxml hardened against entity and DTD attacks.

Every XML reader of hmtt (ground-truth formats, the XSD validator, configuration
sidecars) goes through :func:`parse_xml`. The parser

* never loads a DTD, never resolves entities, never touches the network
  (``XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
  dtd_validation=False, huge_tree=False)``);
* rejects, *before parsing*, any document whose raw bytes contain an entity declaration
  (``<!ENTITY``), an attribute-list declaration (``<!ATTLIST``: lxml hands its defaults
  to elements lacking the attribute, so a DOCTYPE could inject frame numbers or ids the
  file does not contain) or a DOCTYPE with an external identifier (``SYSTEM`` /
  ``PUBLIC``), and checks again after parsing (``docinfo`` and the internal DTD subset), raising
  :class:`~hmtt.errors.UnsafeXMLError` naming the file; so "billion laughs" expansions and
  external entities (``file:///etc/passwd``) are never read;
* bounds the input size: at most :data:`DEFAULT_MAX_BYTES` (512 MiB) unless a
  ``max_bytes`` argument or the ``HMTT_XML_MAX_BYTES`` environment variable says otherwise;
* reports malformed XML as :class:`~hmtt.errors.FormatError` with the file and line.

A bare ``<!DOCTYPE name>`` (or an internal subset without entity or attribute
declarations, e.g. ``<!ELEMENT ...>`` only) is accepted and ignored. The raw-byte scan is deliberately conservative: the text
``<!ENTITY`` inside a comment also rejects the document.
"""

from __future__ import annotations

import codecs
import os
import re
from pathlib import Path

from lxml import etree

from hmtt.errors import FormatError, UnsafeXMLError

__all__ = ["DEFAULT_MAX_BYTES", "size_limit", "parse_xml", "read_bounded", "make_parser",
           "source_name", "as_utf8"]

DEFAULT_MAX_BYTES = 512 * 1024 * 1024
"""Largest XML document accepted by default (bytes): 512 MiB."""

_ENV_MAX = "HMTT_XML_MAX_BYTES"

_ENTITY_RE = re.compile(rb"<!ENTITY", re.IGNORECASE)
# an attribute-list declaration: lxml gives its defaults to elements that lack the
# attribute (``el.get``), so a DOCTYPE could inject values the file does not contain
_ATTLIST_RE = re.compile(rb"<!ATTLIST", re.IGNORECASE)
# DOCTYPE name followed (before any internal subset or the closing '>') by SYSTEM/PUBLIC
_EXTERNAL_DOCTYPE_RE = re.compile(rb"<!DOCTYPE\s+[^\s>\[]+\s+(SYSTEM|PUBLIC)\b", re.IGNORECASE)
_DOCTYPE_RE = re.compile(rb"<!DOCTYPE", re.IGNORECASE)

_BOMS = (
    (codecs.BOM_UTF32_LE, "utf-32-le"),
    (codecs.BOM_UTF32_BE, "utf-32-be"),
    (codecs.BOM_UTF16_LE, "utf-16-le"),
    (codecs.BOM_UTF16_BE, "utf-16-be"),
)


def size_limit(override: int | None = None) -> int:
    """The size bound in force: ``override``, else ``$HMTT_XML_MAX_BYTES``, else 512 MiB."""
    if override is not None:
        if override <= 0:
            raise ValueError(f"max_bytes must be positive. Got {override}.")
        return int(override)
    env = os.environ.get(_ENV_MAX)
    if env:
        try:
            value = int(env)
        except ValueError:
            raise FormatError(f"{_ENV_MAX} must be a positive integer. Got {env!r}.") from None
        if value <= 0:
            raise FormatError(f"{_ENV_MAX} must be a positive integer. Got {env!r}.")
        return value
    return DEFAULT_MAX_BYTES


def make_parser() -> etree.XMLParser:
    """A fresh hardened lxml parser (no DTD, no entities, no network, no huge trees)."""
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                           dtd_validation=False, huge_tree=False, remove_blank_text=False)


def source_name(source: str | os.PathLike[str] | bytes, name: str | None = None) -> str:
    """How error messages name ``source``."""
    if name is not None:
        return name
    if isinstance(source, (bytes, bytearray, memoryview)):
        return "<bytes>"
    return str(source)


def read_bounded(path: str | os.PathLike[str], limit: int) -> bytes:
    """Read a whole file, refusing files over ``limit`` bytes (checked before and while
    reading). Raises :class:`UnsafeXMLError` when too big, :class:`FormatError` when the
    file cannot be read."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > limit:
            raise UnsafeXMLError(f"file is {size} bytes, over the {limit}-byte XML size limit "
                                 f"(set {_ENV_MAX} to raise it)", path=str(p))
        with open(p, "rb") as fh:
            data = fh.read(limit + 1)
    except UnsafeXMLError:
        raise
    except OSError as exc:
        raise FormatError(f"cannot read file: {exc.strerror or exc}", path=str(p)) from None
    if len(data) > limit:
        raise UnsafeXMLError(f"file is over the {limit}-byte XML size limit "
                             f"(set {_ENV_MAX} to raise it)", path=str(p))
    return data


def as_utf8(data: bytes) -> bytes:
    """``data`` re-encoded as UTF-8 when it is a UTF-16/32 document (with a byte-order mark,
    or without one when it starts with ``<`` in that encoding), else unchanged. Used to scan
    for declarations (an attacker cannot hide ``<!ENTITY`` behind a wide encoding) and by
    :func:`hmtt.datasets.formats.detect_format` on a file's head (which may end mid-character:
    undecodable bytes are replaced)."""
    for bom, enc in _BOMS:
        if data.startswith(bom):
            return data[len(bom):].decode(enc, errors="replace").encode("utf-8")
    head = data[:4]
    if len(head) == 4 and (head[0] == 0 or head[1] == 0):  # BOM-less wide encodings
        for enc in ("utf-32-be", "utf-32-le", "utf-16-be", "utf-16-le"):
            text = data.decode(enc, errors="replace")
            if text.lstrip().startswith("<"):
                return text.encode("utf-8")
    return data


def _line_of(data: bytes, pos: int) -> int:
    return data.count(b"\n", 0, pos) + 1


def _reject_declarations(data: bytes, name: str) -> None:
    scan = as_utf8(data)
    m = _ENTITY_RE.search(scan)
    if m:
        raise UnsafeXMLError("the document declares an entity (<!ENTITY ...>); entity "
                             "declarations are refused, nothing was expanded or read",
                             path=name, line=_line_of(scan, m.start()), element="!ENTITY")
    m = _ATTLIST_RE.search(scan)
    if m:
        raise UnsafeXMLError("the document declares attribute defaults (<!ATTLIST ...>); "
                             "they would add values the elements do not contain, so they "
                             "are refused", path=name, line=_line_of(scan, m.start()),
                             element="!ATTLIST")
    m = _EXTERNAL_DOCTYPE_RE.search(scan)
    if m:
        raise UnsafeXMLError("the DOCTYPE refers to an external DTD "
                             f"({m.group(1).decode().upper()}); external references are "
                             "refused, nothing was read", path=name,
                             line=_line_of(scan, m.start()), element="!DOCTYPE")


def _check_docinfo(tree: etree._ElementTree, name: str) -> None:
    info = tree.docinfo
    if info.system_url or info.public_id:
        raise UnsafeXMLError("the DOCTYPE refers to an external DTD; refused", path=name,
                             element="!DOCTYPE")
    dtd = info.internalDTD
    if dtd is not None:
        if any(True for _ in dtd.entities()):
            raise UnsafeXMLError("the internal DTD declares entities; refused", path=name,
                                 element="!ENTITY")
        if dtd.system_url or dtd.external_id:
            raise UnsafeXMLError("the DOCTYPE refers to an external DTD; refused", path=name,
                                 element="!DOCTYPE")
        if any(True for el in dtd.iterelements() for _ in el.iterattributes()):
            raise UnsafeXMLError("the internal DTD declares attributes (defaults would add "
                                 "values the elements do not contain); refused", path=name,
                                 element="!ATTLIST")
    for node in tree.iter(etree.Entity):  # unresolved entity references left in the tree
        raise UnsafeXMLError(f"entity reference {node.text} is refused", path=name,
                             line=node.sourceline, element="!ENTITY")


def parse_xml(source: str | os.PathLike[str] | bytes, *, name: str | None = None,
              max_bytes: int | None = None) -> etree._ElementTree:
    """Parse an XML file or byte string safely.

    Parameters
    ----------
    source : path or bytes
        A file path, or the document itself as bytes.
    name : str, optional
        How error messages name the document (default: the path, or ``<bytes>``).
    max_bytes : int, optional
        Size bound in bytes (default :func:`size_limit`: ``$HMTT_XML_MAX_BYTES`` or 512 MiB).

    Returns
    -------
    lxml.etree._ElementTree
        The parsed document; elements carry ``sourceline``.

    Raises
    ------
    UnsafeXMLError
        Entity declarations, external DTD references, or a document over the size bound.
    FormatError
        Unreadable file or malformed XML (with the line of the first error).
    """
    limit = size_limit(max_bytes)
    label = source_name(source, name)
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
        if len(data) > limit:
            raise UnsafeXMLError(f"document is {len(data)} bytes, over the {limit}-byte XML "
                                 f"size limit (set {_ENV_MAX} to raise it)", path=label)
    else:
        data = read_bounded(source, limit)
    _reject_declarations(data, label)
    if not data or data.isspace():  # isspace stops at the first other byte; strip() copies
        raise FormatError("empty document (no XML root element)", path=label, line=1)
    parser = make_parser()
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno and exc.lineno > 0 else None
        msg = (exc.msg or str(exc)).strip()
        raise FormatError(f"malformed XML: {msg}", path=label, line=line) from None
    except (ValueError, LookupError) as exc:  # e.g. unknown encoding declaration
        raise FormatError(f"malformed XML: {exc}", path=label) from None
    if root is None:
        raise FormatError("no XML root element", path=label, line=1)
    tree = root.getroottree()
    _check_docinfo(tree, label)
    return tree
