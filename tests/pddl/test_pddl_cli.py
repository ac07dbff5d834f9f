"""The `llmtamp plan` / `llmtamp validate` contracts: JSON shapes, exit codes 0/1/2, one-line located errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from llmtamp.cli import main

CORPUS = Path(__file__).parent / "corpus"
BLOCKS = str(CORPUS / "blocks_axioms_domain.pddl")
P3 = str(CORPUS / "blocks_axioms_p3.pddl")


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_json_then_validate_it(capsys, tmp_path):
    code, out, _ = _run(capsys, "plan", BLOCKS, P3, "--json", "--time-limit", "inf")
    result = json.loads(out)
    assert code == 0 and set(result) >= {"outcome", "plan", "cost", "time_s"}
    assert result["outcome"] == "solved" and result["cost"] == len(result["plan"]) == 6
    assert all(step.startswith("(") and step.endswith(")") for step in result["plan"])
    plan_file = tmp_path / "sas_plan"
    plan_file.write_text("\n".join(result["plan"]) + "\n; cost = 6 (unit cost)\n")
    code, out, _ = _run(capsys, "validate", BLOCKS, P3, str(plan_file), "--json")
    assert code == 0
    assert json.loads(out) == {"valid": True, "cost": 6.0, "failed_step": None, "reason": "ok", "unsatisfied": []}


def test_plan_text_output_is_itself_a_plan_file(capsys, tmp_path):
    code, out, _ = _run(capsys, "plan", BLOCKS, P3, "--time-limit", "30")
    assert code == 0 and out.splitlines()[-1].startswith("; outcome = solved, cost = 6")
    (tmp_path / "plan").write_text(out)
    code, out, _ = _run(capsys, "validate", BLOCKS, P3, str(tmp_path / "plan"))
    assert code == 0 and out.strip() == "plan is valid (cost 6)"


def test_invalid_plan_exits_1_with_step_and_literals(capsys, tmp_path):
    (tmp_path / "plan").write_text("; dropped the first step\n(putdown c)\n(pickup b)\n")
    code, out, _ = _run(capsys, "validate", BLOCKS, P3, str(tmp_path / "plan"), "--json")
    assert code == 1
    assert json.loads(out) == {"valid": False, "cost": None, "failed_step": 0, "reason": "precondition",
                               "unsatisfied": ["(holding c)"]}


def test_unsolvable_and_timeout_exit_1(capsys):
    domain = str(CORPUS / "briefcase_adl_domain.pddl")
    code, out, _ = _run(capsys, "plan", domain, str(CORPUS / "briefcase_adl_unsolvable.pddl"), "--json")
    assert code == 1 and json.loads(out) == {**json.loads(out), "outcome": "unsolvable", "plan": [], "cost": None}
    code, out, _ = _run(capsys, "plan", BLOCKS, str(CORPUS / "blocks_axioms_p6.pddl"), "--json",
                        "--time-limit", "0.001")
    assert code == 1 and json.loads(out)["outcome"] == "timeout"


def test_broken_search_string_exits_2_with_fds_message(capsys):
    code, out, err = _run(capsys, "plan", BLOCKS, P3, "--json", "--search", "astar(no_such_heuristic())")
    assert code == 2 and json.loads(out)["outcome"] == "error"
    assert len(err.strip().splitlines()) == 1 and "no_such_heuristic" in err


@pytest.mark.parametrize("search", ["", "  "])
def test_an_empty_search_string_is_refused_not_replaced_by_the_default(capsys, search):
    """`plan --search ''` once ran the default search (`args.search or DEFAULT_SEARCH`) and said nothing."""
    code, out, err = _run(capsys, "plan", BLOCKS, P3, "--json", "--search", search)
    assert code == 2 and out == "" and err.startswith("error: --search is empty") and err.count("\n") == 1


@pytest.mark.parametrize(
    "edit,where",
    [(("(on c a)", "(on c z)"), ":4:46: unknown object 'z'"), (("(:init", "(:init (on a"), ":1:1: unclosed '(' (missing ')'); judging by the indentation, the '(' at 4:3")],
)
def test_bad_problem_exits_2_with_a_located_one_line_error(capsys, tmp_path, edit, where):
    bad = tmp_path / "bad.pddl"
    bad.write_text(Path(P3).read_text().replace(*edit))
    for argv in (["plan", BLOCKS, str(bad), "--json"], ["validate", BLOCKS, str(bad), P3, "--json"]):
        code, out, err = _run(capsys, *argv)
        assert code == 2 and out == ""
        assert err.startswith(f"error: {bad}{where}") and err.count("\n") == 1


def test_no_traceback_from_a_fresh_process(tmp_path):
    """Bad input of every kind, through the real entry point: exit 2 and one line, never a traceback."""
    garbage = tmp_path / "garbage.pddl"
    garbage.write_bytes(b"(define (domain \xff\xfe))")
    deep = tmp_path / "deep.pddl"
    deep.write_text("(define (domain d) " + "(" * 5000 + ")" * 5000 + ")")
    plan = tmp_path / "plan"
    plan.write_text("(pickup a))\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    for argv in (["plan", str(garbage), P3], ["plan", str(deep), P3, "--json"], ["plan", BLOCKS, "/no/such/file"],
                 ["validate", BLOCKS, P3, str(plan)], ["validate", BLOCKS, BLOCKS, str(plan)],
                 ["plan", BLOCKS, P3, "--time-limit", "-1"]):
        proc = subprocess.run([sys.executable, "-m", "llmtamp.cli", *argv], capture_output=True, text=True, env=env,
                              timeout=120)
        assert proc.returncode == 2, (argv, proc.stderr)
        assert proc.stdout == "" and proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
        assert "Traceback" not in proc.stderr


def test_plan_reports_the_object_versus_box_task_unsolvable(capsys):
    """The writer once dropped `- object` before `other - box`, making `thing` a box: plan returned (pack thing thing)."""
    code, out, _ = _run(capsys, "plan", str(CORPUS / "packing_mixed_types_domain.pddl"),
                        str(CORPUS / "packing_mixed_types_unsolvable.pddl"), "--json")
    assert code == 1 and json.loads(out)["outcome"] == "unsolvable"
