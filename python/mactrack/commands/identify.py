"""``mactrack identify``: the wheels' lag, the input delay and the yaw shortfall from a log."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from mactrack.errors import ConfigError


def register(subparsers: Any) -> None:
    """Adds the ``identify`` subcommand."""
    parser = subparsers.add_parser(
        "identify",
        description=(
            "Fits the time constant of the wheels' speed loops (first order) and the input "
            "delay to a log of mactrack run (CSV or JSON lines) or a bag of run, simulate or "
            "physics: least squares of the encoders' window means against the first-order "
            "response to the commanded wheel speeds, each delay from 0 to --max-delay tried "
            "(docs/identify.md). With a heading apart from the wheels (a compass, a measured "
            "pose) it also reports the yaw shortfall, the body's turn over the odometry's. "
            "Writes [robot] wheel_time_constant and [controller] delay_steps as a "
            "configuration file that --config takes, and the figure of the fit."
        ),
    )
    parser.add_argument(
        "--log",
        required=True,
        type=Path,
        metavar="LOG",
        help="a run log: FILE.csv, FILE.jsonl or a bag directory",
    )
    parser.add_argument(
        "--out",
        required=True,
        type=Path,
        metavar="FILE",
        help="the configuration to write (TOML)",
    )
    parser.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="a configuration to write with the fitted keys changed (default: the fitted "
        "keys alone, with the default path)",
    )
    parser.add_argument(
        "--max-delay",
        type=_delay,
        default=None,
        metavar="N",
        help="largest input delay tried [samples] (default 5)",
    )
    parser.add_argument(
        "--figure",
        type=Path,
        metavar="PNG",
        help="where to draw the fit (default: OUT with the suffix -identify.png)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``mactrack identify``."""
    from mactrack.identify import DEFAULT_MAX_DELAY, identified_toml, identify

    base = None
    if args.config is not None:
        from mactrack.config import load_config

        base = load_config(args.config)
    if args.out.is_dir():
        raise ConfigError(f"--out {str(args.out)!r}: is a directory; expected a file name (TOML)")
    max_delay = DEFAULT_MAX_DELAY if args.max_delay is None else args.max_delay
    result = identify(args.log, max_delay)
    for line in result.lines():
        print(line, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(identified_toml(result, base), encoding="utf-8")
    print(f"wrote {args.out}")
    from mactrack.plots_identify import save_identify_figure  # matplotlib: only when it draws

    figure = args.figure or args.out.with_name(args.out.stem + "-identify.png")
    print(f"wrote {save_identify_figure(result, figure)}")
    return 0


def _delay(text: str) -> int:
    """An argparse type: a delay of 0 to 50 samples."""
    if not (text.isdigit() and int(text) <= 50):
        raise argparse.ArgumentTypeError(f"got {text!r}; expected an integer from 0 to 50")
    return int(text)
