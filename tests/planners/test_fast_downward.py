"""Fast Downward end to end: real planner runs, every plan re-checked by our validator, classified outcomes."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import random
import resource
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import pytest

from llmtamp.errors import PlanningError
from llmtamp.pddl import Param, parse_problem
from llmtamp.pddl.files import load_domain, load_problem
from llmtamp.pddl.validate import validate_plan
from llmtamp.planners import FastDownwardPlanner
from llmtamp.planners.translator import fd_bin_dir

CORPUS = Path(__file__).parents[1] / "pddl" / "corpus"
ENTRIES = json.loads((CORPUS / "index.json").read_text())["problems"]


def _entry(problem_file: str) -> dict:
    return next(e for e in ENTRIES if e["problem"] == problem_file)


def _load(entry: dict):
    domain = load_domain(CORPUS / entry["domain"])
    return domain, load_problem(CORPUS / entry["problem"], domain)


@pytest.fixture(scope="module")
def planner():
    fd = FastDownwardPlanner()
    yield fd
    fd.close()


@pytest.mark.parametrize("entry", ENTRIES, ids=lambda e: e["problem"])
def test_corpus_plans_validate_with_the_reported_cost(planner, entry):
    domain, problem = _load(entry)
    result = planner.solve(domain, problem, time_limit=30)
    if not entry["solvable"]:
        assert (result.outcome, result.plan, result.cost) == ("unsolvable", None, None)
        return
    assert result.outcome == "solved", result.message
    check = validate_plan(domain, problem, result.plan)
    assert check.valid, check.message
    assert check.cost == pytest.approx(result.cost)
    assert result.time_s >= result.translate_s > 0 and result.search_s > 0


def _blocks_problem(domain, n: int, rng: random.Random):
    """Random blocksworld: initial and goal states are random sets of towers over n blocks."""
    blocks = [f"b{i}" for i in range(n)]

    def towers():
        order = rng.sample(blocks, n)
        cuts = sorted(rng.sample(range(1, n), rng.randint(0, n - 1)))
        return [order[a:b] for a, b in zip([0] + cuts, cuts + [n])]

    init = ["(handempty)"] + [f"(block {b})" for b in blocks]
    for tower in towers():
        init.append(f"(ontable {tower[0]})")
        init += [f"(on {top} {below})" for below, top in zip(tower, tower[1:])]
    goal = [f"(on {top} {below})" for tower in towers() for below, top in zip(tower, tower[1:])]
    goal.append(f"(above {blocks[-1]} {blocks[0]})" if rng.random() < 0.5 else f"(clear {blocks[0]})")
    text = (f"(define (problem random) (:domain blocks-derived) (:objects {' '.join(blocks)})"
            f" (:init {' '.join(init)}) (:goal (and {' '.join(goal)})))")
    return parse_problem(text, domain)


def test_random_blocksworld_cross_check(planner):
    """FD and our validator agree on random instances: FD's plan is valid and costs what FD says."""
    domain = load_domain(CORPUS / "blocks_axioms_domain.pddl")
    rng = random.Random(7)
    for n in (3, 3, 4, 4, 5, 5, 6, 7):
        problem = _blocks_problem(domain, n, rng)
        result = planner.solve(domain, problem, time_limit=30)
        assert result.outcome == "solved", result.message
        check = validate_plan(domain, problem, result.plan)
        assert check.valid, (check.message, result.plan)
        assert check.cost == result.cost == len(result.plan)


def test_random_road_networks_cost_cross_check(planner):
    """Costs from numeric facts: FD's reported cost equals the validator's sum, fractional lengths included."""
    domain = load_domain(CORPUS / "roads_costs_domain.pddl")
    rng = random.Random(3)
    for _ in range(4):
        places = [f"l{i}" for i in range(6)]
        chain = list(zip(places, places[1:]))
        roads = set(chain) | {(b, a) for a, b in chain} | {
            (rng.choice(places), rng.choice(places)) for _ in range(6)}
        roads = {(a, b) for a, b in roads if a != b}
        facts = [f"(at {places[0]})", f"(fuel-station {rng.choice(places)})", "(= (total-cost) 0)"]
        for a, b in sorted(roads):
            facts += [f"(road {a} {b})", f"(= (road-length {a} {b}) {rng.choice([0.5, 1, 1.25, 3, 7])})"]
        text = (f"(define (problem r) (:domain roads-costs) (:objects {' '.join(places)}) (:init {' '.join(facts)})"
                f" (:goal (and (at {places[-1]}) (visited {places[2]}))) (:metric minimize (total-cost)))")
        problem = parse_problem(text, domain)
        result = planner.solve(domain, problem, time_limit=30)
        assert result.outcome == "solved", result.message
        check = validate_plan(domain, problem, result.plan)
        assert check.valid and check.cost == pytest.approx(result.cost)


