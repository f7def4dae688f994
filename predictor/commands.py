"""The predictor's subcommands of ``blockcopy``: ``stats``, ``train``, ``evaluate`` and ``report``.

Registered by :func:`register`; each handler imports its implementation only when it runs (the
command line starts fast) and calls it with named arguments, so the type checker sees the call.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_feature_arguments(parser: argparse.ArgumentParser) -> None:
    """The feature and worker options of ``train`` and ``evaluate``."""
    parser.add_argument(
        "--sigma-mm", type=float, help="VAP sigma (default: the task's: 60 mm block copy, 32 mm GAIPAT)"
    )
    parser.add_argument(
        "--gap-fill", choices=["zero", "hold", "interpolate"], help="tracking gaps (default: the task's)"
    )
    parser.add_argument("--window-s", type=float, default=4.0, help="attention window (s; the paper's: 4)")
    parser.add_argument(
        "--jobs", type=int, default=-1, help="worker processes (default -1: one per core; -2: all but one)"
    )


def feature_options(args: argparse.Namespace) -> dict[str, Any]:
    return {
        "sigma_mm": args.sigma_mm,
        "gap_fill": args.gap_fill,
        "window_s": args.window_s,
        "n_jobs": args.jobs,
    }


def cmd_stats(args: argparse.Namespace) -> int:
    from predictor.stats import stats_main

    return stats_main(args.recordings, args.json_out, args.plots, args.include_practice)


def cmd_train(args: argparse.Namespace) -> int:
    from predictor.cli import train_main
    from predictor.progress import reporting

    with reporting("train"):
        return train_main(
            args.recordings, args.out, joint_priors_s=args.joint_priors_s, **feature_options(args)
        )


def cmd_evaluate(args: argparse.Namespace) -> int:
    from predictor.cli import evaluate_main
    from predictor.progress import reporting

    with reporting("evaluate"):
        return evaluate_main(
            args.recordings,
            args.out,
            args.protocol,
            args.model,
            max_prior_s=args.max_prior_s,
            compare_gaps=args.compare_gaps,
            nested=args.nested,
            adapt=args.adapt,
            joint_priors_s=args.joint_priors_s,
            **feature_options(args),
        )


def add_joint_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--joint-priors-s",
        type=float,
        nargs="+",
        default=[0.0],
        metavar="T",
        help="train the joint model on the windows at these t_priors (s; default 0: at the action only)",
    )


def cmd_report(args: argparse.Namespace) -> int:
    from predictor.report import report_main

    return report_main(args.recording, args.out)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    stats = sub.add_parser("stats", help="behaviour statistics of recordings")
    stats.add_argument("recordings", type=Path, nargs="+", help="MCAP files or directories")
    stats.add_argument("--json", type=Path, dest="json_out")
    stats.add_argument("--plots", type=Path)
    stats.add_argument("--include-practice", action="store_true")
    stats.set_defaults(func=cmd_stats)

    train = sub.add_parser("train", help="train the intent models on recordings")
    train.add_argument("recordings", type=Path, nargs="+")
    train.add_argument("--out", type=Path, required=True, help="model directory")
    add_feature_arguments(train)
    add_joint_arguments(train)
    train.set_defaults(func=cmd_train)

    evaluate = sub.add_parser("evaluate", help="evaluate the intent models on recordings")
    evaluate.add_argument("recordings", type=Path, nargs="+")
    evaluate.add_argument("--out", type=Path, required=True)
    evaluate.add_argument("--protocol", choices=["kfold5", "participant", "both"], default="both")
    evaluate.add_argument("--model", type=Path, help="score this saved model (no cross-validation)")
    add_feature_arguments(evaluate)
    add_joint_arguments(evaluate)
    evaluate.add_argument("--max-prior-s", type=float, default=4.0, help="t_prior sweep up to (s)")
    evaluate.add_argument(
        "--no-gap-comparison",
        dest="compare_gaps",
        action="store_false",
        help="skip comparing the gap-filling choices",
    )
    evaluate.add_argument(
        "--nested",
        action="store_true",
        help="also choose each model's sigma and gap reading inside each training fold (report 'nested')",
    )
    evaluate.add_argument(
        "--adapt",
        action="store_true",
        help="also the adaptation mode: each held-out participant's first trial added to the training, "
        "scored on their later trials against the model without it (report 'adaptation')",
    )
    evaluate.set_defaults(func=cmd_evaluate)

    report = sub.add_parser("report", help="a session report of the live predictions in a recording")
    report.add_argument("recording", type=Path)
    report.add_argument("--out", type=Path, required=True)
    report.set_defaults(func=cmd_report)
