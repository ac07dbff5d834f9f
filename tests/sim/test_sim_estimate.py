"""`llmtamp estimate`: a sample of the grid against the simulator, priced with the price table."""

from __future__ import annotations

import json

import pytest

from llmtamp.cli import main
from llmtamp.llm.accounting import price_for

SPEC = """
name = "est"
time_limit_s = 60
workers = 2
[[grid]]
planners = ["adaptive", "adaptive-thinking-pddl"]
domains = ["packing-3"]
models = ["gemini:gemini-2.5-flash", "openai:gpt-5-mini"]
seeds = 10
"""


def test_estimate_prices_a_sample(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    assert main(["estimate", str(spec), "--model", "openai:gpt-5-mini", "--seeds", "1", "--latency", "2",
                 "--sim", "sim:ideal", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {c["planner"]: c for c in out["configurations"]}
    llm, base = rows["adaptive-thinking-pddl"], rows["adaptive"]
    assert llm["runs"] == 10 and llm["sampled"] == 1 and llm["solved"] == 1  # only the gpt-5-mini runs are priced
    assert llm["calls"] >= 1 and llm["input"] > 1000 and llm["thinking"] > 0 and llm["output"] > 0
    price = price_for("openai:gpt-5-mini")
    expected = (llm["input"] * price.input_per_m + (llm["thinking"] + llm["output"]) * price.output_per_m) / 1e6
    assert llm["dollars"] == pytest.approx(expected, rel=0.01) and llm["total_dollars"] == pytest.approx(10 * llm["dollars"])
    assert llm["wall_s"] >= 2 * llm["calls"]  # the provider's latency is added per call
    assert base["calls"] == 0 and base["dollars"] == 0.0 and base["runs"] == 10
    assert out["total"]["runs"] == 20 and out["total"]["dollars"] == pytest.approx(llm["total_dollars"])


def test_estimate_rejects_bad_arguments(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    assert main(["estimate", str(spec), "--model", "nonsense"]) == 2
    assert main(["estimate", str(spec), "--model", "openai:gpt-5-mini", "--sim", "openai:gpt-5"]) == 2
    assert main(["estimate", str(spec), "--model", "openai:gpt-5-mini", "--seeds", "0"]) == 2
    assert "--seeds" in capsys.readouterr().err


@pytest.mark.parametrize("option, value", [("--latency", "nan"), ("--latency", "inf"), ("--latency", "-1"),
                                           ("--workers", "0"), ("--workers", "-2")])
def test_estimate_rejects_latencies_and_workers_it_cannot_use(tmp_path, capsys, option, value):
    # nan and inf latencies printed "about nan h wall time"; --workers 0 was silently the spec's workers
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    assert main(["estimate", str(spec), "--model", "openai:gpt-5-mini", option, value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and option in err, err


def test_an_ablation_grid_is_estimated_as_its_own_configuration():
    from llmtamp.experiments.budget import _spec_counts, summarise
    from llmtamp.experiments.spec import parse_spec
    from llmtamp.records import RunRecord

    grid = {"planners": ["adaptive-direct-pddl"], "domains": ["blocked"], "models": ["sim:ideal"], "seeds": 3}
    spec = parse_spec({"grid": [grid, {**grid, "variant": "calls=20", "settings": {"engine.max_step_calls": 20}}]})
    sample = [RunRecord(planner=r.label, domain=r.domain.name, model=r.model, seed=r.seed, outcome="solved",
                        llm_calls=1 + bool(r.variant)) for r in spec.runs() if r.seed == 0]
    configs = {c.planner: c for c in summarise(sample, _spec_counts(spec, "sim:ideal"), "sim:ideal", 0.0)}
    assert set(configs) == {"adaptive-direct-pddl", "adaptive-direct-pddl@calls=20"}  # the variant's runs were dropped
    assert configs["adaptive-direct-pddl@calls=20"].calls == 2 and sum(c.runs for c in configs.values()) == 6
