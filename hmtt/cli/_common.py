"""What every hmtt command line shares: parser construction, error reporting, exit codes."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from typing import Any, Callable

from hmtt import __version__
from hmtt.errors import HmttError

__all__ = ["make_parser", "run", "print_json", "add_common", "without_low_level",
           "check_out_dir", "EXIT_OK", "EXIT_FAIL", "EXIT_USAGE"]

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(HmttError):
    """A bad option value found after parsing (exit 2, like argparse's own usage errors)."""


def int_at_least(minimum: int, what: str = "an integer"):
    """An argparse ``type``: an integer >= ``minimum`` (usage error, exit 2, otherwise)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected {what} >= {minimum}. Got {text!r}.")
        return value

    return parse


positive_int = int_at_least(1)


def format_choices() -> list[str]:
    """``choices`` of a format option: the names of :data:`hmtt.datasets.formats.FORMATS`, so
    that a mistyped one is a usage error naming the option, before any file is read."""
    from hmtt.datasets.formats import format_names

    return format_names()


def add_skip_corrupt(p) -> None:
    """``--skip-corrupt``: open the SEQUENCE leniently (hmtt.datasets.open_sequence)."""
    p.add_argument("--skip-corrupt", action="store_true",
                   help="replace each missing or corrupt frame by the previous good one (with "
                        "a warning) and use the frames of a truncated video that decode; "
                        "without it they are errors")


def add_mot_preprocessing(p) -> None:
    """``--mot-preprocessing``: MOTChallenge's distractor handling (hmtt.evaluate.motchallenge)."""
    from hmtt.evaluate.config import MotPreprocessing

    p.add_argument("--mot-preprocessing", choices=[m.value for m in MotPreprocessing],
                   default=MotPreprocessing.MOT17.value,
                   help="MOTChallenge ground truth with a class column: drop results on "
                        "distractors and non-pedestrian boxes as TrackEval (default mot17; "
                        "off: only flag-0 rows)")


class _Parser(argparse.ArgumentParser):
    """argparse parser that exits with 2 on usage errors (argparse's own convention)."""


def make_parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = _Parser(prog=prog, description=description,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"{prog} {__version__}")
    return p


def add_common(p: argparse.ArgumentParser, *, json_flag: bool = True) -> None:
    """``--quiet`` (no progress bar) and, optionally, ``--json`` (machine-readable output)."""
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar on stderr")
    if json_flag:
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def check_out_dir(path, option: str = "--out") -> None:
    """Fail now, not after the (possibly long) work, when the output folder ``path`` can
    never be made: it is a file, or the nearest of its existing ancestors is a file."""
    from pathlib import Path

    out = Path(path)
    if out.exists():
        if not out.is_dir():
            raise HmttError(f"{option} {path}: exists and is not a folder")
        return
    for parent in out.absolute().parents:  # the folder to be made under the first that exists
        if parent.exists():
            if not parent.is_dir():
                raise HmttError(f"{option} {path}: {parent} is not a folder, so the output "
                                "folder cannot be made under it")
            return


def check_tracker_name(name: str, option: str = "--tracker", hint: str = "") -> None:
    """UsageError (exit 2) naming ``option`` and the registered trackers when ``name`` is
    not one of them; ``hint`` is appended to the message."""
    from hmtt.pipeline import TRACKERS

    if name not in TRACKERS:
        names = ", ".join(sorted(TRACKERS)) or "none (no tracker is installed yet)"
        raise UsageError(f"{option}: unknown tracker {name!r}; available trackers: "
                         f"{names}.{hint}")


def check_regions_used(tracker: str, regions) -> None:
    """HmttError when ``--regions`` is given to a tracker that does not use scene regions
    (pf, baseline): it would track the whole image, silently."""
    from hmtt.pipeline import get_tracker

    if regions is not None and not get_tracker(tracker).regions:
        raise HmttError(f"tracker {tracker!r} does not use scene regions; drop --regions")


def print_json(obj: Any) -> None:
    """Deterministic JSON on stdout."""
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def _warning_printer(prog: str):
    """``warnings.showwarning`` for a command: hmtt's own warnings (bad or suspicious input:
    a substituted frame, a renumbered result, ...) as ``PROG: warning: message``, without
    the Python source line; any other warning as Python prints it."""
    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if category.__module__.startswith("hmtt."):
            print(f"{prog}: warning: {message}", file=sys.stderr)
        else:
            original(message, category, filename, lineno, file, line)

    return show


def run(parser: argparse.ArgumentParser, argv: list[str] | None,
        handler: Callable[[argparse.Namespace], int] | None = None) -> int:
    """Parse ``argv`` and call ``handler`` (or ``args.func``); map errors to exit codes.

    A :class:`~hmtt.errors.HmttError` or an ``OSError`` (the message names the file) prints
    ``PROG: error: message`` and returns 1; usage
    errors return 2; ``--help`` returns 0.
    """
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help / --version (0) or a usage error (2)
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    func = handler or getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        with warnings.catch_warnings():  # restores the previous showwarning on the way out
            warnings.showwarning = _warning_printer(parser.prog)
            # hmtt's own warnings are part of the command's report: shown every time
            warnings.filterwarnings("always", category=UserWarning, module=r"hmtt\.")
            return int(func(args) or 0)
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except HmttError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except OSError as exc:  # an output that cannot be written (no such folder, full disk, ...)
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return 130


def without_low_level(ann, source, *, prog: str = "hmtt-annotate", hint: str = "",
                      quiet: bool = False):
    """``ann`` without a tracker output's low-level tracks (hmtt-track's tracks.xml holds
    them as targets marked level=llt, :func:`hmtt.pipeline.with_low_level`: other views of
    the tracked people, not people), saying on stderr how many were left out (unless
    ``quiet``); ``hint`` ends that line."""
    people = ann.without_low_level()
    if (n := len(ann.targets) - len(people.targets)) and not quiet:
        print(f"{prog}: note: {source}: its {n} low-level track(s) (targets marked level=llt) "
              f"left out{hint}", file=sys.stderr)
    return people
