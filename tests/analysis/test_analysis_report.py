"""The report end to end: files and figures, the stats.json contract, and every number recomputed from the store."""

from __future__ import annotations

import json
import re
import sqlite3
import statistics
from collections import defaultdict
from itertools import combinations

import pytest
from analysis_fixtures import check_cld, run, synthetic_study, write_csv, write_store

from llmtamp.analysis import analyze, load_runs, write_report
from llmtamp.analysis.analyze import planner_sort_key
from llmtamp.analysis.compare import compare_text
from llmtamp.cli import build_parser, main
from llmtamp.errors import ConfigError

SUCCESS_KEYS = {"domain", "model", "planner", "n", "solved", "rate", "ci", "letters"}
TIME_KEYS = {"domain", "model", "planner", "n_solved", "mean_s", "median_s", "in_test", "letters"}
PAIR_KEYS = {"metric", "domain", "model", "a", "b", "statistic", "p_raw", "p_holm", "significant"}
MODELS = ("gemini:gemini-2.5-flash", "openai:gpt-5-mini")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    store = write_store(root / "results.sqlite", synthetic_study(seed=7))
    md = write_report(store, root / "report")
    return store, md.parent, json.loads((md.parent / "stats.json").read_text())


def _store_groups(store) -> dict[tuple[str, str], dict[str, dict[int, tuple[str, float]]]]:
    """Straight from SQL: (domain, model) -> planner -> seed -> (outcome, time); baselines join every model."""
    con = sqlite3.connect(store)
    rows = con.execute("SELECT domain, model, planner, seed, outcome, run_time_s FROM runs").fetchall()
    con.close()
    groups: dict = defaultdict(lambda: defaultdict(dict))
    for domain, model, planner, seed, outcome, t in rows:
        for m in (MODELS if model == "none" else (model,)):
            groups[(domain, m)][planner][seed] = (outcome, t)
    return groups


def test_files_and_figures(study):
    _, out, _ = study
    assert (out / "report.md").stat().st_size > 0 and (out / "report.html").stat().st_size > 0
    names = {f"{kind}_{d}" for kind in ("success", "time", "failures", "curves") for d in ("blocked", "packing-3")}
    names |= {f"heatmap_{m}" for m in ("pddl_failures", "sampling_failures", "samples_used", "tokens", "flops")}
    for name in names:
        png, pdf = out / "figures" / f"{name}.png", out / "figures" / f"{name}.pdf"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000, name
        assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 2000, name
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    for name in names:
        assert f"figures/{name}.png" in md and f'src="figures/{name}.png"' in html


def test_stats_json_contract(study):
    _, _, stats = study
    assert set(stats) == {"success", "time", "pairs"}
    assert all(set(r) == SUCCESS_KEYS for r in stats["success"])
    assert all(set(r) == TIME_KEYS for r in stats["time"])
    assert all(set(r) == PAIR_KEYS for r in stats["pairs"])
    assert {p["metric"] for p in stats["pairs"]} == {"success", "time"}
    assert all(isinstance(r["ci"], list) and len(r["ci"]) == 2 for r in stats["success"])


def test_success_numbers_equal_the_store(study):
    from scipy.stats import binomtest

    store, out, stats = study
    groups = _store_groups(store)
    rows = {(r["domain"], r["model"], r["planner"]): r for r in stats["success"]}
    assert set(rows) == {(d, m, p) for (d, m), ps in groups.items() for p in ps}
    md = (out / "report.md").read_text()
    for (domain, model), planners in groups.items():
        section = md.split(f"### {domain} · {model}\n")[1].split("\n### ")[0]
        for planner, seeds in planners.items():
            solved = sum(o == "solved" for o, _ in seeds.values())
            row = rows[(domain, model, planner)]
            assert (row["n"], row["solved"], row["rate"]) == (len(seeds), solved, solved / len(seeds))
            assert f"| {planner} | {len(seeds)} | {solved} | {solved / len(seeds):.3f} |" in section
        pairs = {(p["a"], p["b"]): p for p in stats["pairs"]
                 if p["metric"] == "success" and p["domain"] == domain and p["model"] == model}
        assert len(pairs) == len(planners) * (len(planners) - 1) // 2
        raw = {}
        for a, b in combinations(planners, 2):
            p = pairs.get((a, b)) or pairs[(b, a)]
            n10 = sum(planners[a][s][0] == "solved" and planners[b][s][0] != "solved" for s in planners[a])
            n01 = sum(planners[b][s][0] == "solved" and planners[a][s][0] != "solved" for s in planners[a])
            raw[(p["a"], p["b"])] = 1.0 if n10 + n01 == 0 else binomtest(n10, n10 + n01).pvalue
            assert p["p_raw"] == pytest.approx(raw[(p["a"], p["b"])], rel=1e-9)
        multipletests = pytest.importorskip("statsmodels.stats.multitest").multipletests
        keys = list(raw)
        reject, adjusted, _, _ = multipletests([raw[k] for k in keys], alpha=0.05, method="holm")
        for k, adj, rej in zip(keys, adjusted, reject):
            assert pairs[k]["p_holm"] == pytest.approx(adj, rel=1e-9) and pairs[k]["significant"] == bool(rej)
        # best first; ties in the paper's planner order
        ranked = sorted(planners, key=lambda p: (-rows[(domain, model, p)]["rate"], planner_sort_key(p)))
        different = {frozenset(k) for k, p in pairs.items() if p["significant"]}
        check_cld(ranked, different, {p: list(rows[(domain, model, p)]["letters"]) for p in planners})