def test_optimal_search_and_cost_bound():
    roads = _entry("roads_costs_p1.pddl")
    domain, problem = _load(roads)  # roads p1: the cheapest plan (8) is longer than the shortest (50)
    optimal = FastDownwardPlanner(search="astar(lmcut(), bound={bound})")
    try:
        for entry in (e for e in ENTRIES if "optimal_cost" in e):
            result = optimal.solve(*_load(entry), time_limit=30)
            assert (result.outcome, result.cost) == ("solved", entry["optimal_cost"]), entry["problem"]
        assert optimal.solve(domain, problem, time_limit=30, max_cost=7.5).outcome == "unsolvable"
        assert optimal.solve(domain, problem, time_limit=30, max_cost=8.5).cost == 8
    finally:
        optimal.close()


def test_tiny_time_limit_on_a_hard_problem_times_out_and_the_planner_recovers():
    domain = load_domain(CORPUS / "blocks_axioms_domain.pddl")
    hard = _blocks_problem(domain, 12, random.Random(1))
    blind = FastDownwardPlanner(search="astar(blind())")
    try:
        assert blind.solve(domain, hard, time_limit=0.001).outcome == "timeout"  # during translation
        result = blind.solve(domain, hard, time_limit=1.0)  # during search (or translation on a slow machine)
        assert result.outcome == "timeout" and result.plan is None
        easy = load_problem(CORPUS / "blocks_axioms_p3.pddl", domain)
        assert blind.solve(domain, easy, time_limit=30).outcome == "solved"
    finally:
        blind.close()


def test_broken_search_string_is_an_error_with_fds_message():
    domain, problem = _load(_entry("blocks_axioms_p3.pddl"))
    broken = FastDownwardPlanner(search="lazy_greedy([ff(]), bound={bound})")
    unknown = FastDownwardPlanner(search="astar(no_such_heuristic())")
    try:
        result = broken.solve(domain, problem, time_limit=30)
        assert result.outcome == "error" and "Unexpected token" in result.message
        result = unknown.solve(domain, problem, time_limit=30)
        assert result.outcome == "error" and "no_such_heuristic" in result.message
    finally:
        broken.close()
        unknown.close()


def test_an_empty_search_string_is_refused():
    with pytest.raises(PlanningError, match="search string is empty"):
        FastDownwardPlanner(search=" ")


def test_anytime_search_returns_the_last_plan():
    domain, problem = _load(_entry("blocks_axioms_p6.pddl"))
    anytime = FastDownwardPlanner(search="iterated([lazy_greedy([ff()]), lazy_wastar([ff()], w=2)], bound={bound})")
    try:
        result = anytime.solve(domain, problem, time_limit=30)
        assert result.outcome == "solved"
        assert validate_plan(domain, problem, result.plan).cost == result.cost
    finally:
        anytime.close()


def test_ground_actions_are_reported_on_request(planner):
    domain, problem = _load(_entry("blocks_axioms_p3.pddl"))
    result = planner.solve(domain, problem, time_limit=30, want_ground_actions=True)
    assert "pickup b" in result.ground_actions and "unstack c a" in result.ground_actions
    assert not planner.solve(domain, problem, time_limit=30).ground_actions


def _solve_corpus_in_child(index: int) -> list[tuple[str, bool]]:
    fd = FastDownwardPlanner()
    out = []
    try:
        for entry in ENTRIES[index % 2 :: 2]:
            domain, problem = _load(entry)
            result = fd.solve(domain, problem, time_limit=60)
            valid = result.solved and validate_plan(domain, problem, result.plan).valid
            out.append((result.outcome, valid))
    finally:
        fd.close()
    return out


