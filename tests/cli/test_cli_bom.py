"""A UTF-8 byte order mark (what Windows editors write first) starts no file's text: PDDL, plan, TOML, JSON.

Before llmtamp.text.without_bom, the PDDL reader said "invalid character in token '\\ufeff'", the plan reader
"expected (action arg ...)" at 1:1 without naming the mark, tomllib "invalid statement" and json "Unexpected UTF-8 BOM".
"""

from __future__ import annotations

import json
from pathlib import Path

from llmtamp.cli import main
from llmtamp.experiments.spec import load_spec

CORPUS = Path(__file__).resolve().parents[1] / "pddl" / "corpus"
BOM = "\ufeff"


def _with_bom(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(BOM + text, encoding="utf-8")
    assert path.read_bytes().startswith(b"\xef\xbb\xbf")
    return str(path)


def test_pddl_and_plan_files_with_a_byte_order_mark_read_as_without_it(tmp_path, capsys):
    domain = _with_bom(tmp_path, "d.pddl", (CORPUS / "blocks_axioms_domain.pddl").read_text())
    problem = _with_bom(tmp_path, "p.pddl", (CORPUS / "blocks_axioms_p3.pddl").read_text())
    assert main(["plan", domain, problem, "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)["plan"]
    plan = _with_bom(tmp_path, "sas_plan", "\n".join(steps) + "\n")
    assert main(["validate", domain, problem, plan, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["valid"] is True


def test_a_byte_order_mark_inside_a_plan_is_named_where_it_is(tmp_path, capsys):
    domain, problem = str(CORPUS / "blocks_axioms_domain.pddl"), str(CORPUS / "blocks_axioms_p3.pddl")
    plan = tmp_path / "sas_plan"
    plan.write_text("(pickup b)\n" + BOM + "(stack b a)\n", encoding="utf-8")
    assert main(["validate", domain, problem, str(plan)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {plan}:2:1: invalid character in token '\\ufeff'\n"


def test_a_sweep_spec_with_a_byte_order_mark_loads(tmp_path):
    spec = _with_bom(tmp_path, "s.toml", 'name = "bom"\ntime_limit_s = 5\n[[grid]]\nplanners = ["adaptive"]\n'
                                        'domains = ["blocked"]\nseeds = 1\n')
    assert load_spec(spec).name == "bom"


def test_scripted_answers_with_a_byte_order_mark_load(tmp_path, capsys):
    answers = _with_bom(tmp_path, "a.json", json.dumps(["hello"]))
    assert main(["llm", "ask", "--model", f"scripted:{answers}", "--json", "hi"]) == 0
    assert json.loads(capsys.readouterr().out)["text"] == "hello"
