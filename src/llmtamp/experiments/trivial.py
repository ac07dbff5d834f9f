"""Run functions for tests and benchmarks of the harness (fixtures, not planners).

They live in the package, not in tests/, because run processes must import them by
"module:function" path. `trivial` measures pure harness overhead. `hasher` shows the string-hash
seed, `preloaded` what the forkserver imported, and `quota_taker` draws on the shared token quota. The rest misbehave on purpose, so tests
can check that the harness contains them: `sleeper` ignores its time limit, `failing` raises,
`crashing` dies from a signal, `spawner` leaves a helper process behind, `hog` allocates until the
memory limit stops it.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import time
from pathlib import Path

from llmtamp.errors import ConfigError
from llmtamp.heartbeat import Heartbeat
from llmtamp.records import RunRecord, RunSpec


def trivial(spec: RunSpec) -> RunRecord:
    """Solve nothing, instantly: a one-step 'plan' drawn from `random`, which the harness seeds per run."""
    return RunRecord(outcome="solved", plan_json=json.dumps([f"noop-{random.randrange(10**9)}"]), plan_length=1,
                     valid=True, planner_calls=1)


def hasher(spec: RunSpec) -> RunRecord:
    """Report the string-hash seed in effect: the 'plan' is hash() of a fixed string."""
    return RunRecord(outcome="solved", plan_json=json.dumps([str(hash("llmtamp"))]))


def preloaded(spec: RunSpec) -> RunRecord:
    """Report which of options['modules'] the run process had imported before it started (the forkserver's)."""
    import sys

    return RunRecord(outcome="solved", plan_json=json.dumps([m for m in spec.options["modules"] if m in sys.modules]))


def quota_taker(spec: RunSpec) -> RunRecord:
    """Take options['take'] tokens from the run's shared quota bucket, without waiting; solved if they were there."""
    from llmtamp.llm.ratelimit import SharedTokenBucket

    limit = spec.rate_limit
    if limit is None:
        raise ConfigError(f"run {spec.run_id}: quota_taker needs a model under a rate_limits quota")
    bucket = SharedTokenBucket(limit.state_path, limit.quota, limit.tokens_per_minute)
    return RunRecord(outcome="solved" if bucket.try_acquire(int(spec.options["take"])) else "gave_up")


def sleeper(spec: RunSpec) -> RunRecord:
    """Beat the heartbeat every 50 ms for options['sleep_s'] seconds (default: 10x the limit), ignoring the limit.

    Seeds listed in options['solve_seeds'] finish at once as solved, so one sweep can mix quick and stuck runs.
    """
    record = RunRecord(outcome="solved")
    if spec.seed in spec.options.get("solve_seeds", []):
        return record
    if spec.artifacts_dir:  # lets tests check that no run outlives a killed sweep
        Path(spec.artifacts_dir, "sleeper.pid").write_text(str(os.getpid()))
    heartbeat = Heartbeat.for_spec(spec, min_interval_s=0.0)
    end = time.monotonic() + float(spec.options.get("sleep_s", 10 * spec.time_limit_s))
    while time.monotonic() < end:
        record.iterations += 1
        record.counters["pddl_fail_no_plan"] = record.iterations
        heartbeat.beat(record)
        time.sleep(0.05)
    return record


def failing(spec: RunSpec) -> RunRecord:
    raise RuntimeError(f"planner exploded on seed {spec.seed}")


def crashing(spec: RunSpec) -> RunRecord:
    os.kill(os.getpid(), signal.SIGSEGV)
    raise AssertionError("unreachable")


def spawner(spec: RunSpec) -> RunRecord:
    """Start a long `sleep` helper (as a planner starts Fast Downward), record its pid, then ignore the limit."""
    helper = subprocess.Popen(["sleep", "1000"])
    Path(spec.artifacts_dir or ".", "helper.pid").write_text(str(helper.pid))
    time.sleep(10 * spec.time_limit_s)
    return RunRecord(outcome="solved")


def hog(spec: RunSpec) -> RunRecord:
    """Allocate 64 MB blocks until the address-space limit raises MemoryError."""
    blocks = []
    while True:
        blocks.append(bytearray(64 * 2**20))


def llm_then_stuck(spec: RunSpec) -> RunRecord:
    """Two scripted LLM calls logged to the artifacts' ledger log, then hang past the limit (never beats)."""
    from llmtamp.llm.accounting import LEDGER_LOG
    from llmtamp.llm.scripted import ScriptedModel

    model = ScriptedModel(["first answer", "second answer"])
    model.ledger.log_path = Path(spec.artifacts_dir or ".", LEDGER_LOG)
    chat = model.start_chat("system prompt", role="pddl")
    chat.send("question one")
    chat.send("question two")
    time.sleep(10 * spec.time_limit_s)
    return RunRecord(outcome="solved")
