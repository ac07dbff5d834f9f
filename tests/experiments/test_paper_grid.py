"""configs/paper.toml is the paper's grid under the paper protocol; configs/ablations.toml flips one switch per grid."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from llmtamp.errors import ConfigError
from llmtamp.experiments.spec import load_spec
from llmtamp.settings import make_settings

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_the_paper_grid_is_275_configurations_of_50_seeds_under_the_paper_profile():
    runs = load_spec(CONFIGS / "paper.toml").runs()
    configurations = Counter((r.planner.name, r.domain.name, r.model) for r in runs)
    assert len(runs) == 13_750 and len(configurations) == 275 and set(configurations.values()) == {50}
    assert {r.settings.profile for r in runs} == {"paper"}
    assert not any(r.planner.llm == "model" for r in runs)  # MODEL has a grid of its own
    assert not any(r.planner.base == "bilevel" and r.domain.family == "rovers" for r in runs)
    assert all(r.rate_limit is None for r in runs)  # each run sees its provider's whole quota (one at a time)
    assert load_spec(CONFIGS / "paper.toml").workers == 1
    paper = make_settings("paper").as_flat_dict()
    assert all({**r.settings.as_flat_dict(), "llm.cache_mode": "off"} == paper for r in runs)


def test_the_model_grid_is_apart():
    runs = load_spec(CONFIGS / "paper-model.toml").runs()
    assert len(runs) == 1_200 and {r.planner.llm for r in runs} == {"model"}
    assert {r.settings.profile for r in runs} == {"paper"}


def test_each_ablation_flips_exactly_one_setting_from_paper():
    runs = load_spec(CONFIGS / "ablations.toml").runs()
    paper = runs[0].settings.as_flat_dict()
    assert runs[0].variant == "" and runs[0].settings.profile == "paper"
    flipped: dict[str, set] = {}
    for r in runs:
        diff = {k for k, v in r.settings.as_flat_dict().items() if paper[k] != v}
        if not r.variant:
            assert not diff
            continue
        assert len(diff) == 1, (r.variant, diff)
        key = diff.pop()
        assert r.variant.split("=")[0] == key.split(".", 1)[1] and r.domain.name in ("blocked", "packing-3", "rovers-2")
        flipped.setdefault(key, set()).add(r.label)
    # every switch of the paper profile whose effect a study can measure has an ablation
    assert {k for k in make_settings("paper").as_flat_dict() if k.startswith("protocol.")} - set(flipped) == {
        "protocol.quota_error", "protocol.model_invalid"}  # outcome classifications, nothing to run
    labels = Counter(r.label for r in runs)
    assert all(n % 50 == 0 for n in labels.values())  # 50 seeds per (label, domain): pairs by seed


def test_a_variant_must_be_a_short_name(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[[grid]]\nplanners = ["adaptive"]\ndomains = ["blocked"]\nseeds = 1\nvariant = "a b"\n')
    with pytest.raises(ConfigError, match=r"grid\[0\]\.variant"):
        load_spec(spec)


def test_a_variant_grid_repeats_runs_under_another_label(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[[grid]]\nplanners = ["adaptive"]\ndomains = ["blocked"]\nseeds = 2\n\n'
                    '[[grid]]\nplanners = ["adaptive"]\ndomains = ["blocked"]\nseeds = 2\nvariant = "ratio=2"\n'
                    'settings = { "engine.search_sample_ratio" = 2.0 }\n')
    runs = load_spec(spec).runs()
    assert [r.key() for r in runs] == [("adaptive", "blocked", "none", 0), ("adaptive", "blocked", "none", 1),
                                       ("adaptive@ratio=2", "blocked", "none", 0), ("adaptive@ratio=2", "blocked", "none", 1)]
    assert len({r.run_id for r in runs}) == 4 and json.loads(runs[2].to_json())["variant"] == "ratio=2"


def test_the_replica_runs_the_references_cells_on_the_calibrated_model_and_the_virtual_clock():
    """configs/paper-replica.toml: the paper's Gemini 2.5 Flash cells (99: what import-reference reads), 50 seeds,
    the paper profile, the calibrated simulated model, the virtual clock; the small companion the same on seed 0."""
    paper = {(r.planner.name, r.domain.name) for r in load_spec(CONFIGS / "paper.toml").runs()
             if r.model in ("none", "gemini:gemini-2.5-flash")}
    assert len(paper) == 99
    for name, seeds in (("paper-replica.toml", 50), ("paper-replica-small.toml", 1)):
        spec = load_spec(CONFIGS / name)
        runs = spec.runs()
        assert {(r.planner.name, r.domain.name) for r in runs} == paper and len(runs) == 99 * seeds
        assert {r.seed for r in runs} == set(range(seeds)) and spec.workers == 2
        llm = [r for r in runs if r.planner.uses_llm]
        assert {r.model for r in llm} == {"sim:gemini-2.5-flash"} and {r.clock for r in llm} == {"virtual"}
        assert {r.settings.profile for r in runs} == {"paper"} and {r.time_limit_s for r in runs} == {300}
