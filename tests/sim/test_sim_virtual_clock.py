"""The virtual clock (`llm.clock = virtual`): a simulated answer's latency counts on the run's clock without being
waited, a real model is refused it, and the record says which clock a run ran on. Bounds on wall time are far
from the simulated seconds (a loaded machine takes seconds where the run counts minutes), never tight."""

from __future__ import annotations

import sqlite3
import time

import pytest

from llmtamp import timebase
from llmtamp.errors import ConfigError
from llmtamp.experiments.spec import check_runnable, parse_spec
from llmtamp.experiments.store import ResultsStore
from llmtamp.planners.pool import PlannerPool
from llmtamp.records import RunRecord, RunSpec
from llmtamp.runs import execute
from llmtamp.settings import make_settings
from llmtamp.sim.server import BadRequest, complete

VIRTUAL = make_settings("llmtamp", {"llm.clock": "virtual"})
# the paper's protocol: ADAPTIVE balances sampling against search in seconds, LLM time counting as search time
PAPER_VIRTUAL = make_settings("paper", {"llm.clock": "virtual"})
PDDL_SYSTEM = "Write a plan.\n--Plan--:\n(one action per line)"


def _run(planner: str, model: str, sim_url: str, time_limit_s: float = 300.0,
         settings=VIRTUAL) -> tuple[RunRecord, float]:
    started = time.perf_counter()
    record = execute(RunSpec(planner, "blocked", 0, time_limit_s=time_limit_s, model=model, settings=settings,
                             sim_url=sim_url))
    return record, time.perf_counter() - started


def test_a_300_s_run_whose_model_thinks_250_s_takes_seconds(sim_url):
    record, wall = _run("adaptive-direct-pddl", "sim:latency=250", sim_url, settings=PAPER_VIRTUAL)
    assert record.clock == "virtual" and record.settings().engine.balance == "wall_clock", record.error
    assert record.llm_calls == 1, (record.llm_calls, record.error)  # a second 250 s answer does not fit in 300 s
    # the recorded LLM time is the drawn latency (the exchange's own milliseconds are part of it, not added)
    assert record.llm_time_s == pytest.approx(250, abs=2.5)
    # every reading of the run's time sees it: the run time, and the search time that ADAPTIVE's wall-clock balance
    # reads (the LLM planner's time counts as search), so the engine's sampling allowance grew by 2 x 250 s
    assert record.run_time_s >= 250 and record.search_time_s >= 250
    # the run asked again after its first answer and ran out of time waiting for the second: its limit is the
    # virtual clock's, so the run ends at 300 s of it (the second answer cut there, as a real wait would be)
    assert record.outcome in ("solved", "timeout"), record.error
    if record.outcome == "timeout":
        assert record.run_time_s == pytest.approx(300, abs=15)
    assert wall < 150, wall  # seconds of work on a loaded machine, against 250-300 s of virtual time


def test_an_answer_that_outlasts_the_time_left_ends_the_run_at_its_limit(sim_url):
    record, wall = _run("adaptive-direct-pddl", "sim:latency=400", sim_url, time_limit_s=100)
    assert record.clock == "virtual" and record.outcome == "timeout", (record.outcome, record.error)
    assert record.llm_calls == 0 and record.llm_time_s == 0  # the answer never came
    assert record.run_time_s == pytest.approx(100, abs=10)  # cut at the deadline, as a real wait would be
    assert wall < 60, wall


def test_a_calibrated_model_on_the_virtual_clock(sim_url):
    before = timebase.virtual_seconds()
    record, wall = _run("adaptive-thinking-pddl", "sim:gemini-2.5-flash", sim_url, time_limit_s=300)
    added = timebase.virtual_seconds() - before
    assert record.clock == "virtual" and record.llm_calls >= 1, record.error
    assert added > 0 and record.llm_time_s >= added * 0.99  # what the clock skipped is LLM time
    assert record.run_time_s >= record.llm_time_s


def test_the_real_clock_waits_and_planners_without_an_llm_run_on_it(sim_url):
    real = execute(RunSpec("adaptive-direct-pddl", "blocked", 0, time_limit_s=60, model="sim:latency=0.2",
                           sim_url=sim_url))
    assert real.clock == "real" and real.outcome == "solved" and real.llm_time_s >= 0.2 * real.llm_calls * 0.9
    baseline = execute(RunSpec("adaptive", "blocked", 0, time_limit_s=60, settings=VIRTUAL))
    assert baseline.clock == "real" and baseline.outcome == "solved"


def test_a_virtual_clock_with_a_real_model_is_refused():
    record = execute(RunSpec("adaptive-direct-pddl", "blocked", 0, time_limit_s=30, model="openai:gpt-5-mini",
                             settings=VIRTUAL))
    assert record.outcome == "error" and "llm.clock" in record.error and "sim:" in record.error
    spec = parse_spec({"time_limit_s": 30, "grid": [
        {"planners": ["adaptive", "adaptive-direct-pddl"], "domains": ["blocked"], "seeds": 1,
         "models": ["openai:gpt-5-mini"], "settings": {"llm.clock": "virtual"}}]})
    with pytest.raises(ConfigError, match="llm.clock"):
        check_runnable(spec)


def test_the_server_answers_a_virtual_request_at_once_and_says_its_latency():
    body = {"model": "sim:latency=300", "seed": 1, "sim_clock": "virtual",
            "messages": [{"role": "system", "content": "Say hello."}, {"role": "user", "content": "hello"}]}
    started = time.perf_counter()
    with PlannerPool() as planners:
        answer = complete(body, planners)
        assert answer["sim_latency_s"] == 300 and time.perf_counter() - started < 100  # far from the 300 s
        for bad in ({"sim_clock": "fast"}, {"sim_repeat": -1}, {"sim_repeat": 1.5}):
            with pytest.raises(BadRequest):
                complete({**body, **bad}, planners)


def test_a_store_without_the_clock_column_reads_as_real_and_is_upgraded_to_write(tmp_path):
    db = tmp_path / "old.sqlite"
    with ResultsStore(db) as store:
        store.add(RunRecord(run_id="a", planner="adaptive", domain="blocked", outcome="solved"))
    conn = sqlite3.connect(db)
    conn.execute('ALTER TABLE runs DROP COLUMN "clock"')  # a schema-3 store
    conn.commit()
    conn.close()
    with ResultsStore(db, readonly=True) as store:
        assert [r.clock for r in store.records()] == ["real"]
    with ResultsStore(db) as store:  # opened to write: the column is added, the old runs hold "real"
        store.add(RunRecord(run_id="b", planner="bilevel", domain="blocked", outcome="solved", clock="virtual"))
        assert [(r.run_id, r.clock) for r in store.records()] == [("a", "real"), ("b", "virtual")]
