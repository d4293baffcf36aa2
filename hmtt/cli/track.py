"""``hmtt-track``: run a tracker on a sequence."""

from __future__ import annotations

from hmtt.cli._common import make_parser, run

DESCRIPTION = """Run a multiple-target tracker on a sequence and write its tracks.

SEQUENCE is an image folder, a video file, a MOTChallenge folder, a folder written by
`hmtt-data synth`, or synth:SCENARIO[:SEED]."""


def build_parser():
    p = make_parser("hmtt-track", DESCRIPTION)
    return p


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv)
