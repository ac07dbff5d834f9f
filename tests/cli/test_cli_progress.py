"""Live progress: `solve -v` prints one line per engine iteration and a heartbeat while nothing moves."""

from __future__ import annotations

import io
import json
import re

from llmtamp.algorithms.api import solve
from llmtamp.cli import main
from llmtamp.examples.pick_place_1d import make_problem
from llmtamp.progress import ProgressLines
from llmtamp.records import RunRecord

LINE = re.compile(r"^Iteration: (\d+) \| Complexity: \d+ \| Skeletons: \d+ \| Planner calls: \d+ \| "
                  r"Stream calls: \d+ \| Elapsed: [\d.]+ s$")


def test_solve_progress_prints_one_line_per_iteration_on_stderr(capsys):
    assert main(["solve", "packing-3", "-v", "--time-limit", "60", "--json"]) == 0
    out, err = capsys.readouterr()
    row = json.loads(out)  # stdout stays the JSON record
    lines = [line for line in err.splitlines() if line.startswith("Iteration:")]
    assert lines and all(LINE.match(line) for line in lines), err
    assert [int(LINE.match(line).group(1)) for line in lines] == list(range(1, row["iterations"] + 1))
    assert f"Done: solved | Iterations: {row['iterations']} | Planner calls: {row['planner_calls']}" in err


def test_solve_without_progress_prints_no_iteration_lines(capsys):
    assert main(["solve", "packing-3", "--time-limit", "60"]) == 0
    out, err = capsys.readouterr()
    assert "Iteration:" not in out + err and out.startswith("adaptive on packing-3 (seed 0): solved")


def test_progress_lines_on_the_python_api():
    buf = io.StringIO()
    solution = solve(make_problem(3), algorithm="adaptive", max_time=60, progress=ProgressLines(stream=buf))
    assert solution.plan is not None
    lines = buf.getvalue().splitlines()
    assert lines and all(LINE.match(line) for line in lines) and lines[0].startswith("Iteration: 1 |")


def test_heartbeat_after_a_quiet_spell_names_the_llm_calls():
    now = [0.0]
    buf = io.StringIO()
    lines = ProgressLines(stream=buf, heartbeat_s=10, uses_llm=True, clock=lambda: now[0])
    record = RunRecord(llm_calls=2, run_time_s=1.5)
    record.counters["tokens_pddl_input"] = 1200
    record.counters["tokens_pddl_output"] = 34
    lines({"iterations": 1, "complexity": 0, "planner_calls": 1}, record)
    assert buf.getvalue().splitlines()[-1].endswith("LLM calls: 2 | Tokens: 1,234 | Elapsed: 1.50 s")
    now[0] = 9.0
    lines.tick()  # 9 s of quiet: no heartbeat yet
    assert len(buf.getvalue().splitlines()) == 1
    now[0] = 25.0
    lines.tick()
    beat = buf.getvalue().splitlines()[-1]
    assert beat.startswith("... still working in iteration 1: 25 s without a new iteration, elapsed 26.5 s")
    assert "LLM calls so far: 2" in beat
    lines.tick()  # the heartbeat itself restarts the quiet spell
    assert len(buf.getvalue().splitlines()) == 2
    lines({"iterations": 1, "complexity": 0, "planner_calls": 2}, record)  # same iteration: no new line
    assert len(buf.getvalue().splitlines()) == 2
