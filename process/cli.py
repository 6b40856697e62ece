"""The `polishplan` command line (design.md, "Contracts other tools read")."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["main"]

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="polishplan",
        description="Offline programming for the 5-DOF hybrid optical polishing robot.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="plan, simulate and export a polishing job")
    run.add_argument("job", nargs="?", help="job file (TOML); default: the aluminium plate")
    run.add_argument("--out", default="out", help="output folder (default: ./out)")
    run.add_argument("--preview", action="store_true", help="open the live meshcat viewer")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `polishplan` console script; returns the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    print(f"polishplan {args.command}: not implemented yet", file=sys.stderr)
    return EXIT_CHECK_FAILED


if __name__ == "__main__":
    sys.exit(main())
