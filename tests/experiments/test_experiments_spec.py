"""Sweep specs: expansion, the shipped grids, and errors that name the bad key or value."""

from pathlib import Path

import pytest

from llmtamp.errors import ConfigError
from llmtamp.experiments.spec import load_spec, parse_spec, resolve_run_fn, run_id_for
from llmtamp.identity import all_planners
from llmtamp.records import QuotaShare

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def grid(**kw):
    base = {"planners": ["adaptive"], "domains": ["blocked"], "seeds": 2}
    base.update(kw)
    return base


def test_expansion_baselines_ignore_models_and_llm_planners_cross_them():
    spec = parse_spec({"grid": [grid(planners=["adaptive", "adaptive-direct-pddl"], domains=["blocked", "packing-3"],
                                     models=["gemini:gemini-2.5-flash", "openai:gpt-5-mini"])]})
    runs = spec.runs("/tmp/art")
    # adaptive: 2 domains x 2 seeds once; the LLM planner: x 2 models
    assert len(runs) == 4 + 8
    assert {r.model for r in runs if r.planner.name == "adaptive"} == {"none"}
    assert len({r.key() for r in runs}) == len(runs) == len({r.run_id for r in runs})
    assert all(r.time_limit_s == 300.0 and r.artifacts_dir == f"/tmp/art/{r.run_id}" for r in runs)


def test_grid_overrides_and_options_merge():
    spec = parse_spec({"time_limit_s": 10, "options": {"a": 1, "b": 2},
                       "grid": [grid(time_limit_s=5, options={"b": 3}), grid(domains=["packing-4"])]})
    first, *_, last = spec.runs()
    assert (first.time_limit_s, first.options) == (5.0, {"a": 1, "b": 3})
    assert (last.time_limit_s, last.options) == (10.0, {"a": 1, "b": 2})


def test_rate_limit_quota_per_model_beats_provider():
    spec = parse_spec({"rate_limits": {"gemini": {"tokens_per_minute": 10},
                                       "gemini:gemini-2.5-flash": {"tokens_per_minute": 99}},
                       "grid": [grid(planners=["adaptive", "bilevel-direct-poses"],
                                     models=["gemini:gemini-2.5-flash", "gemini:other"])]})
    limits = {r.model: r.rate_limit for r in spec.runs()}
    assert limits["none"] is None
    assert limits["gemini:gemini-2.5-flash"] == QuotaShare("gemini:gemini-2.5-flash", 99)
    assert limits["gemini:other"] == QuotaShare("gemini", 10)


def test_run_id_is_a_function_of_the_key():
    assert run_id_for("adaptive", "blocked", "none", 3) == run_id_for("adaptive", "blocked", "none", 3)
    assert run_id_for("a", "b", "x:y", 1) != run_id_for("a", "b", "x_y", 1)


@pytest.mark.parametrize(
    "doc, named",
    [
        ({"wokers": 2, "grid": [grid()]}, "'wokers'"),
        ({"workers": "two", "grid": [grid()]}, "'workers'"),
        ({"workers": 0, "grid": [grid()]}, "'workers'"),
        ({"time_limit_s": -1, "grid": [grid()]}, "'time_limit_s'"),
        ({"settings": {"llm": {"token_protocol": "greedy"}}, "grid": [grid()]}, "'greedy'"),
        ({"settings": {"llm.cache_mode": "replay"}, "grid": [grid()]}, "cache_path"),
        ({"settings": {"max_rounds": -1}, "grid": [grid()]}, "'llm.max_rounds'"),
        ({"settings": {"engine.ratio": 2}, "grid": [grid()]}, "'engine.ratio'"),
        ({"profile": "papper", "grid": [grid()]}, "'papper'"),
        ({"grid": [grid(settings={"max_step_calls": "many"})]}, "'grid[0].settings'"),
        ({"run_fn": "no_colon", "grid": [grid()]}, "'run_fn'"),
        ({"pictures": "yes", "grid": [grid()]}, "'pictures'"),
        ({"rate_limits": {"gemini": {"tpm": 5}}, "grid": [grid()]}, "'rate_limits.gemini.tpm'"),
        ({"grid": []}, "'grid'"),
        ({"grid": [grid(), grid(colour="red")]}, "'grid[1].colour'"),
        ({"grid": [grid(planners=["adaptive", "adaptiv"])]}, "'adaptiv'"),
        ({"grid": [grid(planners=["bilevel-direct-model"], models=["x:y"])]}, "bilevel-direct-model"),
        ({"grid": [grid(domains=["rovers-9"])]}, "'grid[0].domains'"),
        ({"grid": [grid(domains=["packing"])]}, "'packing'"),
        ({"grid": [grid(seeds=[1, 1])]}, "'grid[0].seeds'"),
        ({"grid": [grid(seeds="0-9")]}, "'0-9'"),
        ({"grid": [grid(planners=["adaptive-direct-pddl"])]}, "'grid[0].models'"),
        ({"grid": [grid(planners=["adaptive-direct-pddl"], models=["gemini"])]}, "'gemini'"),
        ({"grid": [grid(time_limit_s="fast")]}, "'grid[0].time_limit_s'"),
        ({"grid": [grid(seeds=[0]), grid(seeds=[0], time_limit_s=5)]}, "grid[1] repeats"),
    ],
)
def test_bad_keys_and_values_are_named(doc, named):
    with pytest.raises(ConfigError) as exc:
        parse_spec(doc, source="s.toml").runs()
    assert named in str(exc.value)
    assert "s.toml" in str(exc.value)


