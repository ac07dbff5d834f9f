"""The last step of every run: stamp what a record owes to its spec, once per run, by whoever ends the run.

`runs.execute` (`llmtamp solve`, the Python API) finishes the record of the run it ran; the harness
(`experiments.isolation`) finishes every record of a sweep, those its run processes return (the default run
function, `runs.run`, leaves this step to it) and those it builds itself for runs that never returned (killed,
died, a custom run function's). So `solve --json` and a sweep report the same record for the same run. This
module sits below both callers: it needs only the record, the spec and the metrics.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from llmtamp import metrics, outcomes
from llmtamp.records import RunRecord, RunSpec
from llmtamp.version import code_version

log = logging.getLogger(__name__)


def finish(record: RunRecord, spec: RunSpec) -> RunRecord:
    """Stamp the spec's identity and settings (never trusted to the run function), the metrics and the code
    version, apply the time-limit rule, and write plan.json into the artifacts. Idempotent."""
    record.run_id, record.sweep_id = spec.run_id, spec.sweep_id
    # the store resumes by RunRecord.key(), so the record's key fields are the spec's (RunSpec.key())
    record.planner, record.domain, record.model, record.seed = spec.key()
    record.base, record.llm, record.mode, record.k = spec.planner.base, spec.planner.llm, spec.planner.mode, spec.domain.k
    record.time_limit_s, record.clock = spec.time_limit_s, spec.clock
    record.profile, record.settings_json = spec.settings.profile, json.dumps(spec.settings.as_flat_dict())
    record.code_version = code_version()
    outcomes.within_limit(record, spec.time_limit_s)
    record.flops_estimate = metrics.flops_estimate(record)
    record.cost_usd = metrics.cost_usd(record)
    if spec.artifacts_dir:
        try:
            Path(spec.artifacts_dir).mkdir(parents=True, exist_ok=True)
            Path(spec.artifacts_dir, "plan.json").write_text(record.plan_json or "[]")
        except OSError as exc:  # artifacts are a convenience; the record is what counts
            log.warning("run %s: could not write artifacts: %s", spec.run_id, exc)
    return record
