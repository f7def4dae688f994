"""The recorder's subcommand of ``blockcopy``: ``recover``, which turns a crashed recording into a
valid MCAP file. Registered by :func:`register`; the implementation is imported when it runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: The status for a file the command cannot use (as ``stats``, ``evaluate``, ``replay`` give).
EXIT_BAD_INPUT = 2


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


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    recover = sub.add_parser("recover", help="turn a crashed recording into a valid MCAP file")
    recover.add_argument("files", type=Path, nargs="+")
    recover.add_argument("--out", type=Path, help="output file (one input only)")
    recover.add_argument("--force", action="store_true", help="replace an existing output file")
    recover.set_defaults(func=cmd_recover)
