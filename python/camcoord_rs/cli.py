"""The ``camcoord`` command."""

from __future__ import annotations

import argparse
import sys

from .sim.world import PaperScenario


def _experiment(args) -> int:
    from .experiment import run_sweep

    base = PaperScenario(objects=args.objects[0], steps=args.steps, seed=args.seed, time_limit=args.time_limit)
    result = run_sweep(args.objects, base, args.out, backend=args.backend, show_progress=not args.quiet)
    from pathlib import Path

    print(f"wrote {Path(args.out) / 'metrics.json'}")
    counts = result["objects"] if isinstance(result["objects"], list) else [result["objects"]]
    for n in counts:
        series = result["max_lambda_max"] if len(counts) == 1 else result["max_lambda_max"][str(n)]
        err = result["max_error"] if len(counts) == 1 else result["max_error"][str(n)]
        print(f"  {n:>3} objects: final max λ_max(P) = {series[-1]:.4g}, final max error = {err[-1]:.4g}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="camcoord", description="Coordinated pan/tilt camera planning.")
    sub = parser.add_subparsers(dest="command", required=True)
    d = PaperScenario()
    ex = sub.add_parser("experiment", help="run the paper's experiment (SPEC §8) and write metrics.json",
                        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ex.add_argument("--objects", type=int, nargs="+", default=[5, 10, 15, 20], help="object counts, one run each")
    ex.add_argument("--steps", type=int, default=d.steps, help="simulated steps")
    ex.add_argument("--seed", type=int, default=d.seed, help="random seed (camera placement and objects)")
    ex.add_argument("--time-limit", type=float, default=d.time_limit, help="solver time limit per cycle (s)")
    ex.add_argument("--backend", choices=("rust", "numpy"), default="rust", help="preprocessing backend")
    ex.add_argument("--out", default=".", help="output folder")
    ex.add_argument("--quiet", action="store_true", help="no progress bar")
    ex.set_defaults(func=_experiment)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        parser.exit(2, f"camcoord: error: {exc}\n")


if __name__ == "__main__":
    sys.exit(main())
