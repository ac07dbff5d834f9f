"""The command tree loads only the module of the command being run, and cli.COMMANDS stays true to the modules."""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
from pathlib import Path

from llmtamp.cli import COMMANDS, build_parser

SRC = str(Path(__file__).resolve().parents[2] / "src")


def test_every_module_registers_exactly_the_commands_listed_for_it():
    for name, commands in COMMANDS.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(name).register(sub)
        assert tuple(sub.choices) == commands, name


def test_the_whole_tree_lists_every_command_in_order():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert tuple(sub.choices) == tuple(c for commands in COMMANDS.values() for c in commands)


def _loaded_after(argv: list[str]) -> set[str]:
    code = f"import sys; from llmtamp.cli import build_parser; build_parser({argv!r}); print(*sorted(sys.modules))"
    env = dict(os.environ, PYTHONPATH=SRC)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    return set(out.split())


def test_plan_loads_neither_the_other_commands_nor_the_settings():
    loaded = _loaded_after(["-v", "plan", "d.pddl", "p.pddl"])
    assert "llmtamp.commands.pddl" in loaded
    assert not loaded & {"llmtamp.commands.solve", "llmtamp.settings", "llmtamp.commands.experiments", "sqlite3"}


def test_a_top_level_help_or_unknown_command_loads_every_command():
    for argv in (["--help", "plan"], ["-vh"], ["bogus"], []):
        assert {name for name in COMMANDS} <= _loaded_after(argv), argv