def test_time_numbers_equal_the_store(study):
    from scipy.stats import wilcoxon

    store, out, stats = study
    groups = _store_groups(store)
    rows = {(r["domain"], r["model"], r["planner"]): r for r in stats["time"]}
    md = (out / "report.md").read_text()
    for (domain, model), planners in groups.items():
        section = md.split(f"### {domain} · {model}\n")[1].split("\n### ")[0]
        tested = []
        for planner, seeds in planners.items():
            times = [t for o, t in seeds.values() if o == "solved"]
            row = rows[(domain, model, planner)]
            assert row["n_solved"] == len(times)
            if times:
                assert row["mean_s"] == pytest.approx(statistics.fmean(times))
                assert row["median_s"] == pytest.approx(statistics.median(times))
                assert f"| {planner} | {len(times)} | {statistics.fmean(times):.2f} | " in section
            else:
                assert row["mean_s"] is None and row["median_s"] is None
            assert row["in_test"] == (len(times) / len(seeds) >= 0.3 and bool(times))
            assert (row["letters"] != "") == row["in_test"]
            if row["in_test"]:
                tested.append(planner)
        pairs = [p for p in stats["pairs"] if p["metric"] == "time" and p["domain"] == domain and p["model"] == model]
        assert {frozenset((p["a"], p["b"])) for p in pairs} == {frozenset(c) for c in combinations(tested, 2)}
        for p in pairs:
            joint = [s for s in planners[p["a"]] if planners[p["a"]][s][0] == planners[p["b"]][s][0] == "solved"]
            diffs = [planners[p["a"]][s][1] - planners[p["b"]][s][1] for s in joint]
            if any(diffs):
                assert p["p_raw"] == pytest.approx(wilcoxon([d for d in diffs if d]).pvalue, rel=1e-9)
            else:
                assert p["p_raw"] == 1.0


def _tiny(tmp_path):
    """Hand-built: adaptive solves all 10 seeds; adaptive-direct-pddl solves seeds 0-2 (30%), poses seeds 0-1."""
    m = "local:/models/small.gguf"  # (local:smollm2-135m is an integration check, never compared)
    recs = [run("adaptive", "blocked", s, "solved", 1.0 + s) for s in range(10)]
    recs += [run("adaptive-direct-pddl", "blocked", s, "solved" if s < 3 else "gave_up", 10.0 * (s + 1), m)
             for s in range(10)]
    recs += [run("adaptive-direct-poses", "blocked", s, "solved" if s < 2 else "timeout", 50.0, m) for s in range(10)]
    recs += [run("adaptive-direct-pddl", "blocked", s, "solved" if s < 9 else "error", 4.0, "other:model")
             for s in range(10)]
    return write_store(tmp_path / "tiny.sqlite", recs), m


