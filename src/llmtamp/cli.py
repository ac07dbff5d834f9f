"""The `llmtamp` command line: one subcommand module per area under llmtamp.commands."""

from __future__ import annotations

import argparse
import importlib
import logging
import sqlite3
import sys

from llmtamp.errors import LlmTampError

# Each module defines register(subparsers); handlers import their heavy dependencies lazily.
COMMAND_MODULES = (
    "llmtamp.commands.pddl",
    "llmtamp.commands.solve",
    "llmtamp.commands.llm",
    "llmtamp.commands.experiments",
    "llmtamp.commands.analysis",
    "llmtamp.commands.sim",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="llmtamp",
        description="Task and motion planning with PDDLStream, where LLMs can replace planner components.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # an area not built yet must not break the others
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser




def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    try:
        return int(args.handler(args) or 0)
    except LlmTampError as exc:
        return _fail(str(exc))
    except OSError as exc:  # a path that cannot be made, read or written: name it, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        return _fail(f"{where}{exc.strerror or exc}")
    except UnicodeError as exc:
        return _fail(f"not UTF-8 text: {exc}")
    except sqlite3.Error as exc:
        return _fail(f"database error: {exc}")
    except KeyboardInterrupt:
        return 130


def _fail(message: str) -> int:
    """One line on stderr and exit code 2: every error a user can act on ends a command this way."""
    print("error: " + " ".join(message.split()), file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
