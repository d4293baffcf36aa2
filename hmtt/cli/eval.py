"""``hmtt-eval``: score tracking results against ground truth."""

from __future__ import annotations

from hmtt.cli._common import make_parser, run

DESCRIPTION = """Score tracking results against ground truth: the thesis's measures (position
and size error, broken identities, event timing) and CLEAR MOT, IDF1 and HOTA."""


def build_parser():
    p = make_parser("hmtt-eval", DESCRIPTION)
    return p


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv)
