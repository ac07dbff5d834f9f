"""`llmtamp compare-studies`: two stores built here, compared cell by cell (rates, intervals, Fisher + Holm,
times, shares, LLM calls and tokens), with the headline, the table and the scatter plot written."""

from __future__ import annotations

import math

import pytest

from llmtamp.analysis.compare_studies import compare_studies, write_comparison
from llmtamp.analysis.load import load_runs
from llmtamp.analysis.stats import wilson_interval
from llmtamp.cli import main
from llmtamp.experiments.store import ResultsStore
from llmtamp.identity import PlannerId
from llmtamp.records import RunRecord


def _runs(planner, domain, model, outcomes, time_s=10.0, calls=0, tokens=0):
    pid = PlannerId.parse(planner)
    out = []
    for seed, outcome in enumerate(outcomes):
        out.append(RunRecord(run_id=f"{planner}-{domain}-{model}-{seed}", planner=planner, base=pid.base, llm=pid.llm,
                             mode=pid.mode, model=model if pid.uses_llm else "none", domain=domain, seed=seed,
                             outcome=outcome, run_time_s=time_s + seed, valid=outcome == "solved", llm_calls=calls,
                             counters={"tokens_pddl_input": tokens} if tokens else {}))
    return out


def _store(path, records):
    with ResultsStore(path) as store:
        for r in records:
            assert store.add(r)
    return path


def _fisher(a, n, b, m):
    """Two-sided Fisher exact p of a/n against b/m, from the hypergeometric law (written out here)."""
    total, k = n + m, a + b
    prob = lambda x: math.comb(n, x) * math.comb(m, k - x) / math.comb(total, k)  # noqa: E731
    observed = prob(a)
    return min(1.0, sum(prob(x) for x in range(max(0, k - m), min(k, n) + 1) if prob(x) <= observed * (1 + 1e-7)))


@pytest.fixture
def studies(tmp_path):
    replica = _runs("adaptive", "blocked", "none", ["solved"] * 45 + ["timeout"] * 5)
    replica += _runs("adaptive-direct-pddl", "packing-3", "sim:gemini-2.5-flash",
                     ["solved"] * 10 + ["gave_up"] * 30 + ["token_limit"] * 10, calls=4, tokens=1000)
    replica += _runs("bilevel", "packing-3", "none", ["solved"] * 3)
    reference = _runs("adaptive", "blocked", "none", ["solved"] * 44 + ["gave_up"] * 6, time_s=20.0)
    reference += _runs("adaptive-direct-pddl", "packing-3", "gemini:gemini-2.5-flash",
                       ["solved"] * 45 + ["timeout"] * 5, calls=6, tokens=3000)
    return _store(tmp_path / "replica.sqlite", replica), _store(tmp_path / "reference.sqlite", reference)


def test_cells_figures_and_tests(studies):
    comparison = compare_studies(load_runs(studies[0]), load_runs(studies[1]))
    cells = {(c.planner, c.domain): c for c in comparison.cells}
    assert set(cells) == {("adaptive", "blocked"), ("adaptive-direct-pddl", "packing-3")}
    assert comparison.only_a == [("bilevel", "packing-3")] and comparison.only_b == []
    base, llm = cells[("adaptive", "blocked")], cells[("adaptive-direct-pddl", "packing-3")]
    assert (base.a.solved, base.b.solved, base.a.runs) == (45, 44, 50)
    assert base.a.ci == wilson_interval(45, 50) and base.agrees() and not base.significant
    assert base.a.timeout == 0.1 and base.b.gave_up == 0.12
    assert base.a.median_success_s == 32.0  # solved seeds 0..44 took 10 + seed seconds
    assert llm.difference == pytest.approx(-0.7) and not llm.agrees() and llm.significant
    assert llm.p_value == pytest.approx(_fisher(10, 50, 45, 50))
    assert llm.p_holm == pytest.approx(min(1.0, 2 * llm.p_value))  # Holm over the two cells: the smaller doubled
    assert base.p_holm == pytest.approx(max(llm.p_holm, base.p_value))
    assert (llm.a.llm_calls, llm.b.llm_calls) == (4, 6)
    assert llm.a.tokens == 1000 and llm.b.tokens == 3000  # token-limit runs are left out of tokens, as in the report
    assert comparison.headline().startswith("1 of 2 cells (50%) agree within 15 points; 1 differ significantly")


def test_cli_writes_table_and_plot(studies, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare-studies", str(studies[0]), str(studies[1]), "--out", str(out), "--label-a", "replica",
                 "--label-b", "reference", "--agree-points", "10"]) == 0
    text = capsys.readouterr().out
    assert "1 of 2 cells (50%) agree within 10 points; 1 differ significantly" in text
    md = (out / "comparison.md").read_text()
    assert "| adaptive-direct-pddl | packing-3 | 0.20 [" in md and "-70" in md and "Not in reference: bilevel on packing-3" in md
    assert "<table>" in (out / "comparison.html").read_text()
    assert (out / "studies_scatter.png").stat().st_size > 1000 and (out / "studies_scatter.pdf").is_file()


def test_several_models_need_a_choice(studies, tmp_path, capsys):
    more = _runs("adaptive-direct-pddl", "packing-3", "openai:gpt-5-mini", ["solved"] * 5)
    with ResultsStore(studies[1]) as store:
        for r in more:
            store.add(r)
    assert main(["compare-studies", str(studies[0]), str(studies[1]), "--out", str(tmp_path / "x")]) == 2
    assert "--model-b" in capsys.readouterr().err
    comparison = write_comparison(studies[0], studies[1], tmp_path / "y", model_b="openai:gpt-5-mini")
    assert {c.planner: c.b.runs for c in comparison.cells}["adaptive-direct-pddl"] == 5
    assert main(["compare-studies", str(studies[0]), str(tmp_path / "none.sqlite"), "--out", str(tmp_path / "z")]) == 2
    assert capsys.readouterr().err.startswith("error: ")


def test_cells_that_all_succeed_or_all_fail_plot(tmp_path):
    # 13 of 13 and 0 of 10: Wilson ends that missed the rate by an ulp made the error bars negative (a crash)
    a = _store(tmp_path / "a.sqlite", _runs("adaptive", "blocked", "none", ["solved"] * 13)
               + _runs("bilevel", "blocked", "none", ["timeout"] * 10))
    b = _store(tmp_path / "b.sqlite", _runs("adaptive", "blocked", "none", ["solved"] * 10 + ["timeout"] * 3)
               + _runs("bilevel", "blocked", "none", ["solved"] * 10))
    comparison = write_comparison(a, b, tmp_path / "cmp")
    assert {c.planner: c.a.ci for c in comparison.cells} == {"adaptive": (wilson_interval(13, 13)[0], 1.0),
                                                              "bilevel": (0.0, wilson_interval(0, 10)[1])}
    assert (tmp_path / "cmp" / "studies_scatter.png").stat().st_size > 1000