def test_safe_from_many_processes_at_once():
    with ProcessPoolExecutor(4, mp_context=get_context("spawn")) as pool:
        results = list(pool.map(_solve_corpus_in_child, range(4)))
    for index, outcomes in enumerate(results):
        expected = [("solved", True) if e["solvable"] else ("unsolvable", False) for e in ENTRIES[index % 2 :: 2]]
        assert outcomes == expected


def test_safe_from_many_threads_at_once():
    domain, problem = _load(_entry("blocks_axioms_p6.pddl"))
    results = []

    def work():
        fd = FastDownwardPlanner()
        try:
            results.extend(fd.solve(domain, problem, time_limit=60) for _ in range(2))
        finally:
            fd.close()

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 8
    assert all(r.solved and validate_plan(domain, problem, r.plan).valid for r in results)


def test_per_call_directories_are_removed_unless_kept(tmp_path):
    domain, problem = _load(_entry("blocks_axioms_p3.pddl"))
    for keep in (False, True):
        work = tmp_path / str(keep)
        work.mkdir()
        fd = FastDownwardPlanner(work_dir=work, keep_files=keep)
        try:
            assert fd.solve(domain, problem, time_limit=30).solved
            assert fd.solve(domain, problem, time_limit=0.001).outcome == "timeout"
        finally:
            fd.close()
        dirs = list(work.iterdir())
        if keep:
            assert len(dirs) == 2 and any({"domain.pddl", "problem.pddl", "output.sas", "sas_plan"} <= {
                p.name for p in d.iterdir()} for d in dirs)
        else:
            assert dirs == []


def test_random_briefcase_cross_check(planner):
    """Conditional effects, quantified and disjunctive conditions: FD's plans on random instances are valid."""
    domain = load_domain(CORPUS / "briefcase_adl_domain.pddl")
    rng = random.Random(11)
    for _ in range(5):
        places = [f"p{i}" for i in range(4)]
        items = [f"o{i}" for i in range(rng.randint(2, 4))]
        # the key starts with the briefcase and is never part of the goal, so every instance is solvable
        facts = [f"(place {p})" for p in places] + [f"(at-b {places[0]})", "(key k)", "(item k)", f"(at k {places[0]})"]
        facts += [f"(road {a} {b})" for a, b in zip(places, places[1:])] + [f"(locked {rng.choice(places[1:])})"]
        for o in items:
            facts += [f"(item {o})", f"(at {o} {rng.choice(places)})"] + ([f"(heavy {o})"] if rng.random() < 0.4 else [])
        goal = [f"(at {o} {rng.choice(places)})" for o in rng.sample(items, 2)] + [f"(at-b {rng.choice(places)})"]
        text = (f"(define (problem b) (:domain briefcase-adl) (:objects k {' '.join(places + items)})"
                f" (:init {' '.join(facts)}) (:goal (and {' '.join(goal)} (forall (?o) (not (in ?o))))))")
        problem = parse_problem(text, domain)
        result = planner.solve(domain, problem, time_limit=30)
        assert result.outcome == "solved", result.message
        check = validate_plan(domain, problem, result.plan)
        assert check.valid and check.cost == result.cost, (check.message, result.plan)


def test_translator_rejection_is_an_error_with_its_message_not_a_traceback(planner):
    domain, problem = _load(_entry("logistics_typed_p1.pddl"))
    clash = dataclasses.replace(problem, objects=problem.objects + (Param("hub", "depot"),))  # the parser refuses this
    result = planner.solve(domain, clash, time_limit=30)
    assert result.outcome == "error" and "duplicate objects: hub" in result.message
    assert "Traceback" not in result.message
    assert planner.solve(domain, problem, time_limit=30).solved  # the warm translator survives


