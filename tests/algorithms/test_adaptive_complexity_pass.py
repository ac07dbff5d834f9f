"""ADAPTIVE's complexity pass (engine.complexity_pass, PDDLStream's process_complexity).

After each planning call's timed sampling, the reference processes every queued binding within the complexity
limit until its complexity passes the limit. The problem is test_adaptive_reachieve's: one sampler without
inputs counts 1, 2, 3, ...; the goal needs two different numbers summing to at least 13, so the first plans
use the one optimistic number twice and their bindings fail until other plans appear.
"""

from __future__ import annotations

import pytest
from test_adaptive_reachieve import make_problem

from llmtamp import solve
from llmtamp.algorithms.adaptive import SkeletonQueue
from llmtamp.settings import make_settings


def _spy_passes(monkeypatch) -> list[tuple[int, list]]:
    """Record, after every pass that found no plan, its limit and the bindings it left queued."""
    seen: list[tuple[int, list]] = []
    original = SkeletonQueue.complexity_pass

    def spy(self, limit, resample_planned=True):
        cand = original(self, limit, resample_planned)
        if cand is None:
            seen.append((limit, [b for _, _, b in self.heap]))
        return cand

    monkeypatch.setattr(SkeletonQueue, "complexity_pass", spy)
    return seen


def test_the_pass_leaves_no_binding_within_the_limit(monkeypatch):
    seen = _spy_passes(monkeypatch)
    # no timed sampling at all (ratio 0): only the greedy dives and the pass draw samples
    s = solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False,
              complexity_pass=True)
    assert s.solved
    assert seen and any(left for _, left in seen)
    for limit, left in seen:
        for b in left:
            assert b.complexity() > limit
            # a sampler without inputs, then tests on its numbers: the complexity is its largest call + 1
            assert b.complexity() == max(b.history + (b.calls_drawn(),)) + 1


def test_without_the_pass_a_failed_planning_call_grants_idle_sampling_instead(monkeypatch):
    seen = _spy_passes(monkeypatch)
    off = solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False)
    assert off.solved and not seen
    on = solve(make_problem(), algorithm="adaptive", max_time=60, search_sample_ratio=0, reachieve=False,
               complexity_pass=True)
    # the pass draws only what the limit allows; the idle grant draws for 200 work units whatever the limit
    assert on.stats["evaluations_by_stream"]["sample-number"] < off.stats["evaluations_by_stream"]["sample-number"]


@pytest.mark.parametrize("profile, expected", [("paper", True), ("llmtamp", False)])
def test_paper_runs_the_pass_as_the_reference_does(profile, expected):
    assert make_settings(profile).engine.complexity_pass is expected
