"""Bad input is refused before any run starts: one `error:` line, exit 2, a "did you mean" where a name is close."""

from __future__ import annotations

import logging

import pytest

from llmtamp.cli import main
from llmtamp.errors import ConfigError

KEYS = ("OPENAI_API_KEY", "OPENAI_BASE_URL", "GEMINI_API_KEY", "GOOGLE_API_KEY", "GEMINI_BASE_URL")


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def no_keys(monkeypatch):
    for name in KEYS:
        monkeypatch.delenv(name, raising=False)


def _refused(capsys, *argv: str) -> str:
    code, out, err = _run(capsys, *argv)
    assert code == 2 and out == "" and err.startswith("error: ") and err.count("\n") == 1, (code, out, err)
    return err


def test_a_model_without_provider_is_refused_with_the_provider_it_means(capsys, tmp_path):
    err = _refused(capsys, "solve", "packing-3", "--planner", "adaptive-direct-pddl", "--model", "gpt-4o",
                   "--out", str(tmp_path / "o"))
    assert "did you mean openai:gpt-4o?" in err and "sim" in err  # the provider list names the simulator too
    assert not (tmp_path / "o").exists()  # nothing ran, nothing was written


def test_a_mistyped_provider_gets_a_did_you_mean(capsys):
    err = _refused(capsys, "solve", "blocked", "--planner", "adaptive-direct-pddl", "--model", "gemni:gemini-2.5-flash")
    assert "did you mean gemini?" in err


@pytest.mark.parametrize("model, variable", [("openai:gpt-4o", "OPENAI_API_KEY"), ("gemini:gemini-2.5-flash", "GEMINI_API_KEY")])
def test_a_missing_api_key_is_bad_input_not_a_run_error(capsys, no_keys, model, variable):
    err = _refused(capsys, "solve", "blocked", "--planner", "adaptive-direct-pddl", "--model", model, "--json")
    assert variable in err and "needs an API key" in err
    err = _refused(capsys, "llm", "ask", "--model", model, "hi")
    assert variable in err


def test_a_base_url_stands_in_for_the_key(no_keys, monkeypatch):
    from llmtamp.llm.models import check_model

    with pytest.raises(ConfigError, match="OPENAI_API_KEY"):
        check_model("openai:gpt-4o")
    assert check_model(" openai:gpt-4o ", base_url="http://127.0.0.1:1/v1") == "openai:gpt-4o"
    monkeypatch.setenv("OPENAI_BASE_URL", "http://127.0.0.1:1/v1")
    assert check_model("openai:gpt-4o") == "openai:gpt-4o"


@pytest.mark.parametrize("model, named", [("sim:p_invalid=2", "p_invalid"), ("sim:p_typo=0.1", "p_typo"),
                                          ("local:/nowhere/m.gguf", "m.gguf"), ("scripted:/nowhere/a.json", "a.json")])
def test_models_that_cannot_be_opened_are_refused_before_the_run(capsys, model, named):
    err = _refused(capsys, "solve", "blocked", "--planner", "adaptive-direct-pddl", "--model", model)
    assert named in err


@pytest.mark.parametrize("argv, hint", [
    (["--planner", "adaptve"], "did you mean adaptive?"),
    (["--planner", "adaptive-direct-pdl"], "did you mean adaptive-direct-pddl"),
    (["--set", "engine.serch_sample_ratio=2"], "did you mean engine.search_sample_ratio?"),
    (["--set", "max_round=3"], "did you mean max_rounds?"),
])
def test_unknown_names_get_a_did_you_mean(capsys, argv, hint):
    err = _refused(capsys, "solve", "blocked", *argv)
    assert hint in err
    assert "llmtamp.settings" not in err and len(err) < 400  # the close names, not a list of 40 keys


def test_unknown_and_unbuildable_domains_are_refused(capsys):
    assert "did you mean packing-3?" in _refused(capsys, "solve", "packin-3")
    err = _refused(capsys, "solve", "packing-99", "--time-limit", "5")
    assert "'packing-99' cannot be built" in err


def test_an_unknown_setting_names_where_the_list_is():
    from llmtamp.settings import make_settings

    with pytest.raises(ConfigError) as exc:
        make_settings("llmtamp", {"engine.nothing_like_it": 1})
    assert "llmtamp solve --help" in str(exc.value) and "did you mean" not in str(exc.value)


def test_a_stream_map_key_no_stream_declares_is_a_warning_with_a_did_you_mean(caplog):
    from llmtamp import solve
    from llmtamp.examples import pick_place_1d

    problem = pick_place_1d.make_problem()
    problem.stream_map["sample-regoin"] = problem.stream_map["sample-region"]
    with caplog.at_level(logging.WARNING, logger="llmtamp"):
        solution = solve(problem, max_time=60)
    assert solution.plan is not None  # still ignored, as PDDLStream ignores it
    (warning,) = [r for r in caplog.records if "stream_map" in r.getMessage()]
    assert warning.levelno == logging.WARNING and "sample-regoin (did you mean sample-region?)" in warning.getMessage()


def test_llm_ask_help_documents_its_exit_codes(capsys):
    with pytest.raises(SystemExit):
        main(["llm", "ask", "--help"])
    assert "3 provider error" in " ".join(capsys.readouterr().out.split())


def test_a_study_resumed_under_another_set_up_names_the_option_study_has(tmp_path, capsys):
    grid = '[[grid]]\nplanners = ["adaptive"]\ndomains = ["blocked"]\nseeds = 1\n'
    spec = tmp_path / "s.toml"
    spec.write_text('run_fn = "llmtamp.experiments.trivial:trivial"\n' + grid)
    assert main(["study", str(spec), "--out", str(tmp_path / "study"), "--no-progress"]) == 0
    capsys.readouterr()
    spec.write_text('run_fn = "llmtamp.experiments.trivial:trivial"\ntime_limit_s = 7\n' + grid)
    err = _refused(capsys, "study", str(spec), "--out", str(tmp_path / "study"), "--no-progress")
    assert "study: another --out" in err


@pytest.mark.parametrize("key, guess", [("engine.reachive", "engine.reachieve"), ("engin.reachieve", "engine.reachieve"),
                                        ("reachive", "reachieve"), ("engine.nothing_like_it", None)])
def test_a_mistyped_setting_is_matched_within_its_section(key, guess):
    from llmtamp.settings import make_settings

    # the shared `engine.` prefix is no likeness: 'engine.nothing_like_it' once suggested engine.give_up
    with pytest.raises(ConfigError) as exc:
        make_settings("llmtamp", {key: 1})
    assert (f"did you mean {guess}?" in str(exc.value)) if guess else ("did you mean" not in str(exc.value))
