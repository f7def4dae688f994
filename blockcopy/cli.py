"""The ``blockcopy`` command: parses arguments and hands over to the code that does the work."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Callable
from pathlib import Path

from runtime.config import load_config
from runtime.schema import ConfigError

EXIT_CONFIG = 2
#: A file a tool cannot use (the status stats, evaluate, replay and report give too).
EXIT_BAD_INPUT = 2


def cmd_run(args: argparse.Namespace) -> int:
    from runtime.launcher import Launcher

    config = load_config(args.config, args.set or [])
    if config.roles.predictor is not None and config.roles.predictor.model == "auto":
        from blockcopy.auto import resolve_auto_model

        config = resolve_auto_model(config)
    launcher = Launcher(config, out_dir=args.out, view=None if not args.no_view else False)
    result = launcher.run()
    for failure in result.failures:
        print(f"blockcopy: {failure}", file=sys.stderr)
    print(f"session {launcher.session_id}: {result.completed_trials}/{len(config.session.trials)} trials")
    print(f"recordings in {result.session_dir}")
    for path in result.recordings:
        print(f"  {path}")
    return result.exit_code


def cmd_config_check(args: argparse.Namespace) -> int:
    config = load_config(args.file, args.set or [])
    print(
        f"{args.file}: ok ({len(config.session.trials)} trials, roles: {', '.join(config.roles.enabled())})"
    )
    return 0


def lazy(module: str, function: str, *names: str, **renamed: str) -> Callable[[argparse.Namespace], int]:
    """A subcommand whose implementation is imported only when it runs (keeps start-up fast).

    ``names``: the function's keyword arguments that have the parsed arguments' names; ``renamed``
    maps the others (keyword argument = parsed argument's name).
    """
    arg_names = {**{n: n for n in names}, **renamed}

    def call(args: argparse.Namespace) -> int:
        implementation = getattr(importlib.import_module(module), function)
        return int(implementation(**{kw: getattr(args, name) for kw, name in arg_names.items()}))

    return call


def cmd_join(args: argparse.Namespace) -> int:
    from runtime.role import ROLE_MODULES, run

    if args.role not in ROLE_MODULES:
        print(
            f"blockcopy: unknown role {args.role!r}; roles: {', '.join(sorted(ROLE_MODULES))}",
            file=sys.stderr,
        )
        return EXIT_CONFIG
    return run(args.role, args.session_json)


def cmd_recover(args: argparse.Namespace) -> int:
    from recorder.recover import RecoveryError, recover

    plan = recover_plan(args.files, args.out)
    if isinstance(plan, str):
        print(f"blockcopy: recover: {plan}", file=sys.stderr)
        return EXIT_BAD_INPUT
    status = 0
    for path, out in plan:
        try:
            result = recover(path, out, force=args.force)
        except RecoveryError as err:
            print(f"blockcopy: recover: {err}", file=sys.stderr)
            status = EXIT_BAD_INPUT
            continue
        except OSError as err:  # a missing input, an output directory that is not there
            print(f"blockcopy: recover: {err.filename or path}: {err.strerror}", file=sys.stderr)
            status = EXIT_BAD_INPUT
            continue
        state = "was complete" if result.complete else "was unfinished"
        print(f"{path} ({state}): {result.messages} messages → {out}")
    return status


def recover_plan(files: list[Path], out: Path | None) -> list[tuple[Path, Path]] | str:
    """(input, output) per file, or why they cannot be: ``--out`` names one output for one input,
    and no output may be an input or another file's output."""
    if out is not None and len(files) > 1:
        return f"--out names one output file, for one input; got {len(files)} inputs"
    plan = [(path, out or path.with_name(path.stem + ".recovered.mcap")) for path in files]
    inputs = {path.resolve(): path for path in files}
    seen: dict[Path, Path] = {}
    for path, output in plan:
        key = output.resolve()
        if key in inputs:
            return f"{path} would be recovered into {output}, which is an input"
        if key in seen:
            return f"{seen[key]} and {path} would both be recovered into {output}"
        seen[key] = path
    return plan


def add_feature_arguments(parser: argparse.ArgumentParser) -> dict[str, str]:
    """The feature and worker options of ``train`` and ``evaluate``; returns their :func:`lazy`
    mapping (keyword argument = parsed argument's name)."""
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
    return {"sigma_mm": "sigma_mm", "gap_fill": "gap_fill", "window_s": "window_s", "n_jobs": "jobs"}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="blockcopy", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a study session from a YAML config")
    run.add_argument("config", type=Path)
    run.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key")
    run.add_argument("--out", type=Path, help="put every recording under this directory")
    run.add_argument("--no-view", action="store_true", help="no live status table")
    run.set_defaults(func=cmd_run)

    config = sub.add_parser("config", help="config tools")
    config_sub = config.add_subparsers(dest="config_command", required=True)
    check = config_sub.add_parser("check", help="validate a config file and exit")
    check.add_argument("file", type=Path)
    check.add_argument("--set", action="append", metavar="KEY=VALUE")
    check.set_defaults(func=cmd_config_check)

    join = sub.add_parser("join", help="run one role of a session started on another PC")
    join.add_argument("role")
    join.add_argument("session_json", type=Path, help="the session.json the launcher wrote")
    join.set_defaults(func=cmd_join)

    recover = sub.add_parser("recover", help="turn a crashed recording into a valid MCAP file")
    recover.add_argument("files", type=Path, nargs="+")
    recover.add_argument("--out", type=Path, help="output file (one input only)")
    recover.add_argument("--force", action="store_true", help="replace an existing output file")
    recover.set_defaults(func=cmd_recover)

    sim = sub.add_parser("simulate", help="a whole simulated study in one process, as fast as it goes")
    sim.add_argument("--participants", type=int, default=16)
    sim.add_argument("--trials", type=int, default=3)
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--out", type=Path, required=True)
    sim.add_argument("--config", type=Path, help="session config for screen, game and device settings")
    sim.add_argument("--practice", action="store_true", help="also simulate a practice trial each")
    sim.add_argument("--workers", type=int, help="processes (default: one per core)")
    sim.set_defaults(
        func=lazy(
            "blockcopy.simulate.command",
            "simulate_main",
            "participants",
            "trials",
            "seed",
            "out",
            "config",
            "practice",
            "workers",
        )
    )

    stats = sub.add_parser("stats", help="behaviour statistics of recordings")
    stats.add_argument("recordings", type=Path, nargs="+", help="MCAP files or directories")
    stats.add_argument("--json", type=Path, dest="json_out")
    stats.add_argument("--plots", type=Path)
    stats.add_argument("--include-practice", action="store_true")
    stats.set_defaults(
        func=lazy("predictor.stats", "stats_main", "recordings", "json_out", "plots", "include_practice")
    )

    train = sub.add_parser("train", help="train the intent models on recordings")
    train.add_argument("recordings", type=Path, nargs="+")
    train.add_argument("--out", type=Path, required=True, help="model directory")
    train_features = add_feature_arguments(train)
    train.set_defaults(func=lazy("predictor.cli", "train_main", "recordings", "out", **train_features))

    evaluate = sub.add_parser("evaluate", help="evaluate the intent models on recordings")
    evaluate.add_argument("recordings", type=Path, nargs="+")
    evaluate.add_argument("--out", type=Path, required=True)
    evaluate.add_argument("--protocol", choices=["kfold5", "participant", "both"], default="both")
    evaluate.add_argument("--model", type=Path, help="score this saved model (no cross-validation)")
    evaluate_features = add_feature_arguments(evaluate)
    evaluate.add_argument("--max-prior-s", type=float, default=4.0, help="t_prior sweep up to (s)")
    evaluate.add_argument(
        "--no-gap-comparison",
        dest="compare_gaps",
        action="store_false",
        help="skip comparing the gap-filling choices",
    )
    evaluate.set_defaults(
        func=lazy(
            "predictor.cli",
            "evaluate_main",
            "recordings",
            "out",
            "protocol",
            "model",
            "max_prior_s",
            "compare_gaps",
            **evaluate_features,
        )
    )

    importer = sub.add_parser("import", help="import a public dataset as recordings")
    importer_sub = importer.add_subparsers(dest="dataset", required=True)
    gaipat = importer_sub.add_parser("gaipat", help="the GAIPAT assembly dataset")
    gaipat.add_argument("dataset_dir", type=Path)
    gaipat.add_argument("--out", type=Path, required=True)
    gaipat.add_argument("--participants", nargs="+")
    gaipat.set_defaults(
        func=lazy("devices.gaipat", "import_gaipat_main", "out", "participants", dataset="dataset_dir")
    )

    replay = sub.add_parser("replay", help="republish a recorded trial onto zenoh")
    replay.add_argument("file", type=Path)
    replay.add_argument("--speed", type=float, default=1.0)
    replay.add_argument("--out", type=Path, help="record the replay under this directory")
    replay.add_argument("--session-id", help="the replay session's id (default: generated)")
    replay.add_argument("--connect", nargs="+", help="more zenoh endpoints to connect to")
    replay.add_argument("--screenshot", type=Path, help="write a PNG of the game's last frame here")
    replay.set_defaults(
        func=lazy(
            "blockcopy.replay",
            "replay_main",
            "file",
            "speed",
            "session_id",
            "connect",
            "screenshot",
            out_dir="out",
        )
    )

    calibrate = sub.add_parser("calibrate", help="tip and screen calibration from a recording")
    calibrate_sub = calibrate.add_subparsers(dest="what", required=True)
    tip = calibrate_sub.add_parser("tip", help="pivot calibration: the tip offset in the body frame")
    tip.add_argument("recording", type=Path)
    tip.add_argument("--out", type=Path, required=True, help="YAML fragment to write")
    tip.set_defaults(func=lazy("devices.calibration", "calibrate_tip_main", "recording", "out"))
    screen = calibrate_sub.add_parser("screen", help="the screen plane from the tip touching its corners")
    screen.add_argument("recording", type=Path)
    screen.add_argument("--out", type=Path, required=True, help="YAML fragment to write")
    screen.add_argument("--tip", type=float, nargs=3, metavar=("X", "Y", "Z"), help="tip offset (m)")
    screen.add_argument("--corners", type=int, choices=[3, 4], default=4)
    screen.set_defaults(
        func=lazy("devices.calibration", "calibrate_screen_main", "recording", "out", "corners", tip_m="tip")
    )

    report = sub.add_parser("report", help="a session report of the live predictions in a recording")
    report.add_argument("recording", type=Path)
    report.add_argument("--out", type=Path, required=True)
    report.set_defaults(func=lazy("predictor.report", "report_main", "recording", "out"))
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(message)s"
    )
    try:
        return int(args.func(args))
    except ConfigError as err:
        print(f"blockcopy: config error: {err}", file=sys.stderr)
        return EXIT_CONFIG


if __name__ == "__main__":
    sys.exit(main())
