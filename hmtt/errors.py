"""The project's own exception types.

Every error caused by user input (a file, a frame, a parameter) is one of these, never an
``AssertionError``. Messages name the file, the frame, the line or the element at fault.
"""

from __future__ import annotations

__all__ = [
    "HmttError",
    "FormatError",
    "UnsafeXMLError",
    "SequenceError",
    "FrameReadError",
    "ConfigError",
    "AnnotationError",
    "EvaluationError",
    "LockedError",
]


class HmttError(Exception):
    """Base class of every error hmtt raises for bad input."""


class FormatError(HmttError, ValueError):
    """A file does not follow its format.

    Parameters
    ----------
    message : str
        What is wrong.
    path : str, optional
        The file at fault.
    line : int, optional
        1-based line number in that file, when known.
    element : str, optional
        The XML element, column or field at fault, when known.
    """

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 element: str | None = None) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        self.element = element
        where = []
        if self.path is not None:
            where.append(self.path)
        if line is not None:
            where.append(f"line {line}")
        if element is not None:
            where.append(f"<{element}>" if not element.startswith("<") else element)
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class UnsafeXMLError(FormatError):
    """An XML document declares entities, a DTD, or refers to outside resources."""


class SequenceError(HmttError):
    """A sequence cannot be opened or does not have the expected layout."""


class FrameReadError(SequenceError):
    """A frame is missing, unreadable or truncated.

    Attributes
    ----------
    index : int
        0-based position of the frame in the sequence.
    path : str or None
        The file that holds it (None for video containers read as a stream).
    """

    def __init__(self, message: str, *, index: int, path: str | None = None) -> None:
        self.index = index
        self.path = path
        where = f"frame {index}" + (f" ({path})" if path else "")
        super().__init__(f"{where}: {message}")


class ConfigError(HmttError, ValueError):
    """A configuration value or file is invalid."""


class AnnotationError(HmttError, ValueError):
    """An annotation edit or a ground-truth object is inconsistent."""


class EvaluationError(HmttError, ValueError):
    """Ground truth and results cannot be scored together."""


class LockedError(HmttError):
    """Another process holds the lock on an annotation file."""
