"""``pf-experiment``: the thesis's synthetic particle-filter experiment (§6.2) as a report.

Registered as ``hmtt-eval pf-experiment``; ``main(argv)`` runs it on its own.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hmtt.cli._common import add_common, make_parser, print_json, run

DESCRIPTION = """Reproduce the thesis's synthetic particle-filter experiment (§6.2): on the
pf-crossing scene, one run per seed with and without the weight normalisation (Table 6.1),
with and without the regularisation and speed feedback (Table 6.2, Fig. 6.2), and the
sample survival rate and survival diagnostic (Table 6.3). Writes OUT/pf_report.html (the
tables beside the thesis's own numbers), OUT/results.json and the PNG figures.

example:
  hmtt-eval pf-experiment --out reports/pf --seeds 0 1 2 3 4 5"""


def _add_arguments(p) -> None:
    from hmtt.pf.experiment import CONDITIONS

    p.add_argument("--out", required=True, type=Path, help="output folder (created)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5],
                   help="scene and filter seeds, one run each (default: 0 1 2 3 4 5)")
    p.add_argument("--frames", type=int, default=300, help="T, frames per run (default 300)")
    p.add_argument("--samples", type=int, default=100, help="N, samples (default 100)")
    p.add_argument("--scenario", default="pf-crossing", help="synthetic scenario (default pf-crossing)")
    p.add_argument("--conditions", nargs="+", choices=sorted(CONDITIONS),
                   default=["full", "no-normalisation", "no-regularisation"],
                   help="conditions to run (default: all three)")
    p.add_argument("--config", type=Path, default=None,
                   help="TOML file of the base PFConfig (default: the experiment's base)")
    add_common(p)


def build_parser():
    p = make_parser("hmtt-eval pf-experiment", DESCRIPTION)
    _add_arguments(p)
    return p


def register(subparsers) -> None:
    """Add ``pf-experiment`` to ``hmtt-eval``."""
    import argparse

    p = subparsers.add_parser("pf-experiment", help="reproduce the thesis's §6.2 particle-filter experiment",
                              description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_arguments(p)
    p.set_defaults(func=_run)


def _run(args) -> int:
    from hmtt.config import load_config
    from hmtt.errors import ConfigError
    from hmtt.pf import PFConfig
    from hmtt.pf.experiment import ExperimentConfig, run_experiment
    from hmtt.reports.pf_report import json_clean, write_report

    kwargs = {}
    if args.config is not None:
        kwargs["base"] = load_config(PFConfig, args.config)
    try:
        cfg = ExperimentConfig(scenario=args.scenario, seeds=tuple(args.seeds),
                               n_frames=args.frames, n_samples=args.samples,
                               conditions=tuple(args.conditions), **kwargs)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    result = run_experiment(cfg, quiet=args.quiet)
    paths = write_report(result, args.out)
    if args.json:
        print_json(json_clean({"tables": result["tables"], "config": result["config"],
                               "files": {k: str(v) for k, v in paths.items()}}))
    elif not args.quiet:
        print(f"wrote {paths['report']}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run(build_parser(), argv, _run)
