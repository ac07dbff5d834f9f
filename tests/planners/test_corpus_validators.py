"""The corpus end to end: every plan `plan` returns is accepted by our validator and by an independent one (PyVAL,
from PyPI), and Fast Downward grounds the files llmtamp writes to the same task as the original files."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from llmtamp.pddl import write_domain, write_problem
from llmtamp.pddl.files import load_domain, load_problem
from llmtamp.pddl.validate import validate_plan
from llmtamp.planners import FastDownwardPlanner
from llmtamp.planners.fast_downward import fd_task
from llmtamp.planners.translator import TranslatorWorker

CORPUS = Path(__file__).parents[1] / "pddl" / "corpus"
ENTRIES = json.loads((CORPUS / "index.json").read_text())["problems"]


def _load(entry: dict):
    domain = load_domain(CORPUS / entry["domain"])
    return domain, load_problem(CORPUS / entry["problem"], domain)


@pytest.fixture(scope="module")
def planner():
    fd = FastDownwardPlanner(cost_scale=None)  # exact costs, as `llmtamp plan` plans
    yield fd
    fd.close()


@pytest.fixture(scope="module")
def translator():
    worker = TranslatorWorker(4096)
    yield worker
    worker.close()


# ---- independent validation -------------------------------------------------------------------------------------


def _section(text: str, head: str) -> tuple[int, int] | None:
    """Start and end (exclusive) of the `(head ...)` section of a PDDL text."""
    start = text.lower().find(head)
    if start < 0:
        return None
    depth = 0
    for end in range(start, len(text)):
        depth += {"(": 1, ")": -1}.get(text[end], 0)
        if depth == 0:
            return start, end + 1
    raise ValueError(f"unbalanced {head}")


def _single_parents(types_section: str) -> str:
    """`(:types a - object a - b ...)` without the `a - object` entry, which a second parent implies anyway."""
    tokens = re.sub(r";[^\n]*", " ", types_section)[len("(:types"):-1].split()
    groups, names = [], []
    for i, tok in enumerate(tokens):
        if tok == "-" or (i > 0 and tokens[i - 1] == "-"):
            if tok != "-":
                groups.append((names, tok))
                names = []
            continue
        names.append(tok)
    groups.append((names, "object"))
    other = {n.lower() for names, parent in groups if parent.lower() != "object" for n in names}
    kept = [([n for n in names if parent.lower() != "object" or n.lower() not in other], parent)
            for names, parent in groups]
    return "(:types " + " ".join(f"{' '.join(names)} - {parent}" for names, parent in kept if names) + ")"


def _for_pyval(text: str) -> str:
    """The file as PyVAL (unified-planning's reader) can read it, by rewrites that keep its meaning: a space before
    every `?` (Fast Downward's tokenizer does the same), `(either ...)` in a predicate declaration widened to
    object (predicate argument types constrain nothing), repeated parameter names in a predicate declaration made
    distinct, and a type with two parents declared only with the one that is not object."""
    text = text.replace("?", " ?")
    text = re.sub(r"\(\s*either[^()]*\)", "object", text, flags=re.IGNORECASE)
    types = _section(text, "(:types")
    if types is not None:
        text = text[: types[0]] + _single_parents(text[types[0] : types[1]]) + text[types[1] :]
    where = _section(text, "(:predicates")
    if where is None:
        return text
    start, end = where[0], where[1] - 1

    def distinct(match: re.Match) -> str:
        seen: dict[str, int] = {}
        out = []
        for tok in match.group(1).split():
            if tok.startswith("?"):
                seen[tok] = seen.get(tok, 0) + 1
                tok = tok if seen[tok] == 1 else f"{tok}-{seen[tok]}"
            out.append(tok)
        return "(" + " ".join(out) + ")"

    block = re.sub(r"\(([^()]*)\)", distinct, text[start + 1 : end])
    return text[: start + 1] + block + text[end:]


@pytest.mark.parametrize("entry", ENTRIES, ids=lambda e: e["problem"])
def test_plans_are_valid_for_our_validator_and_pyval(planner, entry, tmp_path):
    domain, problem = _load(entry)
    result = planner.solve(domain, problem, time_limit=60)
    if not entry["solvable"]:
        assert result.outcome == "unsolvable", result.message
        return
    assert result.outcome == "solved", result.message
    ours = validate_plan(domain, problem, result.plan)
    assert ours.valid, ours.message
    assert ours.cost == pytest.approx(result.cost)
    if domain.axioms:
        return  # PyVAL does not read derived predicates (see corpus/README.md)
    from pyval import PDDLValidator

    files = []
    for name in (entry["domain"], entry["problem"]):
        path = tmp_path / name
        path.write_text(_for_pyval((CORPUS / name).read_text()))
        files.append(str(path))
    plan_file = tmp_path / "plan"
    plan_file.write_text("".join(f"({' '.join((name,) + args)})\n" for name, args in result.plan))
    theirs = PDDLValidator().validate(*files, str(plan_file))
    assert theirs.is_valid, theirs.report()
    if problem.metric is not None:
        assert _unified_planning_cost(*files, plan_file.read_text()) == pytest.approx(result.cost)


def _unified_planning_cost(domain_file: str, problem_file: str, plan_text: str) -> float:
    """The plan's cost by unified-planning, the reader PyVAL uses: it turns (:metric minimize (total-cost)) into
    per-action cost expressions, which PyVAL does not report."""
    from unified_planning.io import PDDLReader

    reader = PDDLReader()
    task = reader.parse_problem(domain_file, problem_file)
    (metric,) = task.quality_metrics
    total = 0.0
    for step in reader.parse_plan_string(task, plan_text).actions:
        expr = metric.costs[step.action].substitute(dict(zip(step.action.parameters, step.actual_parameters)))
        value = task.initial_value(expr) if expr.is_fluent_exp() else expr
        total += float(value.constant_value())
    return total


# ---- Fast Downward grounds the written task like the original ---------------------------------------------------


def _ground_task_size(translator, domain_path: Path, problem_path: Path, sas: Path) -> dict[str, int]:
    status, message = translator.translate(domain_path, problem_path, sas, 60)
    assert status in ("ok", "unsolvable"), message  # unsolvable: the translator proved it, and wrote its SAS task
    lines = sas.read_text().split("\n")
    ranges = [int(lines[i + 3]) for i, line in enumerate(lines) if line == "begin_variable"]
    return {
        "operators": lines.count("begin_operator"),
        "axiom_rules": lines.count("begin_rule"),
        "variables": len(ranges),
        "facts": sum(ranges),
        "mutex_groups": lines.count("begin_mutex_group"),
    }


@pytest.mark.parametrize("entry", ENTRIES, ids=lambda e: e["problem"])
def test_fast_downward_grounds_the_written_files_like_the_originals(translator, entry, tmp_path):
    domain, problem = _load(entry)
    fd_domain, fd_problem, _ = fd_task(domain, problem)
    (tmp_path / "domain.pddl").write_text(write_domain(fd_domain))
    (tmp_path / "problem.pddl").write_text(write_problem(fd_problem))
    written = _ground_task_size(translator, tmp_path / "domain.pddl", tmp_path / "problem.pddl", tmp_path / "w.sas")
    original_domain, original_problem = CORPUS / entry["domain"], CORPUS / entry["problem"]
    refused = entry.get("fd_refuses_original")
    if refused:  # FD refuses the original: compare with it less what FD refuses (costs do not change grounding)
        status, message = translator.translate(original_domain, original_problem, tmp_path / "o.sas", 60)
        assert status == "error" and refused in message.lower(), message
        fixed = []
        for path in (original_domain, original_problem):
            text = path.read_text()
            text = text.replace(":numeric-fluents", "") if refused == ":numeric-fluents" else re.sub(r"\d+\.\d+", "1", text)
            fixed.append(tmp_path / f"original-{path.name}")
            fixed[-1].write_text(text)
        original_domain, original_problem = fixed
    original = _ground_task_size(translator, original_domain, original_problem, tmp_path / "o.sas")
    assert written == original
    assert written["operators"] > 0 or not entry["solvable"]
