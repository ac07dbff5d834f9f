"""The heatmaps use the paper's counter definitions, for stores of the current schema and for older ones."""

from __future__ import annotations

import csv

from llmtamp.analysis.analyze import analyze, metric_value
from llmtamp.analysis.load import load_runs
from llmtamp.records import SCHEMA_VERSION, RunRecord, columns

OLD_COLUMNS = ["planner", "domain", "model", "seed", "outcome", "run_time_s", "llm", "samples_used",
               "backtrack_failures", "pddl_fail_invalid_action", "pddl_fail_precondition", "pddl_fail_goal",
               "pddl_fail_no_plan", "sample_fail_collision", "sample_fail_format"]


def _old_store(tmp_path):
    rows = [
        # an ADAPTIVE-POSES run of the first schema: its no_plan were sampler refusals
        ["adaptive-direct-poses", "blocked", "m:x", 0, "solved", 3.0, "poses", 40, 7, 0, 0, 0, 2, 3, 1],
        # an ADAPTIVE-PDDL run: 1 invalid + 2 precondition + 1 goal failures, 5 no-plan answers
        ["adaptive-direct-pddl", "blocked", "m:x", 0, "gave_up", 1.0, "pddl", 900, 1200, 1, 2, 1, 5, 0, 0],
        # a MODEL run: its refusal was counted no_plan, its unusable answers sampling format failures
        ["adaptive-direct-model", "blocked", "m:x", 0, "timeout", 300.0, "model", 0, 0, 0, 0, 0, 1, 0, 4],
    ]
    path = tmp_path / "old.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(OLD_COLUMNS)
        w.writerows(rows)
    return path


def test_old_stores_are_read_with_the_paper_definitions(tmp_path):
    table = load_runs(_old_store(tmp_path))
    poses, pddl, model = sorted(table.records, key=lambda r: ["adaptive-direct-poses", "adaptive-direct-pddl",
                                                            "adaptive-direct-model"].index(r.planner))
    assert {r.schema_version for r in table.records} == {1}
    assert metric_value(pddl, "pddl_failures") == 4  # invalid + precondition + goal, no-plan apart
    assert metric_value(pddl, "no_plan_answers") == 5
    assert metric_value(pddl, "sampling_failures") == 0  # 1,200 engine backtracks are not LLM sampling failures
    assert metric_value(pddl, "engine_backtracking") == 1200
    assert metric_value(poses, "no_plan_answers") == 0 and metric_value(poses, "sampling_failures") == 2 + 3 + 1
    assert metric_value(model, "pddl_failures") == 0 and metric_value(model, "sampling_failures") == 0
    assert metric_value(poses, "samples_used") is None  # it counted every stream output then: not comparable
    assert any("schema version 1" in note for note in analyze(table).notes)


def test_new_records_carry_their_schema_and_its_counters():
    rec = RunRecord(planner="adaptive-direct-integrated", llm="integrated", samples_used=3)
    rec.counters = {"sample_fail_refused": 2, "llm_backtracking_feedback": 1, "llm_integrated_values_used": 4,
                    "model_fail_conditional_effects": 0, "pddl_fail_no_plan": 3}
    row = rec.to_row()
    assert row["schema_version"] == SCHEMA_VERSION == 4 and set(columns()) >= set(row)
    back = RunRecord.from_row(row)
    assert metric_value(back, "sampling_failures") == 3 and metric_value(back, "integrated_values_used") == 4
    assert metric_value(back, "pddl_failures") == 0 and metric_value(back, "samples_used") == 3
