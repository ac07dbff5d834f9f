"""`llmtamp llm ask`: JSON output, record/replay through the CLI, exit codes 2 and 3."""

from __future__ import annotations

import json

import pytest

from llmtamp import cli


def _ask(capsys, *argv):
    code = cli.main(["llm", "ask", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_json_output_from_a_scripted_model(tmp_path, capsys):
    script = tmp_path / "s.json"
    script.write_text(json.dumps([{"text": "four", "thoughts": "2+2"}]))
    code, out, _ = _ask(capsys, "--model", f"scripted:{script}", "--mode", "thinking", "--system", "Be terse.", "--json", "2+2?")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"text", "thoughts", "usage", "latency_s", "model"}
    assert (data["text"], data["thoughts"], data["model"]) == ("four", "2+2", f"scripted:{script}")
    assert set(data["usage"]) == {"input", "thinking", "output"}


def test_record_then_replay_through_the_cli(fake_provider, keys, tmp_path, capsys):
    cache = str(tmp_path / "cli.sqlite")
    common = ["--model", "gemini:gemini-2.5-flash", "--base-url", fake_provider.url, "--seed", "1", "--json"]
    code, recorded, _ = _ask(capsys, *common, "--cache", cache, "--cache-mode", "record", "what now?")
    assert code == 0 and json.loads(recorded)["text"] == "echo: what now?"
    fake_provider.close()
    code, replayed, _ = _ask(capsys, *common, "--cache", cache, "--cache-mode", "replay", "what now?")
    assert code == 0 and replayed == recorded
    code, _, err = _ask(capsys, *common, "--cache", cache, "--cache-mode", "replay", "a new question")
    assert code == 3 and err.startswith("provider error: cache_miss") and err.count("\n") == 1


def test_provider_error_exits_3_with_one_line(fake_provider, keys, capsys):
    fake_provider.then({"kind": "status", "code": 401})
    code, out, err = _ask(capsys, "--model", "openai:gpt-5-mini", "--base-url", fake_provider.url + "/v1", "hi")
    assert code == 3 and out == "" and err.startswith("provider error: auth:") and err.count("\n") == 1


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["hi"],
        ["--model", "local", "--mode", "deep", "hi"],
        ["--model", "local", "--cache-mode", "sometimes", "hi"],
        ["--model", "nope:model", "hi"],
        ["--model", "local", "--cache-mode", "replay", "hi"],
        ["--model", "local", "--max-output-tokens", "0", "hi"],
        ["--model", "local", "--timeout", "5", "hi"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    try:
        code = cli.main(["llm", "ask", *argv])
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    assert code == 2


@pytest.mark.parametrize("provider", ["openai:gpt-5-mini", "gemini:gemini-2.5-flash"])
@pytest.mark.parametrize("option, value, named", [
    ("--timeout", "0", "timeout"), ("--timeout", "-1", "timeout"), ("--timeout", "nan", "timeout"),
    ("--timeout", "inf", "timeout"),  # inf crashed the transport's watchdog thread with a traceback
    ("--base-url", "not a url", "base URL"), ("--base-url", "ftp://host/v1", "base URL"),
])
def test_bad_timeouts_and_endpoints_are_config_errors_not_retried_calls(capsys, provider, option, value, named):
    argv = ["--base-url", "http://127.0.0.1:9/v1", option, value] if option == "--timeout" else [option, value]
    code, out, err = _ask(capsys, "--model", provider, *argv, "hi")
    assert code == 2 and out == "" and err.startswith("error: ") and named in err, err
    assert "Traceback" not in err and "attempt" not in err


def test_ask_never_prints_a_key_the_server_reflects(fake_provider, keys, capsys):
    fake_provider.then({"kind": "ok", "text": f"your key is {keys['openai']}", "thoughts": f"it was {keys['openai']}"})
    code, out, err = _ask(capsys, "--model", "openai:llama", "--base-url", fake_provider.url + "/v1", "--json", "hi")
    assert code == 0 and keys["openai"] not in out + err
    assert json.loads(out)["text"] == "your key is [redacted]"


def test_solve_cache_flags(tmp_path, capsys):
    import sqlite3

    script = tmp_path / "s.json"
    script.write_text(json.dumps(["--Plan--:\n(move nowhere)"] * 8))
    base = ["solve", "blocked", "--planner", "adaptive-direct-pddl", "--model", f"scripted:{script}", "--time-limit", "20"]
    assert cli.main([*base, "--cache-mode", "replay"]) == 2
    assert "needs a cache file" in capsys.readouterr().err
    cache = tmp_path / "c.sqlite"
    cli.main([*base, "--cache", str(cache)])  # --cache alone: auto, so the answers are recorded
    with sqlite3.connect(cache) as conn:
        assert conn.execute("SELECT COUNT(*) FROM responses").fetchone()[0] > 0
