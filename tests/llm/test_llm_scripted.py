"""Scripted answers, open_model specs, accounting and transcripts."""

from __future__ import annotations

import json

import pytest

from llmtamp.errors import ConfigError, ProviderError
from llmtamp.llm import ChatModel, ScriptedModel, TokenLedger, Usage, open_model, parse_spec, price_for
from llmtamp.records import COUNTER_FIELDS, RunRecord


def test_per_role_lists_default_and_exhaustion():
    model = ScriptedModel({"pddl": ["p1", "p2"], "default": ["d1"]})
    pddl, sampling = model.start_chat("s", role="pddl"), model.start_chat("s", role="sampling")
    assert [pddl.send("a").text, sampling.send("b").text, pddl.send("c").text] == ["p1", "d1", "p2"]
    with pytest.raises(ProviderError) as err:
        sampling.send("d")
    assert err.value.kind == "script_exhausted"


def test_callable_sees_role_system_and_messages():
    seen = []

    def responder(role, system, messages):
        seen.append((role, system, [m["role"] for m in messages]))
        return {"text": f"answer {len(messages)}", "thoughts": "because"}

    chat = ScriptedModel(responder).start_chat("SYS", role="integrated")
    first = chat.send("q1")
    second = chat.send("q2")
    assert (first.text, first.thoughts, second.text) == ("answer 1", "because", "answer 3")
    assert seen[-1] == ("integrated", "SYS", ["user", "assistant", "user"])


def test_script_file_spec_and_its_errors(tmp_path):
    good = tmp_path / "a.json"
    good.write_text(json.dumps({"pddl": ["x", {"text": "y", "thoughts": "z"}]}))
    model = open_model(f"scripted:{good}")
    assert isinstance(model, ChatModel) and model.spec == f"scripted:{good}"
    chat = model.start_chat("s")
    assert chat.send("1").text == "x" and chat.send("2").thoughts == "z"
    bad = tmp_path / "bad.json"
    bad.write_text('{"pddl": ["x",]}')
    with pytest.raises(ConfigError, match=r"bad.json:1:"):
        open_model(f"scripted:{bad}")
    for content in ('{"planner": ["x"]}', "[1, 2]", '"text"'):
        bad.write_text(content)
        with pytest.raises(ConfigError):
            open_model(f"scripted:{bad}")
    with pytest.raises(ConfigError):
        open_model(f"scripted:{tmp_path / 'missing.json'}")


@pytest.mark.parametrize("spec", ["", "gemini", "gpt-5-mini", "claude:opus", "openai:", "local:/tmp/model.bin", "local:/no/such.gguf"])
def test_bad_specs_are_config_errors(spec):
    with pytest.raises(ConfigError):
        open_model(spec)


def test_spec_parsing_and_bad_options():
    assert parse_spec("local") == ("local", "smollm2-135m")
    assert parse_spec("openai:org/model:v2") == ("openai", "org/model:v2")
    with pytest.raises(ConfigError, match="unknown option"):
        open_model("local:smollm2-135m", temperatur=0.1)
    with pytest.raises(ConfigError):
        open_model("local:smollm2-135m", base_url="http://127.0.0.1:1")


def test_bad_chat_options():
    model = ScriptedModel(["a"])
    for kwargs in ({"mode": "deep"}, {"role": "planner"}, {"max_output_tokens": 0}, {"json_schema": {}, "grammar": "root ::= a"}):
        with pytest.raises(ConfigError):
            model.start_chat("s", **kwargs)
    with pytest.raises(ConfigError):
        model.start_chat("s").send(None)


def test_ledger_fills_run_record_counters_and_prices():
    ledger = TokenLedger()
    ledger.add("gemini:gemini-2.5-flash", "pddl", Usage(1_000_000, 0, 0), 1.5, 1.5, False)
    ledger.add("gemini:gemini-2.5-flash", "sampling", Usage(0, 200_000, 200_000), 2.0, 0.01, True)
    record = RunRecord(counters=ledger.counters())
    row = record.to_row()
    assert row["tokens_pddl_input"] == 1_000_000 and row["tokens_sampling_thinking"] == 200_000
    assert set(ledger.counters()) <= set(COUNTER_FIELDS)
    assert ledger.cost_usd() == pytest.approx(0.30 + 0.4 * 2.50)
    assert (ledger.llm_calls, ledger.llm_time_s, ledger.cached_calls) == (2, 3.5, 1)
    ledger.add("scripted:x", "model", Usage(5, 0, 5), 0.0, 0.0, False)
    assert ledger.cost_usd() is None  # an unknown price is never 0
    assert price_for("gemini:gemini-2.5-flash-lite").input_per_m == 0.10
    assert price_for("openai:gpt-5-mini-2025-08-07").output_per_m == 2.00
    assert price_for("local:/x/y.gguf").cost(Usage(10, 10, 10)) == 0.0
    assert price_for("openai:llama3") is None


def test_ledger_applies_to_a_run_record():
    model = ScriptedModel({"pddl": ["abcd" * 10], "sampling": ["ok"]})
    model.start_chat("x" * 40, role="pddl").send("y" * 40)
    model.start_chat("", role="sampling").send("z")
    record = RunRecord(llm_calls=1, flops_estimate=5.0)
    model.ledger.apply_to(record)
    row = record.to_row()
    assert (row["tokens_pddl_input"], row["tokens_pddl_output"], row["tokens_sampling_input"]) == (20, 10, 1)
    assert row["llm_calls"] == 3 and row["cost_usd"] is None
    assert row["flops_estimate"] == 5.0 + 2e10 * (20 + 10 + 1 + 1)


def test_transcripts_keep_thoughts_apart(tmp_path):
    model = ScriptedModel([{"text": "--Plan--:\n(move a b)", "thoughts": "I should move."}])
    chat = model.start_chat("System prompt here.", mode="thinking", seed=4, role="pddl")
    chat.send("Find a plan.")
    with pytest.raises(ProviderError):
        chat.send("Again.")
    paths = model.save_transcripts(tmp_path / "chats")
    assert [p.name for p in paths] == ["chat_000_pddl.json", "chat_000_pddl.txt"]
    data = json.loads(paths[0].read_text())
    assert data["system"] == "System prompt here." and data["mode"] == "thinking" and data["seed"] == 4
    turn = data["turns"][0]
    assert turn["thoughts"] == "I should move." and turn["text"] == "--Plan--:\n(move a b)"
    assert set(turn["usage"]) == {"input", "thinking", "output"} and "latency_s" in turn
    assert data["turns"][1]["error"].startswith("ProviderError: script_exhausted")
    text = paths[1].read_text()
    assert text.index("=== THOUGHTS [1] ===") < text.index("I should move.") < text.index("=== ANSWER [1]") < text.index("(move a b)")
