"""Figures fit their canvas: legends and titles inside, no legend over a title, one style per planner, log time
axes where times span decades (checked on the drawn figure, not only that a file was written)."""

from __future__ import annotations

import random

from analysis_fixtures import run, write_store
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from llmtamp.analysis import analyze, load_runs
from llmtamp.analysis.figures import layout_problems, line_style, write_figures
from llmtamp.analysis.sensitivity import _figure, points
from llmtamp.identity import all_planners

LONG_SIM = "sim:p_invalid=0.1,p_precondition=0.1,p_collide=0.2"


def _wide_study(tmp_path):
    """Every planner under a long simulated-model name and a provider model, plus a sensitivity sweep."""
    rng = random.Random(1)
    recs = []
    for pid in all_planners():
        models = [LONG_SIM, "gemini:gemini-2.5-flash"] if pid.uses_llm else ["none"]
        for model in models:
            for domain in ("packing-3",):
                for seed in range(2):
                    ok = rng.random() < 0.7
                    recs.append(run(pid.name, domain, seed, "solved" if ok else "timeout",
                                    rng.uniform(0.5, 40.0) if ok else 60.0, model, time_limit_s=60,
                                    flops_estimate=1e14, samples_used=3, counters={"tokens_pddl_input": 1000}))
    for p in (0.1, 0.3):
        for planner in ("adaptive-direct-poses", "bilevel-direct-poses"):
            for seed in range(4):
                recs.append(run(planner, "packing-3", seed, "solved", 2.0 + p, f"sim:p_collide={p}", time_limit_s=60))
    return load_runs(write_store(tmp_path / "wide.sqlite", recs))


def test_every_figure_of_a_wide_study_fits_its_canvas(tmp_path):
    table = _wide_study(tmp_path)
    figures = write_figures(analyze(table), tmp_path / "figures")
    assert len(figures) > 10
    assert all(not f.problems for f in figures), \
        {f.png.name: f.problems for f in figures if f.problems}
    pts = [p for p in points(table.records) if p.domain == "packing-3" and p.kind == "collide"]
    assert not _figure(pts, "packing-3", "collide", tmp_path / "figures").problems
    curves = [f for f in figures if f.kind == "curves"]
    assert all("log time axis" in f.title for f in curves)  # 0.5 s to a 60 s limit: two decades


def test_the_layout_check_finds_a_clipped_legend_and_a_legend_over_a_title():
    fig = Figure(figsize=(3, 2), layout="constrained")
    ax = fig.subplots()
    ax.set_title("a title", loc="left")
    fig.legend(handles=[Patch(color="red", label=f"entry number {i}") for i in range(7)], loc="upper center", ncol=7)
    problems = layout_problems(fig)
    assert "a legend runs past the canvas" in problems
    assert any(p.startswith("a legend covers the title") for p in problems)


def test_one_colour_and_style_per_planner_across_figures():
    styles = {p.name: line_style(p.name) for p in all_planners()}
    assert len(set(styles.values())) == len(styles)  # no two planners drawn alike
    assert styles["adaptive-direct-pddl"][0] != styles["bilevel-direct-pddl"][0]  # the two bases differ in colour


def test_no_log_axis_when_times_do_not_span_decades(tmp_path):
    recs = [run(p, "blocked", s, "solved", 10.0 + s, time_limit_s=30) for p in ("adaptive", "bilevel") for s in range(3)]
    figures = write_figures(analyze(load_runs(write_store(tmp_path / "s.sqlite", recs))), tmp_path / "f")
    (curves,) = [f for f in figures if f.kind == "curves"]
    assert "log" not in curves.title and not curves.problems


def test_log_time_axis_labels_do_not_overlap(tmp_path):
    # 1.6 s to a 60 s limit: under two decades, where matplotlib's default log labels crowd each other
    recs = [run(p, "blocked", s, "solved", 1.6 + 10 * s, time_limit_s=60) for p in ("adaptive", "bilevel") for s in range(2)]
    figures = write_figures(analyze(load_runs(write_store(tmp_path / "s.sqlite", recs))), tmp_path / "f")
    (curves,) = [f for f in figures if f.kind == "curves"]
    assert "log time axis" in curves.title and not curves.problems, curves.problems