def test_works_in_a_process_with_many_open_files():
    """Descriptors above 1023 (a busy worker process) must not break waiting on the translator."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard != resource.RLIM_INFINITY and hard < 1200:
        pytest.skip("cannot open enough files here")
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, 1200), hard))
    held = [os.open(os.devnull, os.O_RDONLY) for _ in range(1100)]
    fd = FastDownwardPlanner()
    try:
        domain, problem = _load(_entry("blocks_axioms_p3.pddl"))
        assert fd.solve(domain, problem, time_limit=30).solved
        assert fd.solve(domain, problem, time_limit=0.001).outcome == "timeout"
    finally:
        fd.close()
        for h in held:
            os.close(h)
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))


def test_warm_translator_output_equals_a_fresh_translator(tmp_path):
    """The warm process keeps no state between tasks: its SAS files match a cold translator run byte for byte."""
    names = ["blocks_axioms_p6.pddl", "roads_costs_p2.pddl", "briefcase_adl_p1.pddl"]
    work = tmp_path / "work"
    work.mkdir()
    fd = FastDownwardPlanner(work_dir=work, keep_files=True)
    try:
        for name in names * 2:
            assert fd.solve(*_load(_entry(name)), time_limit=30).solved
    finally:
        fd.close()
    by_task: dict[str, list[Path]] = {}
    for run in work.iterdir():
        by_task.setdefault((run / "problem.pddl").read_text(), []).append(run)
    assert sorted(len(v) for v in by_task.values()) == [2, 2, 2]
    env = dict(os.environ, PYTHONPATH=str(fd_bin_dir()))
    cold = tmp_path / "cold.sas"
    for first, second in by_task.values():
        subprocess.run([sys.executable, "-m", "fast_downward.translate", str(first / "domain.pddl"),
                        str(first / "problem.pddl"), "--sas-file", str(cold)], env=env, capture_output=True, check=True)
        assert (first / "output.sas").read_text() == (second / "output.sas").read_text() == cold.read_text()


def test_call_dirs_of_killed_processes_are_swept(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    old = time.time() - 3600
    stale, fresh, alive = (tmp_path / f"llmtamp-fd-{dead.pid}-a", tmp_path / f"llmtamp-fd-{dead.pid}-b",
                           tmp_path / f"llmtamp-fd-{os.getpid()}-c")
    for path in (stale, fresh, alive):
        path.mkdir()
        (path / "output.sas").write_text("begin_version\n")
    for path in (stale, alive):
        os.utime(path, (old, old))
    FastDownwardPlanner(work_dir=tmp_path).close()
    assert not stale.exists() and fresh.exists() and alive.exists()


def test_the_call_dir_of_a_process_killed_mid_call_is_swept_at_the_next_start(tmp_path):
    """Fresh dirs of killed processes piled up in /dev/shm for ten minutes (the age guard) after each kill; a dir
    whose .busy lock is free is known abandoned at once, and one whose lock is held (a live process, in this pid
    namespace or another) stays."""
    holder = ("import sys, time; from pathlib import Path; from llmtamp.planners.fast_downward import _hold_call_dir;"
              " d = Path(sys.argv[1]); d.mkdir(); _hold_call_dir(d); (d / 'output.sas').write_text('x');"
              " print('held', flush=True); time.sleep(600)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    killed = subprocess.Popen([sys.executable, "-c", holder, str(tmp_path / "placeholder")], env=env,
                              stdout=subprocess.PIPE, text=True)
    assert killed.stdout.readline() == "held\n"
    call_dir = tmp_path / f"llmtamp-fd-{killed.pid}-x"
    (tmp_path / "placeholder").rename(call_dir)  # the name a planner in that process would have given it
    os.kill(killed.pid, signal.SIGKILL)
    killed.wait()
    other = tmp_path / f"llmtamp-fd-{killed.pid}-y"  # same dead pid, but its lock is held: a live owner elsewhere
    other.mkdir()
    from llmtamp.planners.fast_downward import _hold_call_dir
    held = _hold_call_dir(other)
    try:
        FastDownwardPlanner(work_dir=tmp_path).close()
        assert not call_dir.exists() and other.exists()
    finally:
        os.close(held)



_SWITCH = """(define (domain switch) (:requirements :strips :conditional-effects :negative-preconditions)
  (:predicates (on ?x) (off ?x) (linked ?x ?y) (match) (spare) (lit ?x))
  (:action flip :parameters (?x ?y) :precondition (and (on ?x) (linked ?x ?y) (off ?y))
    :effect (and (on ?y) (not (off ?y)) (not (on ?x)) (off ?x)))
  (:action light :parameters (?x) :precondition (match)
    :effect (and (lit ?x) (when (not (spare)) (not (match))))))"""


def test_a_task_the_translator_proves_unsolvable_skips_the_search(planner):
    from llmtamp.pddl import parse_domain

    domain = parse_domain(_SWITCH)
    # b is linked to nothing: the goal is not even relaxed reachable, which the translator proves (asked, without
    # the in-process test that would prove it first)
    unreachable = parse_problem("(define (problem p) (:domain switch) (:objects a b c) "
                                "(:init (on a) (off b) (off c) (linked a c)) (:goal (on b)))", domain)
    translator_only = FastDownwardPlanner(relaxed_precheck=False)
    try:
        result = translator_only.solve(domain, unreachable, time_limit=30)
    finally:
        translator_only.close()
    assert (result.outcome, result.plan, result.search_s) == ("unsolvable", None, 0.0)
    assert "translator proved the task unsolvable: no relaxed solution" in result.message.lower()
    # relaxed reachable, and no invariant rules it out (the match goes out under a condition), but one match
    # lights one thing: the search proves it
    one_match = parse_problem("(define (problem p) (:domain switch) (:objects a b) (:init (match)) "
                              "(:goal (and (lit a) (lit b))))", domain)
    result = planner.solve(domain, one_match, time_limit=30)
    assert result.outcome == "unsolvable" and result.search_s > 0, result


def test_a_relaxed_unreachable_goal_is_proved_before_fast_downward(planner, monkeypatch):
    from llmtamp.pddl import parse_domain
    from llmtamp.planners.fast_downward import RELAXED_UNREACHABLE

    domain = parse_domain(_SWITCH)
    unreachable = parse_problem("(define (problem p) (:domain switch) (:objects a b c) "
                                "(:init (on a) (off b) (off c) (linked a c)) (:goal (on b)))", domain)
    reachable = parse_problem("(define (problem p) (:domain switch) (:objects a b) (:init (on a) (off b) "
                              "(linked a b)) (:goal (on b)))", domain)

    def no_translator(*args, **kwargs):
        raise AssertionError("the translator was asked")

    monkeypatch.setattr(planner._worker, "translate", no_translator)
    result = planner.solve(domain, unreachable, time_limit=30)
    assert (result.outcome, result.plan, result.search_s, result.message) == ("unsolvable", None, 0.0,
                                                                              RELAXED_UNREACHABLE)
    monkeypatch.undo()
    assert planner.solve(domain, reachable, time_limit=30).solved


def test_the_search_starts_while_the_worker_translates_and_a_failed_start_leaves_no_stale_reply(monkeypatch):
    from llmtamp.pddl import parse_domain

    domain = parse_domain(_SWITCH)
    reachable = parse_problem("(define (problem p) (:domain switch) (:objects a b) (:init (on a) (off b) "
                              "(linked a b)) (:goal (on b)))", domain)
    fd = FastDownwardPlanner()
    try:
        order: list[str] = []
        send, start_search = fd._worker.send, fd._start_search
        monkeypatch.setattr(fd._worker, "send", lambda *a: order.append("send") or send(*a))
        monkeypatch.setattr(fd, "_start_search", lambda *a: order.append("search") or start_search(*a))
        assert fd.solve(domain, reachable, time_limit=30).solved
        assert order == ["send", "search"]  # the request first: the search's start-up is off the critical path

        def no_search(*args):
            raise OSError("no search binary")

        monkeypatch.setattr(fd, "_start_search", no_search)
        with pytest.raises(OSError):
            fd.solve(domain, reachable, time_limit=30)
        monkeypatch.setattr(fd, "_start_search", start_search)
        result = fd.solve(domain, reachable, time_limit=30)  # a fresh worker, not the abandoned task's reply
        assert result.solved and result.plan == [("flip", ("a", "b"))]
    finally:
        fd.close()
