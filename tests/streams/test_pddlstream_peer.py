"""The side-by-side runner of benchmarks/pddlstream_examples.py --peer, without a PDDLStream tree.

A fake checkout (tmp_path) stands in for PDDLStream: an `examples/blocksworld/run.py` with a one-action problem
and a `pddlstream/algorithms/meta.py` whose solve returns a fixed plan, plus empty Fast Downward files where
PDDLStream looks for them. Nothing here needs the real peer tree.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import namedtuple
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from pddlstream_peer import (  # noqa: E402
    certificate_facts,
    fd_problem,
    parse_peer_output,
    plan_steps,
    result_line,
)
from pddlstream_replay import StreamStep  # noqa: E402

DOMAIN = """(define (domain toy)
  (:predicates (Clear ?x) (Held ?x))
  (:action pick :parameters (?x) :precondition (Clear ?x) :effect (and (Held ?x) (not (Clear ?x)))))
"""

RUN_PY = f'''
DOMAIN = """{DOMAIN}"""

def get_problem():
    return (DOMAIN, {{}}, None, {{}}, [("Clear", "a")], ("Held", "a"))
'''

META_PY = '''
from collections import namedtuple
Action = namedtuple("Action", ["name", "args"])
Certificate = namedtuple("Certificate", ["all_facts", "preimage_facts"])
CALLS = []

def solve(problem, algorithm="adaptive", stream_info={}, max_time=float("inf"), verbose=True, **kwargs):
    print("PDDLStream-style chatter on stdout")
    CALLS.append(algorithm)
    plan = [Action("pick", ("a",))] if PLAN == "good" else [Action("pick", ("b",))]
    return plan, 1.0, Certificate(all_facts=[], preimage_facts=[])
'''


def _checkout(tmp_path: Path, plan: str = "good", fd: bool = True) -> Path:
    root = tmp_path / "pddlstream"
    (root / "examples" / "blocksworld").mkdir(parents=True)
    for pkg in ("examples", "examples/blocksworld"):
        (root / pkg / "__init__.py").write_text("")
    (root / "examples" / "blocksworld" / "run.py").write_text(RUN_PY)
    alg = root / "pddlstream" / "algorithms"
    alg.mkdir(parents=True)
    (root / "pddlstream" / "__init__.py").write_text("")
    (alg / "__init__.py").write_text("")
    (alg / "meta.py").write_text(f"PLAN = {plan!r}\n" + META_PY)
    if fd:
        bin_dir = root / "downward" / "builds" / "release" / "bin"
        (bin_dir / "translate").mkdir(parents=True)
        (bin_dir / "downward").write_text("")
        (bin_dir / "translate" / "translate.py").write_text("")
    return root


def _run_peer(checkout: Path, *extra: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([sys.executable, str(ROOT / "benchmarks" / "pddlstream_peer.py"), "--pddlstream",
                           str(checkout), "--case", "blocksworld", "--no-warmup", *extra],
                          capture_output=True, text=True, env=env, timeout=120)


def test_the_result_is_the_last_marked_json_line():
    out = "\n".join(["chatter", '{"not": "ours"}', result_line(case="a", seconds=1.5), "{broken", ""])
    assert parse_peer_output(out) == {"peer": 1, "case": "a", "seconds": 1.5}
    assert parse_peer_output("no json at all\n") is None
    assert parse_peer_output('{"peer": 2}') is None


def test_plans_and_certificates_of_pddlstream_are_converted():
    Action = namedtuple("Action", ["name", "args"])
    assert plan_steps([Action("move", [1, 2]), ("pick", ("a",))]) == [("move", (1, 2)), ("pick", ("a",))]
    Certificate = namedtuple("Certificate", ["all_facts", "preimage_facts"])
    assert certificate_facts(Certificate([("at", 1)], [])) == [("at", 1)]
    assert certificate_facts(Certificate([("at", 1), ("at", 3)], [("at", 3)])) == [("at", 3)]
    assert certificate_facts([("at", 2)]) == [("at", 2)]
    assert certificate_facts(None) == []


def test_deferred_stream_and_function_actions_become_stream_steps():
    Action = namedtuple("Action", ["name", "args"])
    StreamAction = namedtuple("StreamAction", ["name", "inputs", "outputs"])
    FunctionAction = namedtuple("FunctionAction", ["name", "inputs"])
    plan = [StreamAction("motion", (0, 8), ("#t0",)), Action("move", (0, "#t0", 8)), FunctionAction("Dist", (0, 8))]
    assert plan_steps(plan) == [StreamStep("motion", (0, 8), ("#t0",)), ("move", (0, "#t0", 8)),
                                StreamStep("Dist", (0, 8))]
    Opt = namedtuple("Opt", ["instance", "output"])
    facts = [("motion", 0, Opt(1, "?t"), 8), ("conf", 8)]
    assert certificate_facts(facts, (Opt,)) == [("conf", 8)]


def test_a_tree_without_algorithms_or_fast_downward_is_named(tmp_path):
    (tmp_path / "empty").mkdir()
    assert "algorithms" in (fd_problem(tmp_path / "empty") or "")
    no_fd = _checkout(tmp_path, fd=False)
    assert "Fast Downward" in (fd_problem(no_fd) or "")
    (tmp_path / "b").mkdir()
    assert fd_problem(_checkout(tmp_path / "b")) is None


def test_the_peer_process_times_replays_and_reports_one_line(tmp_path):
    proc = _run_peer(_checkout(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.strip().splitlines()) == 1  # PDDLStream's prints went to stderr
    result = json.loads(proc.stdout)
    assert result["status"] == "solved" and result["plan_length"] == 1 and result["valid"] is True
    assert result["seconds"] >= 0 and result["cost"] == 1.0
    assert "chatter" in proc.stderr


def test_the_peer_process_reports_a_plan_the_replay_rejects(tmp_path):
    result = parse_peer_output(_run_peer(_checkout(tmp_path, plan="bad")).stdout)
    assert result is not None and result["solved"] and result["valid"] is False


def test_the_peer_process_refuses_a_tree_it_cannot_run(tmp_path):
    proc = _run_peer(_checkout(tmp_path, fd=False))
    assert proc.returncode == 2
    result = parse_peer_output(proc.stdout)
    assert result is not None and result["status"].startswith("no peer")


def test_the_harness_refuses_peer_cleanly_without_a_usable_tree(tmp_path, capsys):
    import pddlstream_examples

    no_fd = _checkout(tmp_path, fd=False)
    assert pddlstream_examples.main(["--pddlstream", str(no_fd), "--peer", "--no-record"]) == 2
    assert "cannot run PDDLStream side by side" in capsys.readouterr().err
    (tmp_path / "b").mkdir()
    ok = _checkout(tmp_path / "b")
    assert pddlstream_examples.main(["--pddlstream", str(ok), "--peer", "--algorithms", "focused",
                                     "--no-record"]) == 2
    assert "include adaptive" in capsys.readouterr().err
