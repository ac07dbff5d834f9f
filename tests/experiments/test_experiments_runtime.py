"""A run's limit and its clock start together, after the scene: a timeout records run_time_s near the limit."""

from __future__ import annotations

import time

import llmtamp.domains
import llmtamp.runs
from llmtamp.records import RunSpec
from llmtamp.runs import execute


def test_slow_scene_generation_is_charged_to_neither_the_limit_nor_the_time(monkeypatch):
    real = llmtamp.domains.make_domain

    def slow_scene(*args, **kwargs):
        time.sleep(1.5)
        return real(*args, **kwargs)

    monkeypatch.setattr(llmtamp.domains, "make_domain", slow_scene)
    monkeypatch.setattr(llmtamp.runs, "make_domain", slow_scene, raising=False)
    record = execute(RunSpec("incremental", "packing-5", 0, 2.0))
    assert record.outcome == "timeout"
    assert 1.9 <= record.run_time_s <= 3.0, record.run_time_s
