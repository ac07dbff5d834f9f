"""Engine settings reach the algorithms through solve(); a wrong one is a ConfigError naming it, not a TypeError."""

import pytest

from llmtamp import solve
from llmtamp.errors import ConfigError
from llmtamp.examples import pick_place_1d
from llmtamp.settings.engine import EngineSettings

PROBLEM = pick_place_1d.make_problem(2)


def _solve(**kw):
    return solve(PROBLEM, max_time=30, stream_info=pick_place_1d.STREAM_INFO, **kw)


@pytest.mark.parametrize(
    "kw, named",
    [({"search_sample_ratio": "fast"}, "'engine.search_sample_ratio'"), ({"max_step_call": 3}, "'engine.max_step_call'"),
     ({"max_step_calls": 0}, "'engine.max_step_calls'")],
)
def test_bad_engine_keyword_names_the_setting(kw, named):
    with pytest.raises(ConfigError, match=named):
        _solve(algorithm="bilevel", **kw)


def test_settings_and_keywords_reach_the_algorithm():
    # a complexity ceiling below what the task needs makes every algorithm give up at once: proof it was read
    for algorithm in ("adaptive", "focused", "incremental"):
        assert _solve(algorithm=algorithm, settings=EngineSettings(max_complexity=0)).reason == "gave_up"
        assert _solve(algorithm=algorithm, max_complexity=0).reason == "gave_up"
        assert _solve(algorithm=algorithm).reason == "solved"
