"""The `llmtamp` command line: one subcommand module per area under llmtamp.commands.

Output read by a program that stops early (`llmtamp planners | head -1`) ends the command quietly, the way
Unix tools end on SIGPIPE: no message, exit code 141 (128 + SIGPIPE), which `set -o pipefail` still sees.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import select
import sys

from llmtamp.errors import LlmTampError

# Each module defines register(subparsers) for the commands listed here, in this order (`llmtamp --help`);
# handlers import their heavy dependencies lazily. A call names one command, so only its module is loaded:
# importing every module (llmtamp.settings for `solve`, for one) cost `llmtamp plan` ~27 ms.
COMMANDS = {
    "llmtamp.commands.pddl": ("plan", "validate"),
    "llmtamp.commands.solve": ("solve", "show", "planners"),
    "llmtamp.commands.llm": ("llm",),
    "llmtamp.commands.experiments": ("sweep", "status", "export", "study"),
    "llmtamp.commands.analysis": ("report", "compare"),
    "llmtamp.commands.sim": ("sim-server", "estimate"),
    "llmtamp.commands.studies": ("import-reference", "compare-studies"),
}


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The whole command tree, or only the named command's module when argv names a known command."""
    parser = argparse.ArgumentParser(
        prog="llmtamp",
        description="Task and motion planning with PDDLStream, where LLMs can replace planner components.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages to stderr")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _modules_for(argv):
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # an area not built yet must not break the others
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser


def _modules_for(argv: list[str] | None) -> tuple[str, ...]:
    """The module of argv's command when only -v/--verbose precede it; every module otherwise (no command, an
    unknown one, a top-level -h), so the top-level help and the invalid-choice error list every command."""
    words = list(argv or ())
    while words and words[0] in ("-v", "--verbose"):
        words.pop(0)
    for name, commands in COMMANDS.items():
        if words and words[0] in commands:
            return (name,)
    return tuple(COMMANDS)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    try:
        code = int(args.handler(args) or 0)
        sys.stdout.flush()  # here, not at exit: a closed pipe is then one more BrokenPipeError below
        return code
    except BrokenPipeError:
        if not _stdout_closed():
            raise
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the flush at exit has nowhere to fail
        return SIGPIPE_EXIT
    except LlmTampError as exc:
        return _fail(str(exc))
    except OSError as exc:  # a path that cannot be made, read or written: name it, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        if isinstance(exc, FileExistsError) and exc.filename and not os.path.isdir(exc.filename):
            return _fail(f"{where}not a folder")  # mkdir of a folder (--out) where a file is: "File exists" misleads
        return _fail(f"{where}{exc.strerror or exc}")
    except UnicodeError as exc:
        return _fail(f"not UTF-8 text: {exc}")
    except KeyboardInterrupt:
        return 130
    except Exception as exc:
        sqlite3 = sys.modules.get("sqlite3")  # not imported here: only a command that loaded it can raise its errors
        if sqlite3 is not None and isinstance(exc, sqlite3.Error):
            return _fail(f"database error: {exc}")
        raise


SIGPIPE_EXIT = 141


def _stdout_closed() -> bool:
    """Whether stdout is a pipe whose reader has gone (a BrokenPipeError can also come from a socket)."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _fd, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll() (Windows) or no real stdout: take the error as it is
        return False


def _fail(message: str) -> int:
    """One line on stderr and exit code 2: every error a user can act on ends a command this way (keys redacted)."""
    from llmtamp.llm.secrets import redact

    print("error: " + " ".join(redact(message).split()), file=sys.stderr)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
