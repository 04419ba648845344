"""The ``mactrack`` command-line tool.

Each subcommand lives in its own module under :mod:`mactrack.commands` and registers itself
through ``register(subparsers)``, which adds its parser and sets ``handler`` to a function
``handler(args) -> int``. Only the module of the command being run is imported (the others
appear in ``--help`` by their summary in :data:`COMMANDS`), so that ``mactrack simulate`` does
not load the serial driver, MuJoCo or CasADi, and ``--help`` loads none of them. Errors a user
can cause (:class:`~mactrack.errors.MactrackError`) are printed as one line on stderr (one line
per error when there are several); the exit status is the error's ``exit_code`` (2 for a bad
configuration or argument). ``python -m mactrack`` is the same tool.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import Any

from mactrack import __version__
from mactrack.errors import MactrackError

#: Command -> (module defining ``register(subparsers)``, one-line summary), in the order
#: ``--help`` lists them.
COMMANDS: dict[str, tuple[str, str]] = {
    "reproduce": (
        "mactrack.commands.reproduce",
        "the paper's two simulations, default and seed-literal controller",
    ),
    "simulate": ("mactrack.commands.simulate", "one closed-loop run of a configuration file"),
    "montecarlo": (
        "mactrack.commands.montecarlo",
        "a Monte Carlo study of randomized runs, on this machine or a Dask cluster",
    ),
    "compare": (
        "mactrack.commands.compare",
        "MAC against Kanayama, pure pursuit and NMPC on the public scenarios or a configuration",
    ),
    "sweep": (
        "mactrack.commands.sweep",
        "sweep epsilon, order, c, the lateral correction, delay and skid, or a grid of any keys",
    ),
    "run": (
        "mactrack.commands.run",
        "track the configured path with a DU ROBO on a serial port",
    ),
    "emulate": ("mactrack.commands.emulate", "serve an emulated DU ROBO on a pseudo-terminal"),
    "physics": (
        "mactrack.commands.physics",
        "track paths on a MuJoCo robot whose skid comes from the contacts",
    ),
    "plot": (
        "mactrack.commands.plot",
        "the figures of a run from its log (CSV, JSON lines or a ROS 2 bag)",
    ),
    "identify": (
        "mactrack.commands.identify",
        "the wheels' lag, the input delay and the yaw shortfall from a run's log",
    ),
    "config": (
        "mactrack.commands.config",
        "every key at its default, or a configuration file checked without a run",
    ),
}


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser: the command named in ``argv`` with all its arguments, every
    other command by its summary (all of them so when ``argv`` names none)."""
    parser = argparse.ArgumentParser(
        prog="mactrack",
        description="MAC path tracking for skidding differential-drive robots.",
    )
    parser.add_argument("--version", action="version", version=f"mactrack {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    wanted = next((arg for arg in argv or () if not arg.startswith("-")), None)
    for name, (module, summary) in COMMANDS.items():
        if name == wanted:
            importlib.import_module(module).register(_Summarised(subparsers, summary))
        else:
            subparsers.add_parser(name, help=summary, add_help=False)
    return parser


class _Summarised:
    """The subparsers as a command's ``register`` sees them: its parser gets the summary of
    :data:`COMMANDS` as the help ``--help`` lists."""

    def __init__(self, subparsers: Any, summary: str) -> None:
        self._subparsers = subparsers
        self._summary = summary

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        parser: argparse.ArgumentParser = self._subparsers.add_parser(
            name, help=self._summary, **kwargs
        )
        return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mactrack`` script; returns the process exit status."""
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except MactrackError as error:
        for line in str(error).splitlines():
            print(f"mactrack {args.command}: error: {line}", file=sys.stderr)
        return error.exit_code
    except OSError as error:
        where = f": {error.filename}" if error.filename else ""
        print(f"mactrack {args.command}: error: {error.strerror or error}{where}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"mactrack {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
