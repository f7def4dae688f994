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


def cmd_run(args: argparse.Namespace) -> int:
    from runtime.launcher import Launcher

    config = load_config(args.config, args.set or [])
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


def lazy(module: str, function: str) -> Callable[[argparse.Namespace], int]:
    """A subcommand whose implementation is imported only when it runs (keeps start-up fast)."""

    def call(args: argparse.Namespace) -> int:
        return int(getattr(importlib.import_module(module), function)(args))

    return call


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