def test_bad_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ConfigError, match="bad.toml: invalid TOML"):
        load_spec(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_spec(tmp_path / "missing.toml")


def test_run_fn_resolution_errors():
    assert callable(resolve_run_fn("llmtamp.experiments.trivial:trivial"))
    with pytest.raises(ConfigError, match="cannot import"):
        resolve_run_fn("llmtamp.nonexistent_module:run")
    with pytest.raises(ConfigError, match="no function 'nope'"):
        resolve_run_fn("llmtamp.experiments.trivial:nope")


def test_paper_grid_is_the_papers():
    spec = load_spec(CONFIGS / "paper.toml")
    runs = spec.runs()
    models = {"gemini:gemini-2.5-flash", "gemini:gemini-3-flash-preview", "openai:gpt-5-mini"}
    planners = all_planners()
    llm16 = {p.name for p in planners if p.uses_llm and p.llm != "model"}
    expected = set()
    for d in ("blocked", "packing-3", "packing-4", "packing-5"):
        expected |= {(p, d, "none") for p in ("adaptive", "bilevel")}
        expected |= {(p, d, m) for p in llm16 for m in models}
    for d in ("rovers-2", "rovers-3", "rovers-4"):
        expected.add(("adaptive", d, "none"))
        expected |= {(p, d, m) for p in llm16 if p.startswith("adaptive-") for m in models}
    assert {(r.planner.name, r.domain.name, r.model) for r in runs} == expected  # MODEL: configs/paper-model.toml
    assert {r.seed for r in runs} == set(range(50))
    assert len(runs) == len(expected) * 50 == 13_750
    assert all(r.time_limit_s == 300 for r in runs)
    model = load_spec(CONFIGS / "paper-model.toml").runs()
    assert {(r.planner.name, r.domain.name, r.model) for r in model} == {
        (p.name, d, m) for p in planners if p.llm == "model" for d in ("blocked", "packing-3", "packing-4", "packing-5")
        for m in models}


def test_smoke_grid_is_offline_and_small():
    runs = load_spec(CONFIGS / "smoke.toml").runs()
    models = {r.model for r in runs}
    assert {"none", "local:smollm2-135m"} <= models  # offline: no model but the local and the simulated ones
    assert all(m.startswith("sim:") for m in models - {"none", "local:smollm2-135m"})
    simulated = {r.planner.llm for r in runs if r.model.startswith("sim:")}
    assert {"pddl", "poses", "pddl+poses", "integrated", "model"} <= simulated  # every LLM component
    assert 0 < len(runs) <= 45


def test_smoke_grid_compares_on_the_same_seeds_and_checks_the_local_model_briefly():
    from llmtamp.analysis.analyze import INTEGRATION_CHECK_MODELS

    runs = load_spec(CONFIGS / "smoke.toml").runs()
    compared = [r for r in runs if r.model not in INTEGRATION_CHECK_MODELS]
    assert {r.seed for r in compared} == {0, 1}
    cells: dict = {}
    for r in compared:
        cells.setdefault((r.planner, r.domain, r.model), set()).add(r.seed)
    assert all(seeds == {0, 1} for seeds in cells.values())  # no "planners ran different seeds" note
    checks = [r for r in runs if r.model in INTEGRATION_CHECK_MODELS]
    assert len(checks) == 1 and checks[0].time_limit_s <= 60  # a short check, not most of the wall time
