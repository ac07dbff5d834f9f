"""One rule for the text users hand to llmtamp (PDDL, plans, TOML specs, scripted answers, CSVs): a UTF-8 byte
order mark at its start, which Windows editors write, is not part of it. Python's `utf-8-sig` codec (used where a
file is read as a stream, the CSV loader) applies the same rule."""

from __future__ import annotations

BOM = "\ufeff"


def without_bom(text: str) -> str:
    """`text` less one leading byte order mark; one anywhere else stays, for the reader to refuse by name."""
    return text[1:] if text.startswith(BOM) else text
