"""The shared token bucket: refill, debt, and atomic use by several processes at once."""

from __future__ import annotations

import multiprocessing

import pytest

from llmtamp.errors import ConfigError
from llmtamp.llm import ScriptedModel, SharedTokenBucket


class Clock:
    def __init__(self) -> None:
        self.t = 5000.0

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.t += s


def test_refill_wait_and_debt(tmp_path):
    clock = Clock()
    bucket = SharedTokenBucket(tmp_path / "b.sqlite", "gemini", 600, clock=clock, sleep=clock.sleep)  # 10 tokens/s
    assert bucket.acquire(600) == 0.0
    assert not bucket.try_acquire(1)
    waited = bucket.acquire(100)  # needs 10 s of refill
    assert waited == pytest.approx(10.0, abs=0.2)
    bucket.settle(50)  # the call used more than reserved: debt
    assert bucket.available() == pytest.approx(-50.0, abs=2.0)
    bucket.settle(-10_000)  # a failed call returns its reservation, capped at capacity
    assert bucket.available() == pytest.approx(600.0)
    assert bucket.acquire(5000) == 0.0  # oversized: let through on a full bucket, leaves debt
    assert bucket.available() < 0


def test_same_name_shares_capacity_across_handles(tmp_path):
    clock = Clock()
    a = SharedTokenBucket(tmp_path / "b.sqlite", "m", 100, clock=clock)
    b = SharedTokenBucket(tmp_path / "b.sqlite", "m", 999, clock=clock)  # the first opener fixed the rate
    other = SharedTokenBucket(tmp_path / "b.sqlite", "other", 100, clock=clock)
    assert b.capacity == 100
    assert a.try_acquire(70) and not b.try_acquire(40) and other.try_acquire(100)
    with pytest.raises(ConfigError):
        SharedTokenBucket(tmp_path / "b.sqlite", "z", 0)


def _frozen() -> float:
    return 1234.0


def _worker(path: str, out) -> None:
    bucket = SharedTokenBucket(path, "shared", 1000, clock=_frozen)
    out.put(sum(bucket.try_acquire(10) for _ in range(60)))


def test_processes_never_overdraw_together(tmp_path):
    """Two processes ask for 1,200 tokens of a 1,000 bucket that (frozen clock) never refills."""
    path = str(tmp_path / "shared.sqlite")
    SharedTokenBucket(path, "shared", 1000, clock=_frozen)
    ctx = multiprocessing.get_context("fork")
    out = ctx.Queue()
    procs = [ctx.Process(target=_worker, args=(path, out)) for _ in range(2)]
    for p in procs:
        p.start()
    granted = [out.get(timeout=60) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    assert sum(granted) == 100


def test_engine_reserves_settles_and_reports_wait(tmp_path):
    clock = Clock()
    bucket = SharedTokenBucket(tmp_path / "e.sqlite", "scripted", 120, clock=clock, sleep=clock.sleep)  # 2 tokens/s
    model = ScriptedModel(lambda r, s, m: "ok", rate_limiter=bucket)
    chat = model.start_chat("")
    chat.send("x" * 400)  # 100 tokens
    assert bucket.available() == pytest.approx(20.0, abs=1.0)
    reply = chat.send("y" * 160)  # (400 + 2 + 160) chars -> 141 tokens, more than the capacity:
    assert reply.quota_wait_s == pytest.approx(50.0)  # waits for a full bucket, (120 - 20) / 2 s
    assert model.ledger.quota_wait_s == pytest.approx(50.0)
    assert bucket.available() == pytest.approx(120 - 141)
