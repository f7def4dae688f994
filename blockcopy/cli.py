"""The ``blockcopy`` command: parses arguments and hands over to the code that does the work.

The composition's own subcommands (``run``, ``config check``, ``join``, ``simulate``, ``replay``)
are here; each package registers its own (``devices.commands``, ``predictor.commands``,
``recorder.commands``). Every handler imports its implementation only when it runs."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from devices import commands as devices_commands
from predictor import commands as predictor_commands
from recorder import commands as recorder_commands
from runtime.config import load_config
from runtime.schema import ConfigError

EXIT_CONFIG = 2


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


def cmd_join(args: argparse.Namespace) -> int:
    from runtime.role import ROLE_MODULES, run

    if args.role not in ROLE_MODULES:
        print(
            f"blockcopy: unknown role {args.role!r}; roles: {', '.join(sorted(ROLE_MODULES))}",
            file=sys.stderr,
        )
        return EXIT_CONFIG
    return run(args.role, args.session_json)


def cmd_control(args: argparse.Namespace) -> int:
    from blockcopy.control import control_main

    text = " ".join(args.text)
    if args.action == "annotate" and not text.strip():
        print("blockcopy control: annotate needs the text to record", file=sys.stderr)
        return EXIT_CONFIG
    return control_main(args.session, args.action, text, args.timeout)


def cmd_assist_compare(args: argparse.Namespace) -> int:
    from blockcopy.assistance import compare_main

    policies = tuple(args.policies.split(","))
    wrong = [p for p in policies if p not in ("off", "obey", "rebel", "random")]
    if wrong or "off" not in policies:
        print(
            f"assist-compare: --policies {args.policies!r}: from off, obey, rebel, random, with off",
            file=sys.stderr,
        )
        return 2
    return compare_main(
        args.participants, args.trials, args.seed, args.out, args.config, args.workers, policies
    )


def cmd_simulate(args: argparse.Namespace) -> int:
    from blockcopy.simulate.command import simulate_main

    return simulate_main(
        participants=args.participants,
        trials=args.trials,
        seed=args.seed,
        out=args.out,
        config=args.config,
        practice=args.practice,
        workers=args.workers,
        assist=args.assist,
    )


def cmd_replay(args: argparse.Namespace) -> int:
    from blockcopy.replay import replay_main

    return replay_main(
        args.file, args.speed, args.session_id, args.connect, out_dir=args.out, screenshot=args.screenshot
    )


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

    ctl = sub.add_parser(
        "control",
        help="pause, resume or redo a running session's trial, abort it, annotate it",
        description="The experimenter's controls (docs/foxglove.md), each recorded on launcher/events.",
    )
    ctl.add_argument("session", help="the session's session.json, its directory, or its id")
    ctl.add_argument("action", choices=["pause", "resume", "redo", "abort", "annotate", "status"])
    ctl.add_argument("text", nargs="*", help="the annotation, or why (recorded with the request)")
    ctl.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the launcher's answer")
    ctl.set_defaults(func=cmd_control)

    sim = sub.add_parser("simulate", help="a whole simulated study in one process, as fast as it goes")
    sim.add_argument("--participants", type=int, default=16)
    sim.add_argument("--trials", type=int, default=3)
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--out", type=Path, required=True)
    sim.add_argument("--config", type=Path, help="session config for screen, game and device settings")
    sim.add_argument("--practice", action="store_true", help="also simulate a practice trial each")
    sim.add_argument("--workers", type=int, help="processes (default: one per core)")
    sim.add_argument(
        "--assist",
        choices=("off", "obey", "rebel", "random"),
        help="every trial under this assistance policy (the predictor runs in each session)",
    )
    sim.set_defaults(func=cmd_simulate)

    cmp = sub.add_parser(
        "assist-compare", help="the same simulated study under each assistance policy, compared (paired)"
    )
    cmp.add_argument("--participants", type=int, default=16)
    cmp.add_argument("--trials", type=int, default=3)
    cmp.add_argument("--seed", type=int, default=0)
    cmp.add_argument("--out", type=Path, required=True)
    cmp.add_argument("--config", type=Path, help="session config (its robot.assist settings are used)")
    cmp.add_argument("--workers", type=int, help="processes (default: one per core)")
    cmp.add_argument("--policies", default="off,obey,rebel,random", help="comma-separated, off included")
    cmp.set_defaults(func=cmd_assist_compare)

    replay = sub.add_parser("replay", help="republish a recorded trial onto zenoh")
    replay.add_argument("file", type=Path)
    replay.add_argument("--speed", type=float, default=1.0)
    replay.add_argument("--out", type=Path, help="record the replay under this directory")
    replay.add_argument("--session-id", help="the replay session's id (default: generated)")
    replay.add_argument("--connect", nargs="+", help="more zenoh endpoints to connect to")
    replay.add_argument("--screenshot", type=Path, help="write a PNG of the game's last frame here")
    replay.set_defaults(func=cmd_replay)

    devices_commands.register(sub)
    predictor_commands.register(sub)
    recorder_commands.register(sub)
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
