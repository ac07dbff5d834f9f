"""Prompt templates: text files with `$name` fields (string.Template), filled strictly.

Templates live in files so the wording can be read, reviewed and replaced apart from the code. The package
ships our set (`prompts/`); a run's `llm.prompts = DIR` points its LLM components at another folder (a study
can use the reference's wording without code): a template DIR holds replaces ours, one it lacks is ours. The
run's folder is selected when its LLM components are wired (`select`, llm_planners/factory.py) and holds for
the run's thread of control (a context variable) until the next run's wiring selects its own. A missing field
is a ConfigError naming the template, never a half-filled prompt.
"""

from __future__ import annotations

from contextvars import ContextVar
from functools import cache
from pathlib import Path
from string import Template

from llmtamp.errors import ConfigError

PROMPT_DIR = Path(__file__).resolve().parent / "prompts"
_SELECTED: ContextVar[Path | None] = ContextVar("llmtamp_prompt_dir", default=None)


def select(directory: str | Path | None) -> None:
    """Use the templates of `directory` (None: ours) for the LLM components of the run being wired."""
    _SELECTED.set(Path(directory) if directory else None)


def path_of(name: str) -> Path:
    """The file of template `name`: the selected folder's when it has one, else the package's."""
    chosen = _SELECTED.get()
    if chosen is not None and (chosen / f"{name}.txt").is_file():
        return chosen / f"{name}.txt"
    return PROMPT_DIR / f"{name}.txt"


@cache
def _read(path: Path, mtime_ns: int) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"prompt template {path} cannot be read: {exc.strerror}") from None


def text(name: str) -> str:
    """The raw text of template `name` (see path_of)."""
    path = path_of(name)
    try:
        mtime = path.stat().st_mtime_ns
    except OSError as exc:
        raise ConfigError(f"prompt template {path} cannot be read: {exc.strerror}") from None
    return _read(path, mtime)


def render(name: str, **fields: object) -> str:
    """Template `name` with every `$field` replaced."""
    try:
        return Template(text(name)).substitute({k: str(v) for k, v in fields.items()})
    except (KeyError, ValueError) as exc:
        raise ConfigError(f"prompt template {name!r}: missing or bad field {exc}") from None
