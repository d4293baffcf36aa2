"""``pf-experiment``: the thesis's synthetic particle-filter experiment (§6.2) as a report.

Registered as ``hmtt-eval pf-experiment``; ``main(argv)`` runs it on its own.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hmtt.cli._common import (UsageError, add_common, check_out_dir, int_at_least, make_parser,
                              print_json, run)

DESCRIPTION = """Reproduce the thesis's synthetic particle-filter experiment (§6.2): on the
pf-crossing scene, one run per seed with and without the weight normalisation (Table 6.1),
with and without the regularisation and speed feedback (Table 6.2, Fig. 6.2), and the
sample survival rate and survival diagnostic (Table 6.3). Writes OUT/pf_report.html (the
tables beside the thesis's own numbers), OUT/results.json and the PNG figures.

--config FILE holds PFConfig keys (TOML) set on top of the experiment's base filter
(histogram_parts = 3, sigma_position = 2.0, sigma_size = 0.5, alpha_appearance = 0.02,
exit_outside = false, N = 100); keys it does not set keep those values. Its n_samples
applies unless --samples is given. Its seed is not used: each run's seed is the one from
--seeds (scene and filter alike), by design. results.json reports the base filter that ran.

example:
  hmtt-eval pf-experiment --out reports/pf --seeds 0 1 2 3 4 5"""


def _add_arguments(p) -> None:
    from hmtt.pf.experiment import CONDITIONS

    p.add_argument("--out", required=True, type=Path, help="output folder (created)")
    p.add_argument("--seeds", type=int_at_least(0), nargs="+", default=[0, 1, 2, 3, 4, 5],
                   help="scene and filter seeds, distinct, one run each; each replaces the "
                        "base config's seed (default: 0 1 2 3 4 5)")
    p.add_argument("--frames", type=int_at_least(2), default=300,
                   help="T, frames per run, >= 2 (default 300)")
    p.add_argument("--samples", type=int_at_least(2), default=None,
                   help="N, samples, >= 2 (default: the --config file's n_samples, else 100)")
    from hmtt.datasets.synth import SCENARIOS

    p.add_argument("--scenario", default="pf-crossing", choices=sorted(SCENARIOS),
                   help="synthetic scenario (default pf-crossing)")
    p.add_argument("--conditions", nargs="+", choices=sorted(CONDITIONS),
                   default=["full", "no-normalisation", "no-regularisation"],
                   help="conditions to run (default: all three)")
    p.add_argument("--config", type=Path, default=None,
                   help="TOML file of PFConfig keys set on top of the experiment's base (see "
                        "above; default: the experiment's base)")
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
    from hmtt.errors import ConfigError
    from hmtt.pf.experiment import ExperimentConfig, load_experiment_base, run_experiment
    from hmtt.reports.pf_report import json_clean, write_report

    for name, values in (("--seeds", args.seeds), ("--conditions", args.conditions)):
        if len(set(values)) != len(values):
            raise UsageError(f"{name} must be distinct. Got {' '.join(map(str, values))}.")
    check_out_dir(args.out)  # before the (long) experiment runs
    kwargs = {}
    if args.config is not None:
        kwargs["base"] = load_experiment_base(args.config)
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
