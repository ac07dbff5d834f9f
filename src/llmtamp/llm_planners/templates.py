"""Prompt templates: text files under `prompts/` with `$name` fields (string.Template), filled strictly.

Templates live in files so the wording can be read and reviewed apart from the code; a missing field is a
ConfigError naming the template, never a half-filled prompt.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from string import Template

from llmtamp.errors import ConfigError

PROMPT_DIR = Path(__file__).resolve().parent / "prompts"


@cache
def _template(name: str) -> Template:
    path = PROMPT_DIR / f"{name}.txt"
    try:
        return Template(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"prompt template {path} cannot be read: {exc.strerror}") from None


def render(name: str, **fields: object) -> str:
    """The template `prompts/<name>.txt` with every `$field` replaced."""
    try:
        return _template(name).substitute({k: str(v) for k, v in fields.items()})
    except (KeyError, ValueError) as exc:
        raise ConfigError(f"prompt template {name!r}: missing or bad field {exc}") from None
