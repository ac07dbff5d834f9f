"""The sensitivity section: simulated runs grouped by error kind, Wilson intervals, a figure, plain labels."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analysis"))
from analysis_fixtures import run, write_store  # noqa: E402

from llmtamp.analysis import write_report
from llmtamp.analysis.sensitivity import error_axis, points


def test_models_map_to_error_axes():
    assert error_axis("sim:ideal") == [("pddl", 0.0), ("collide", 0.0)]
    assert error_axis("sim:p_invalid=0.3,p_precondition=0.3") == [("pddl", 0.3)]
    assert error_axis("sim:p_collide=0.5,latency=1") == [("collide", 0.5)]
    assert error_axis("sim:p_collide=0.5,p_invalid=0.1") == []  # mixed: on no axis
    assert error_axis("gemini:gemini-2.5-flash") == [] and error_axis("sim:nonsense=1") == []


def _records():
    out = []
    for seed in range(4):
        for model, solved in (("sim:ideal", 4), ("sim:p_invalid=0.5,p_precondition=0.5", 1), ("sim:p_collide=0.5", 3)):
            for planner in ("adaptive-direct-pddl", "bilevel-direct-poses"):
                out.append(run(planner, "packing-3", seed, "solved" if seed < solved else "timeout", 1.0 + seed, model))
    out.append(run("adaptive", "packing-3", 0, "solved", 0.5))
    return out


def test_points_have_wilson_intervals():
    pts = {(p.kind, p.planner, p.rate): p for p in points(_records())}
    p = pts[("pddl", "adaptive-direct-pddl", 0.5)]
    assert (p.n, p.solved) == (4, 1) and p.ci[0] < 0.25 < p.ci[1] and p.mean_s == pytest.approx(1.0)
    assert pts[("collide", "adaptive-direct-pddl", 0.0)].solved == 4


def test_report_has_the_section_and_labels_simulated_models(tmp_path):
    md = write_report(write_store(tmp_path / "r.sqlite", _records()), tmp_path / "report").read_text()
    assert "Sensitivity to LLM errors (simulated LLM)" in md
    assert "SIMULATED LLM sim:ideal" in md
    for kind in ("pddl", "collide"):
        assert (tmp_path / "report" / "figures" / f"sensitivity_packing-3_{kind}.png").stat().st_size > 5000


def test_sensitivity_config_is_the_simulated_error_grid():
    from llmtamp.experiments.spec import load_spec

    runs = load_spec(Path(__file__).resolve().parents[2] / "configs" / "sensitivity.toml").runs()
    assert len(runs) == 16 * 2 * 7 * 20
    assert all(r.planner.uses_llm and r.model.startswith("sim:") for r in runs)
    axes = {axis for r in runs for axis in error_axis(r.model)}
    assert axes == {(k, p) for k in ("pddl", "collide") for p in (0.0, 0.1, 0.3, 0.5)}
