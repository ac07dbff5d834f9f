"""Once per run and once per command: a run's record is finished once (not in the run process and again in the
harness), a sweep command expands its run list once and reads the store once."""

from __future__ import annotations

import textwrap
from collections import Counter
from pathlib import Path

import llmtamp.experiments.isolation
import llmtamp.runs
from llmtamp.cli import main
from llmtamp.experiments.isolation import Supervisor
from llmtamp.experiments.spec import DEFAULT_RUN_FN, SweepSpec
from llmtamp.experiments.store import ResultsStore
from llmtamp.finish import finish
from llmtamp.records import RunSpec


def test_a_harness_run_is_finished_once(tmp_path, monkeypatch):
    log = tmp_path / "finish.log"

    def logged(record, spec):
        with open(log, "a") as fh:  # the run process (forked, so it runs this patch too) and the harness both log
            fh.write(f"{spec.run_id}\n")
        return finish(record, spec)

    monkeypatch.setattr(llmtamp.runs, "finish", logged)
    monkeypatch.setattr(llmtamp.experiments.isolation, "finish", logged, raising=False)
    spec = RunSpec("adaptive", "blocked", 0, time_limit_s=60, run_id="once", artifacts_dir=str(tmp_path / "art"))
    (record,) = Supervisor(DEFAULT_RUN_FN, start_method="fork").run([spec])
    assert record.outcome == "solved" and record.run_id == "once" and record.code_version
    assert log.read_text().splitlines() == ["once"]
    assert Path(spec.artifacts_dir or "", "plan.json").read_text() == record.plan_json


def test_a_sweep_command_expands_its_runs_once_and_reads_the_store_once(tmp_path, monkeypatch, capsys):
    calls: Counter = Counter()
    for cls, name in ((SweepSpec, "runs"), (ResultsStore, "rows")):
        original = getattr(cls, name)

        def counting(*args, _original=original, _name=name, **kwargs):
            calls[_name] += 1
            return _original(*args, **kwargs)

        monkeypatch.setattr(cls, name, counting)
    spec = tmp_path / "s.toml"
    spec.write_text(textwrap.dedent("""
        run_fn = "llmtamp.experiments.trivial:trivial"
        time_limit_s = 5
        [[grid]]
        planners = ["adaptive", "bilevel"]
        domains = ["blocked"]
        seeds = 2
    """))
    db = tmp_path / "r.sqlite"
    assert main(["sweep", str(spec), "--db", str(db), "--no-progress"]) == 0
    assert calls == {"runs": 1, "rows": 1}
    assert "4 run now, 0 resumed" in capsys.readouterr().err
    calls.clear()
    assert main(["sweep", str(spec), "--db", str(db), "--no-progress"]) == 0  # resumed: nothing runs
    assert calls == {"runs": 1, "rows": 1}
    assert "0 run now, 4 resumed" in capsys.readouterr().err
