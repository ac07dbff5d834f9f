"""Errors a user can fix fail the sweep before any run, with one line naming the key; fixed error rows rerun
with --retry-errors."""

from __future__ import annotations

import json
import sqlite3

import pytest

from llmtamp.cli import main
from llmtamp.errors import ConfigError
from llmtamp.experiments.spec import load_spec, parse_spec

LLM_GRID = '[[grid]]\nplanners = ["adaptive-direct-pddl"]\ndomains = ["{domain}"]\nmodels = ["{model}"]\nseeds = 1\n'


def _sweep(tmp_path, capsys, text, *extra):
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    db = tmp_path / "r.sqlite"
    code = main(["sweep", str(spec), "--db", str(db), "--no-progress", *extra])
    return code, capsys.readouterr().err, db


@pytest.mark.parametrize("model, named", [
    ("gemini:gemini-2.5-flash", "GEMINI_API_KEY"),
    ("openai:gpt-5-mini", "OPENAI_API_KEY"),
    ("scripted:missing.json", "missing.json"),
    ("local:/nowhere/model.gguf", "model.gguf"),
])
def test_models_that_cannot_be_opened_fail_before_any_run(tmp_path, capsys, monkeypatch, model, named):
    for name in ("GEMINI_API_KEY", "GOOGLE_API_KEY", "OPENAI_API_KEY", "OPENAI_BASE_URL", "GEMINI_BASE_URL"):
        monkeypatch.delenv(name, raising=False)
    code, err, db = _sweep(tmp_path, capsys, LLM_GRID.format(domain="blocked", model=model))
    assert code == 2 and named in err and "grid[0].models" in err and err.count("\n") == 1
    assert not db.exists()  # nothing ran, nothing was written


def test_unknown_providers_and_impossible_domains_fail_validation(tmp_path, capsys):
    with pytest.raises(ConfigError, match="unknown provider in 'anthropic:claude'"):
        parse_spec({"grid": [{"planners": ["adaptive-direct-pddl"], "domains": ["blocked"], "seeds": 1,
                              "models": ["anthropic:claude"]}]})
    code, err, db = _sweep(tmp_path, capsys, '[[grid]]\nplanners = ["adaptive"]\ndomains = ["packing-99"]\nseeds = 1\n')
    assert code == 2 and "'packing-99' cannot be built" in err and not db.exists()


@pytest.mark.parametrize("doc, named", [
    ({"seeds": 10**30}, "seeds"),
    ({"seeds": [2**40]}, "seeds"),
    ({"seeds": [-1]}, "seeds"),
    ({"memory_limit_mb": 10**30}, "memory_limit_mb"),
    ({"time_limit_s": 1e300}, "time_limit_s"),
])
def test_huge_and_negative_numbers_are_refused(doc, named):
    with pytest.raises(ConfigError, match=named):
        parse_spec({"grid": [{"planners": ["adaptive"], "domains": ["blocked"], "seeds": 1, **doc}]})


def test_non_utf8_spec_and_script_files_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "s.toml").write_bytes(b'name = "\xff\xfe"\n')
    assert main(["sweep", str(tmp_path / "s.toml"), "--db", str(tmp_path / "r.sqlite")]) == 2
    err = capsys.readouterr().err
    assert "not a UTF-8" in err and err.count("\n") == 1
    (tmp_path / "bad.json").write_bytes(b'["\xff"]')
    assert main(["llm", "ask", "--model", f"scripted:{tmp_path / 'bad.json'}", "hi"]) == 2
    err = capsys.readouterr().err
    assert "bad.json" in err and "not a UTF-8" in err and err.count("\n") == 1


def test_scripted_paths_are_relative_to_the_spec_file(tmp_path, monkeypatch):
    (tmp_path / "specs").mkdir()
    (tmp_path / "specs" / "a.json").write_text(json.dumps(["x"]))
    (tmp_path / "specs" / "s.toml").write_text(LLM_GRID.format(domain="blocked", model="scripted:a.json"))
    monkeypatch.chdir(tmp_path)
    (run,) = load_spec("specs/s.toml").runs()
    assert run.model == f"scripted:{tmp_path / 'specs' / 'a.json'}"


def test_retry_errors_reruns_the_error_rows(tmp_path, capsys):
    text = 'run_fn = "llmtamp.experiments.trivial:failing"\n[[grid]]\nplanners = ["adaptive"]\ndomains = ["blocked"]\nseeds = 2\n'
    code, err, db = _sweep(tmp_path, capsys, text)
    fixed = ["--run-fn", "llmtamp.experiments.trivial:trivial"]
    assert _sweep(tmp_path, capsys, text, *fixed)[1].count("0 run now, 2 resumed") == 1  # resume keeps them
    code, err, db = _sweep(tmp_path, capsys, text, *fixed, "--retry-errors")
    assert code == 0 and "2 run now" in err
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT outcome, COUNT(*) FROM runs GROUP BY outcome").fetchall() == [("solved", 2)]
