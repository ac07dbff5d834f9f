"""Opaque object names for PDDL and INTEGRATED prompts (`protocol.object_names = opaque`).

The reference's prompts named every object as PDDLStream does, `v<k>` (`v8`, `v16`), so the model could not
tell a block from a table by its name. Under `opaque` a run's planner keeps one alias per object (`b1` -> `v23`,
numbered in the order objects first appear, stable for the whole run) and
translates at the text boundary: the task and feedback it sends are rewritten name by name, and the answer it
reads is rewritten back before it is checked, so the engine never sees an alias. Every object but the '#' ones
gets an alias, the object table's own `v<k>` values too (the table names values it computes later `v<k>` as
well, so aliases and table names could not otherwise be told apart).
"""

from __future__ import annotations

import re
from collections.abc import Iterable

_PARENS = re.compile(r"\(([^()]*)\)")


class Aliases:
    """Scene name <-> opaque alias, grown as new objects appear."""

    def __init__(self) -> None:
        self.forward: dict[str, str] = {}
        self.back: dict[str, str] = {}
        self._next = 0
        self._patterns: dict[str, re.Pattern[str] | None] = {}  # "forward"/"back" -> its names, compiled once

    def add(self, names: Iterable[str]) -> None:
        for n in sorted(names):
            if n.startswith("#") or n in self.forward:
                continue
            alias = f"v{self._next}"
            self._next += 1
            self.forward[n], self.back[alias] = alias, n
            self._patterns.clear()

    @staticmethod
    def _compile(keys: Iterable[str]) -> re.Pattern[str] | None:
        keys = sorted(keys, key=len, reverse=True)
        if not keys:
            return None
        return re.compile(r"(?<![\w#?-])(" + "|".join(re.escape(k) for k in keys) + r")(?![\w-])", re.IGNORECASE)

    def _rewrite(self, text: str, direction: str) -> str:
        mapping = self.forward if direction == "forward" else self.back
        if direction not in self._patterns:
            self._patterns[direction] = self._compile(mapping)
        pattern = self._patterns[direction]
        if pattern is None:
            return text
        return pattern.sub(lambda m: mapping.get(m.group(1).lower(), m.group(1)), text)

    def shown(self, text: str) -> str:
        """`text` (task data: facts, actions, value descriptions) with every scene name replaced by its alias."""
        return self._rewrite(text, "forward")

    def shown_in_parens(self, text: str) -> str:
        """`text` (a prompt with English around its literals) with the names inside parentheses replaced."""
        return _PARENS.sub(lambda m: "(" + self.shown(m.group(1)) + ")", text)

    def read(self, text: str) -> str:
        """An answer with every alias replaced by the scene name it stands for."""
        return self._rewrite(text, "back")