def test_hand_built_study(tmp_path):
    store, m = _tiny(tmp_path)
    a = analyze(load_runs(store))
    assert [(g.domain, g.model) for g in a.groups] == [("blocked", m), ("blocked", "other:model")]
    group = a.groups[0]
    # McNemar adaptive vs pddl: n10 = 7, n01 = 0, p = 2 / 2^7; vs poses: 8 vs 0, p = 2 / 2^8; pddl vs poses: 1 vs 0
    tests = {(t.a, t.b): t for t in a.group_pairs(group, "success")}
    assert tests[("adaptive", "adaptive-direct-pddl")].p_raw == 2 / 128
    assert tests[("adaptive", "adaptive-direct-poses")].p_raw == 2 / 256
    assert tests[("adaptive-direct-pddl", "adaptive-direct-poses")].p_raw == 1.0
    # Holm over the 3 pairs: 3 * 2/256, max(2 * 2/128, previous), 1
    assert tests[("adaptive", "adaptive-direct-poses")].p_holm == pytest.approx(6 / 256)
    assert tests[("adaptive", "adaptive-direct-pddl")].p_holm == pytest.approx(4 / 128)
    assert [a.find(a.success, group, p).letters for p in a.planners(group)] == ["a", "b", "b"]
    # time: pddl is at exactly 30% (in the test), poses at 20% (left out); Wilcoxon on 3 joint successes
    # where adaptive is always faster: p = 2 / 2^3
    assert [a.find(a.time, group, p).in_test for p in a.planners(group)] == [True, True, False]
    (time_test,) = a.group_pairs(group, "time")
    assert (time_test.n_paired, time_test.a_better, time_test.p_raw) == (3, 3, 0.25)
    assert [a.find(a.time, group, p).letters for p in a.planners(group)] == ["a", "a", ""]
    # the baseline joins the second model's group too
    assert a.planners(a.groups[1]) == ["adaptive", "adaptive-direct-pddl"]
    failures = a.find(a.failures, group, "adaptive-direct-pddl").fractions
    assert failures == {"solved": 0.3, "timeout": 0.0, "gave_up": 0.7, "token_limit": 0.0, "invalid_plan": 0.0,
                        "invalid_abstraction": 0.0, "error": 0.0}
    text = compare_text(a, "adaptive-direct-pddl", "adaptive")
    assert "only adaptive-direct-pddl solved 0, only adaptive solved 7; p = 0.01562" in text
    assert "other:model" in text and "Wilcoxon signed-rank on 3 joint successes" in text
    with pytest.raises(ConfigError, match="not in"):
        compare_text(a, "adaptive", "bilevel")
    with pytest.raises(ConfigError, match="never ran in the same"):
        compare_text(a, "adaptive", "adaptive-direct-poses", ["packing-3"])


def test_cli_report_of_a_minimal_csv_skips_figures_with_a_note(tmp_path, capsys):
    store, _ = _tiny(tmp_path)
    recs = load_runs(store).records
    csv = write_csv(tmp_path / "minimal.csv", recs, ["planner", "domain", "model", "seed", "outcome", "run_time_s"])
    assert main(["report", str(csv), "--out", str(tmp_path / "out")]) == 0
    assert "report.md" in capsys.readouterr().out
    text = (tmp_path / "out" / "report.md").read_text()
    assert "figures skipped for lack of data columns" in text and "Tokens used" in text
    assert not (tmp_path / "out" / "stats.json").exists()
    assert not list((tmp_path / "out" / "figures").glob("heatmap_*"))
    assert (tmp_path / "out" / "figures" / "success_blocked.png").stat().st_size > 0
    assert build_parser().parse_args(["report", str(csv), "--out", "x", "--json"]).json is True


def test_cli_compare_and_errors(tmp_path, capsys):
    store, _ = _tiny(tmp_path)
    assert main(["compare", str(store), "adaptive", "adaptive-direct-poses"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"McNemar exact on 10 paired seeds: only adaptive solved 8", out)
    assert "not tested" in out
    assert main(["report", str(tmp_path / "absent.db"), "--out", str(tmp_path / "x")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["compare", str(store), "adaptive", "nope"]) == 2
    assert "planner 'nope' is not in" in capsys.readouterr().err


def test_embedded_model_runs_are_an_integration_check_left_out_of_comparisons(tmp_path):
    recs = [run(p, "packing-3", s, "solved", 1.0 + s) for p in ("adaptive", "bilevel") for s in range(2)]
    recs.append(run("adaptive-direct-poses", "packing-3", 0, "timeout", 45.0, "local:smollm2-135m", llm_calls=1,
                    counters={"tokens_sampling_input": 900, "tokens_sampling_output": 64}))
    store = write_store(tmp_path / "s.sqlite", recs)
    analysis = analyze(load_runs(store))
    assert [g.model for g in analysis.groups] == ["none"] and not analysis.notes
    assert [r.planner for r in analysis.checks] == ["adaptive-direct-poses"]
    text = write_report(store, tmp_path / "report").read_text()
    assert "## Integration check (not compared)" in text
    assert "| adaptive-direct-poses | packing-3 | local:smollm2-135m | 0 | timeout | 1 | 964 | 45.00 |" in text
    assert "local:smollm2-135m" not in text.split("## Integration check")[1].split("## Domain")[1]
    assert not list((tmp_path / "report" / "figures").glob("*smollm*"))
