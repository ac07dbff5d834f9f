"""`llm.prompts = DIR`: a run's LLM components read their templates from DIR where it has them, ours elsewhere."""

from __future__ import annotations

import json

import pytest
from test_protocol_switches import fd, run

from llmtamp.errors import ConfigError
from llmtamp.llm_planners import templates
from llmtamp.settings import make_settings


def _first_prompts(artifacts, role):
    out = []
    for path in sorted((artifacts / "transcripts").glob("chat_*.json")):
        chat = json.loads(path.read_text())
        if chat["role"] == role:
            out.append((chat["system"], chat["turns"][0]["user"]))
    return out


def test_a_study_reads_its_templates_from_the_prompts_folder(tmp_path):
    folder = tmp_path / "prompts"
    folder.mkdir()
    ours = (templates.PROMPT_DIR / "pddl_problem.txt").read_text()
    (folder / "pddl_problem.txt").write_text("THEIR WORDING\n" + ours)
    try:
        record = run("adaptive-direct-pddl", "packing-3", fd("packing-3"), tmp_path=tmp_path / "a",
                     **{"llm.prompts": str(folder)})
        assert record.outcome == "solved", record.error
        (system, first), *_ = _first_prompts(tmp_path / "a", "pddl")
        assert first.startswith("THEIR WORDING") and "Valid ground action instances" in first
        assert system.startswith((templates.PROMPT_DIR / "pddl_system.txt").read_text()[:40])  # not in DIR: ours
        record = run("adaptive-direct-pddl", "packing-3", fd("packing-3"), tmp_path=tmp_path / "b")
        (_, first), *_ = _first_prompts(tmp_path / "b", "pddl")
        assert "THEIR WORDING" not in first  # the next run wired without the setting has ours again
    finally:
        templates.select(None)


def test_the_prompts_folder_must_exist(tmp_path):
    with pytest.raises(ConfigError, match="llm.prompts"):
        make_settings("paper", {"llm.prompts": str(tmp_path / "missing")})


def test_a_template_with_a_field_the_component_does_not_give_is_a_config_error(tmp_path):
    (tmp_path / "give_up_llmtamp.txt").write_text("Refuse with $reason.")
    templates.select(tmp_path)
    try:
        with pytest.raises(ConfigError, match="give_up_llmtamp"):
            templates.render("give_up_llmtamp")
    finally:
        templates.select(None)
