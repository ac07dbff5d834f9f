"""Provider-aware scheduling: run processes under one quota draw on one shared token bucket."""

from llmtamp.experiments.spec import parse_spec
from llmtamp.experiments.store import ResultsStore
from llmtamp.experiments.sweep import plan_runs, run_sweep


def quota_spec(**extra):
    return parse_spec({
        "name": "quota", "run_fn": "llmtamp.experiments.trivial:quota_taker", "options": {"take": 40},
        "rate_limits": {"gemini": {"tokens_per_minute": 100}, "openai:gpt-5-mini": {"tokens_per_minute": 100}},
        "grid": [{"planners": ["adaptive-direct-pddl"], "domains": ["blocked"], "seeds": 3,
                  "models": ["gemini:gemini-2.5-flash", "gemini:gemini-3-flash-preview", "openai:gpt-5-mini"]}],
        **extra,
    })


def test_runs_of_a_quota_share_one_limiter_state(tmp_path):
    runs = plan_runs(quota_spec(), tmp_path / "r.sqlite")
    limits = {r.model: r.rate_limit for r in runs}
    assert limits["gemini:gemini-2.5-flash"] == limits["gemini:gemini-3-flash-preview"]
    assert limits["gemini:gemini-2.5-flash"].state_path.startswith(str(tmp_path))
    assert limits["openai:gpt-5-mini"].state_path != limits["gemini:gemini-2.5-flash"].state_path


def test_quota_is_shared_across_run_processes(tmp_path):
    # 100 tokens a minute, 40 per run: of the 6 gemini runs only 2 find their tokens, and of the 3 openai ones 2.
    run_sweep(quota_spec(workers=2), tmp_path / "r.sqlite", progress=False)
    with ResultsStore(tmp_path / "r.sqlite", readonly=True) as store:
        solved = [r.model.split(":")[0] for r in store.records() if r.outcome == "solved"]
    assert sorted(solved) == ["gemini", "gemini", "openai", "openai"]
