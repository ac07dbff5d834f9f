"""LLM components on a problem of one's own (llmtamp.examples.llm_components), the public API and its docs."""

from __future__ import annotations

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import llmtamp
from llmtamp import FailureCounters, LlmProblem, TokenLedger, llm_components
from llmtamp.errors import ConfigError
from llmtamp.examples import llm_components as example
from llmtamp.examples import planar_tamp
from llmtamp.llm.types import Usage

SRC = str(Path(__file__).resolve().parents[2] / "src")


def test_every_public_name_is_listed_and_resolves():
    assert set(llmtamp.__all__) <= set(dir(llmtamp))
    for name in llmtamp.__all__:
        assert getattr(llmtamp, name) is not None, name
    assert {"llm_components", "LlmProblem", "open_model", "LlmTaskPlanner", "LlmSampler", "IntegratedPlanner",
            "FailureCounters", "TokenLedger", "solve", "PDDLStreamProblem"} <= set(llmtamp.__all__)
    with pytest.raises(AttributeError, match="no_such_name"):
        llmtamp.no_such_name  # noqa: B018


def test_counters_and_ledger_print_what_they_hold():
    counters = FailureCounters()
    assert repr(counters) == "FailureCounters(no failures)"
    counters.pddl_failure("goal")
    counters.sampling_failure("out_of_bounds", 2)
    assert repr(counters) == "FailureCounters(pddl: goal=1; sampling: out_of_bounds=2)"
    ledger = TokenLedger()
    assert repr(ledger) == "TokenLedger(0 calls, 0.00 s LLM time)"
    ledger.add("sim:ideal", "pddl", Usage(900, 0, 120), 1.2, 1.2, False)
    assert repr(ledger) == "TokenLedger(1 call, 1.20 s LLM time, pddl: 900 in / 0 thinking / 120 out)"


@pytest.mark.parametrize("component", ["pddl", "poses", "pddl+poses", "integrated"])
def test_each_component_solves_planar_tamp_on_the_simulated_llm(component):
    solution, parts = example.run(component, "sim:ideal", "blocked", max_time=120)
    assert solution.plan is not None, solution.reason
    assert planar_tamp.check_plan(planar_tamp.make_problem("blocked"), solution.plan) == pytest.approx(solution.cost)
    ledger = parts.model.ledger
    roles = {"pddl": ["pddl"], "poses": ["sampling"], "pddl+poses": ["pddl", "sampling"], "integrated": ["integrated"]}
    for role in roles[component]:
        assert ledger.usage(role).input > 0, role  # the component really talked to the model
    assert ledger.llm_calls >= len(roles[component])
    assert component in repr(parts) and "sim:ideal" in repr(parts)


def test_llm_values_are_checked_locally_and_rejections_counted():
    """A user's check decides: values outside the region are rejected and counted by the reason it gives, and
    the next request tells the model why; the accepted value is what the plan uses."""
    from llmtamp import ScriptedModel, solve

    def answer(role, system, messages):
        return "Candidates:\n(100, 100)\n(6.5, 0.0)"  # the first lies outside every region

    problem = planar_tamp.make_problem("basic")
    own = LlmProblem(problem, {"sample-pose": example.pose_sampler(problem)}, geometry=example.scene_text(problem))
    model = ScriptedModel(answer)
    with llm_components("poses", model, own) as parts:
        solution = solve(problem, max_time=120, **parts.solve_options())
    assert solution.plan is not None, solution.reason
    assert parts.counters.sampling["out_of_bounds"] >= 1
    assert ("place", "a") in {(name, values[0]) for name, values in solution.plan}
    assert any(values[1] == (6.5, 0.0) for name, values in solution.plan if name == "place")
    (chat,) = model.chats
    if len(chat.turns) > 1:
        assert "not wholly inside" in chat.turns[1]["user"]


def test_a_sampler_for_a_stream_the_problem_lacks_is_refused_by_name():
    problem = planar_tamp.make_problem("basic")
    spec = example.pose_sampler(problem)
    with pytest.raises(ConfigError, match="did you mean sample-pose"):
        llm_components("poses", "sim:ideal", LlmProblem(problem, {"sample-pse": spec}))
    with pytest.raises(ConfigError, match="needs LlmProblem.llm_samplers"):
        llm_components("integrated", "sim:ideal", LlmProblem(problem))
    with pytest.raises(ConfigError, match="did you mean pddl"):
        llm_components("pdl", "sim:ideal", LlmProblem(problem))


def _example(*argv: str, env: dict | None = None) -> subprocess.CompletedProcess:
    environ = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", ""), **(env or {})}
    return subprocess.run([sys.executable, "-m", "llmtamp.examples.llm_components", *argv], capture_output=True,
                          text=True, env=environ, timeout=300)


def test_the_example_runs_from_the_command_line_offline():
    proc = _example("--component", "integrated", "--variant", "basic")
    assert proc.returncode == 0, proc.stderr
    assert "integrated on planar_tamp/basic with sim:ideal: solved" in proc.stdout
    assert "replayed by planar_tamp.check_plan" in proc.stdout
    assert "FailureCounters(" in proc.stdout and "TokenLedger(" in proc.stdout
    bad = _example("--model", "gpt-4o")
    assert bad.returncode == 2 and bad.stderr.startswith("error: ") and "did you mean openai:gpt-4o?" in bad.stderr


def test_api_reference_builds_from_the_docstrings(tmp_path):
    """The API page (pdoc, a dev dependency) builds offline and documents every exported name with its docstring."""
    proc = subprocess.run([sys.executable, "-m", "pdoc", "llmtamp", "-o", str(tmp_path)], capture_output=True,
                          text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")})
    assert proc.returncode == 0, proc.stderr
    page = html.unescape(re.sub(r"<[^>]+>", " ", (tmp_path / "llmtamp.html").read_text(encoding="utf-8")))
    text = " ".join(page.replace("`", "").split())
    undocumented = []
    for name in llmtamp.__all__:
        doc = getattr(llmtamp, name).__doc__ if name != "__version__" else None
        first = " ".join((doc or "").replace("`", "").split())[:40]
        if name != "__version__" and (name not in text or (first and first not in text)):
            undocumented.append(name)
    assert not undocumented
