"""The devices' subcommands of ``blockcopy``: ``import gaipat`` and ``calibrate tip|screen``.

Registered by :func:`register`; each handler imports its implementation only when it runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def cmd_import_gaipat(args: argparse.Namespace) -> int:
    from devices.gaipat import import_gaipat_main

    return import_gaipat_main(args.dataset_dir, args.out, args.participants)


def cmd_calibrate_tip(args: argparse.Namespace) -> int:
    from devices.calibration import calibrate_tip_main

    return calibrate_tip_main(args.recording, args.out)


def cmd_calibrate_screen(args: argparse.Namespace) -> int:
    from devices.calibration import calibrate_screen_main

    return calibrate_screen_main(args.recording, args.out, tip_m=args.tip, corners=args.corners)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    importer = sub.add_parser("import", help="import a public dataset as recordings")
    importer_sub = importer.add_subparsers(dest="dataset", required=True)
    gaipat = importer_sub.add_parser("gaipat", help="the GAIPAT assembly dataset")
    gaipat.add_argument("dataset_dir", type=Path)
    gaipat.add_argument("--out", type=Path, required=True)
    gaipat.add_argument("--participants", nargs="+")
    gaipat.set_defaults(func=cmd_import_gaipat)

    calibrate = sub.add_parser("calibrate", help="tip and screen calibration from a recording")
    calibrate_sub = calibrate.add_subparsers(dest="what", required=True)
    tip = calibrate_sub.add_parser("tip", help="pivot calibration: the tip offset in the body frame")
    tip.add_argument("recording", type=Path)
    tip.add_argument("--out", type=Path, required=True, help="YAML fragment to write")
    tip.set_defaults(func=cmd_calibrate_tip)
    screen = calibrate_sub.add_parser("screen", help="the screen plane from the tip touching its corners")
    screen.add_argument("recording", type=Path)
    screen.add_argument("--out", type=Path, required=True, help="YAML fragment to write")
    screen.add_argument("--tip", type=float, nargs=3, metavar=("X", "Y", "Z"), help="tip offset (m)")
    screen.add_argument("--corners", type=int, choices=[3, 4], default=4)
    screen.set_defaults(func=cmd_calibrate_screen)
