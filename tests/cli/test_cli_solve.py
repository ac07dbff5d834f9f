"""`llmtamp solve`, `show` and `planners`: exit codes, JSON shapes, settings from --profile/--set, bad input."""

from __future__ import annotations

import json

import pytest

from llmtamp.cli import main
from llmtamp.identity import all_planners


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_json_is_the_run_record_with_its_settings(capsys, tmp_path):
    code, out, _ = _run(capsys, "solve", "blocked", "--planner", "bilevel", "--seed", "1", "--time-limit", "60",
                        "--set", "engine.max_step_calls=3", "--json", "--out", str(tmp_path / "o"))
    row = json.loads(out)
    assert code == 0 and row["outcome"] == "solved" and row["valid"] is True
    assert row["planner"] == "bilevel" and row["domain"] == "blocked" and row["seed"] == 1
    assert row["plan"] and row["plan_length"] == len(row["plan"])
    assert row["profile"] == "llmtamp" and json.loads(row["settings_json"])["engine.max_step_calls"] == 3
    assert all(name in row for name in ("pddl_fail_goal", "tokens_pddl_input", "sample_fail_collision"))
    assert row["code_version"] and row["flops_estimate"] > 0 and row["cost_usd"] == 0.0  # the lifecycle's metrics
    assert {p.name for p in (tmp_path / "o").iterdir()} >= {"scene.png", "plan.json", "plan.png", "events.jsonl"}
    assert json.loads((tmp_path / "o" / "plan.json").read_text()) == row["plan"]


def test_solve_into_the_same_out_keeps_no_pictures_or_transcripts_of_the_run_before(capsys, tmp_path):
    out = tmp_path / "o"
    assert _run(capsys, "solve", "blocked", "--planner", "bilevel", "--time-limit", "60", "--out", str(out))[0] == 0
    assert (out / "plan.png").exists() and (out / "plan.gif").exists()
    (out / "transcripts").mkdir()
    (out / "transcripts" / "chat_000_pddl.json").write_text("{}")  # as an LLM run leaves them
    (out / "notes.txt").write_text("mine")
    code, printed, _ = _run(capsys, "solve", "packing-5", "--planner", "adaptive", "--time-limit", "0.3", "--json",
                            "--out", str(out))
    assert code != 0 and json.loads(printed)["outcome"] != "solved"
    # a picture of the first run's plan beside the second run's log would show a plan the second never found
    assert not (out / "plan.png").exists() and not (out / "plan.gif").exists()
    assert not (out / "transcripts" / "chat_000_pddl.json").exists()
    assert json.loads((out / "plan.json").read_text()) == [] and (out / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize(
    "argv, named",
    [
        (["--set", "engine.ratio=2"], "unknown setting 'engine.ratio'"),
        (["--set", "max_step_calls=many"], "'engine.max_step_calls': expected an integer"),
        (["--set", "noequals"], "expected KEY=VALUE"),
        (["--planner", "adaptiv"], "unknown planner 'adaptiv'"),
        (["--planner", "adaptive-direct-pddl"], "needs --model"),
        (["--time-limit", "0"], "--time-limit must be positive"),
        (["--planner", "adaptive-direct-pddl", "--model", "local:smollm2-135m", "--cache-mode", "replay"],
         "needs a cache file"),
    ],
)
def test_solve_bad_input_is_one_line_and_exit_2(capsys, argv, named):
    code, out, err = _run(capsys, "solve", "blocked", *argv)
    assert code == 2 and named in err and len(err.strip().splitlines()) == 1 and not out


def test_solve_unknown_domain_and_profile(capsys):
    assert _run(capsys, "solve", "blockd")[0] == 2
    with pytest.raises(SystemExit):  # argparse: not one of the profiles
        main(["solve", "blocked", "--profile", "papper"])


def test_solve_without_a_plan_exits_1(capsys):
    code, out, _ = _run(capsys, "solve", "packing-3", "--planner", "adaptive", "--set", "engine.max_complexity=0",
                        "--json")
    row = json.loads(out)
    assert code == 1 and row["outcome"] == "gave_up" and row["plan"] == []


def test_show_writes_the_scene(capsys, tmp_path):
    code, out, _ = _run(capsys, "show", "rovers-2", "--seed", "3", "--out", str(tmp_path))
    path = tmp_path / "rovers-2-seed3.png"
    assert code == 0 and out.strip() == str(path) and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _run(capsys, "show", "rovers-9", "--out", str(tmp_path))[0] == 2


def test_odd_spellings_of_a_domain_are_named_and_recorded_by_its_canonical_name(capsys, tmp_path):
    """`show ' Blocked '` once wrote ' Blocked -seed0.png', and `solve Packing-03` recorded domain 'Packing-03'."""
    for spelling, name in ((" Blocked ", "blocked"), ("blocked-1", "blocked"), ("PACKING-03", "packing-3")):
        code, out, _ = _run(capsys, "show", spelling, "--out", str(tmp_path))
        assert code == 0 and out.strip() == str(tmp_path / f"{name}-seed0.png"), (spelling, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocked-seed0.png", "packing-3-seed0.png"]
    code, out, _ = _run(capsys, "solve", "Packing-03", "--set", "engine.max_complexity=0", "--json")
    row = json.loads(out)
    assert code == 1 and row["domain"] == "packing-3" and row["run_id"] == "adaptive-packing-3-0"


@pytest.mark.timeout(120)
def test_a_huge_k_is_refused_at_once(capsys, tmp_path):
    """`show packing-99999999999999999999` built that many blocks before finding no room (never returned)."""
    code, _, err = _run(capsys, "show", "packing-99999999999999999999", "--out", str(tmp_path))
    assert code == 2 and "k out of range (rovers: 1..4, others 1..1000)" in err
    code, _, err = _run(capsys, "show", "packing-1000", "--out", str(tmp_path))
    assert code == 2 and "no room for 1000 blocks" in err


def test_planners_lists_every_planner(capsys):
    code, out, _ = _run(capsys, "planners", "--json")
    rows = json.loads(out)
    assert code == 0 and [r["name"] for r in rows] == [p.name for p in all_planners()]
    assert {"name": "adaptive-thinking-model", "base": "adaptive", "llm": "model", "mode": "thinking"} in rows
    assert {"name": "bilevel", "base": "bilevel", "llm": "none", "mode": None} in rows
    code, out, _ = _run(capsys, "planners")
    assert code == 0 and out.split() == [p.name for p in all_planners()]


def test_solve_json_is_the_record_a_sweep_stores(capsys):
    """The same run through `llmtamp solve` and through the harness: the same record, times aside."""
    from llmtamp.experiments.isolation import run_one
    from llmtamp.records import RunSpec
    from llmtamp.settings import make_settings

    code, out, _ = _run(capsys, "solve", "packing-3", "--planner", "adaptive", "--seed", "2", "--time-limit", "60",
                        "--set", "engine.search_sample_ratio=2", "--json")
    cli = json.loads(out)
    spec = RunSpec("adaptive", "packing-3", 2, time_limit_s=60, run_id=cli["run_id"],
                   settings=make_settings(overrides={"engine.search_sample_ratio": 2}))
    harness = run_one(spec, "llmtamp.runs:execute").to_row()
    varying = {"run_time_s", "search_time_s", "sampling_time_s", "cpu_time_s", "flops_estimate", "llm_time_s"}
    assert code == 0 and cli["outcome"] == "solved" and cli["plan"] == json.loads(harness.pop("plan_json"))
    assert {k: v for k, v in harness.items() if k not in varying} == {k: cli[k] for k in harness if k not in varying}
