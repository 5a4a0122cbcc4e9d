"""`cdmp` command line. Each subcommand lives in its own ``cmd_*`` module.

A subcommand module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``. Bad input raises `InputError` (or a ValueError from the
library layers) and becomes one line on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from certificates import __version__
from certificates.errors import InputError

SUBCOMMANDS = ("learn", "rollout", "verify", "check", "gate", "report")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's default prints usage + exits 2; keep it one line
        raise InputError("command line", "", message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cdmp", description="Contraction-certified Dynamic Movement Primitives")
    parser.add_argument("--version", action="version", version=f"cdmp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in SUBCOMMANDS:
        mod = importlib.import_module(f"certificates.cmd_{name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    own_process = argv is None  # the `cdmp` script itself, not a call from Python
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser()
        if not argv:  # a bare `cdmp` asks what it can do
            parser.print_help()
            return 0
        args = parser.parse_args(argv)
        args.own_process = own_process
        return int(args._run(args))
    except InputError as err:
        print(f"cdmp: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (`cdmp verify X | head -1`): what was written, stays written
        # (files are written before anything is printed); say nothing, as Unix tools do
        if own_process:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (ValueError, OSError) as err:  # library-level bad input (demo arrays, files)
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        print(f"cdmp: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cdmp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
