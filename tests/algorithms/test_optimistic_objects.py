"""PDDLStream's optimistic objects (engine.optimistic_objects): shared per stream output, refined per plan.

A shelf problem of ours: three blocks, two regions; a pose sampler per (block, region) feeds a grasp planner
per pose. Under `pddlstream` every pose instance first offers one shared `#o` object, every grasp instance
another, and a plan on them is refined to objects of the instances it used before anything is sampled; under
`unique` every instance has its own from the start.
"""

from __future__ import annotations

import json

import pytest

from llmtamp import solve
from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.algorithms.levels import active_set
from llmtamp.algorithms.run_state import RunState
from llmtamp.errors import ConfigError
from llmtamp.planners import FastDownwardPlanner
from llmtamp.records import RunSpec
from llmtamp.runs import execute
from llmtamp.settings import make_settings
from llmtamp.settings.engine import EngineSettings
from llmtamp.streams import from_fn, from_gen_fn
from llmtamp.streams.info import PartialInputs, StreamInfo, as_stream_info

DOMAIN = """
(define (domain shelves)
  (:requirements :strips)
  (:predicates (Block ?b) (Region ?r) (Pose ?b ?r ?p) (Kin ?b ?p ?g) (Free ?b) (On ?b ?r))
  (:action place
    :parameters (?b ?r ?p ?g)
    :precondition (and (Pose ?b ?r ?p) (Kin ?b ?p ?g) (Free ?b))
    :effect (and (On ?b ?r) (not (Free ?b)))))
"""

STREAMS = """
(define (stream shelves)
  (:stream sample-pose
    :inputs (?b ?r) :domain (and (Block ?b) (Region ?r)) :outputs (?p) :certified (Pose ?b ?r ?p))
  (:stream plan-grasp
    :inputs (?b ?r ?p) :domain (Pose ?b ?r ?p) :outputs (?g) :certified (Kin ?b ?p ?g)))
"""

BLOCKS, REGIONS = ("b1", "b2", "b3"), ("r1", "r2")
GOAL = ("and", ("On", "b1", "r1"), ("On", "b2", "r2"), ("On", "b3", "r1"))


def make_problem() -> PDDLStreamProblem:
    def poses(b, r):
        for i in range(100):
            yield (f"{b}@{r}#{i}",)

    stream_map = {"sample-pose": from_gen_fn(poses), "plan-grasp": from_fn(lambda b, r, p: (f"grasp({p})",))}
    init = [("Block", b) for b in BLOCKS] + [("Region", r) for r in REGIONS] + [("Free", b) for b in BLOCKS]
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, GOAL)


def _objects(mode: str, info: dict | None = None, limit: int = 2) -> list[str]:
    """The optimistic objects of the task at `limit`, before any plan."""
    state = RunState(make_problem(), planner=FastDownwardPlanner(), stream_info=info,
                     engine=EngineSettings(optimistic_objects=mode))
    for k in range(limit + 1):
        state.facts.expand(k)
    active = active_set(state.facts, limit)
    return sorted({a for f in active.complexity for a in f[1:] if a.startswith("#")})


def test_pddlstream_shares_one_object_per_stream_output():
    assert _objects("pddlstream") == ["#o0", "#o1"]  # all six poses one object, all six grasps another
    assert len(_objects("unique")) == 12  # one per instance: 6 poses, 6 grasps


def test_partial_inputs_share_per_selected_input():
    per_region = _objects("pddlstream", {"sample-pose": StreamInfo(opt_gen_fn=PartialInputs("?r"))})
    assert len([o for o in per_region if o.startswith("#o")]) == 2 + 1  # a pose per region, one shared grasp
    unique = _objects("pddlstream", {"sample-pose": StreamInfo(opt_gen_fn=PartialInputs(unique=True))})
    assert sorted(o[:2] for o in unique) == ["#o"] + ["#p"] * 6  # own poses; the grasps still share
    # a PDDLStream info object's PartialInputs (duck-typed) reads the same
    class _Partial:
        def __init__(self):
            self.inputs, self.unique, self.test = ("?r",), False, lambda *a: True
    class _Info:
        def __init__(self):
            self.p_success, self.overhead, self.opt_gen_fn = None, None, _Partial()
    assert as_stream_info("sample-pose", _Info()).opt_gen_fn == PartialInputs("?r")


def test_a_custom_opt_gen_fn_names_shared_objects_by_value():
    same = {"sample-pose": StreamInfo(opt_gen_fn=lambda b, r: iter([[("somewhere",)]]))}
    assert _objects("pddlstream", same, limit=1) == ["#o0"]
    by_region = {"sample-pose": StreamInfo(opt_gen_fn=lambda b, r: iter([[(r,)], [("anywhere",)]]))}
    assert len(_objects("pddlstream", by_region, limit=1)) == 3  # r1, r2, anywhere: two results per instance
    assert len(_objects("unique", by_region, limit=1)) == 12  # each of the two its own per instance


@pytest.mark.parametrize("mode", ["pddlstream", "unique"])
def test_a_custom_optimistic_value_is_what_later_instances_on_it_receive(mode):
    """PDDLStream passes an optimistic object's opt_gen_fn value to the opt_gen_fns of instances on it (its
    discrete_belief example computes optimistic beliefs from optimistic beliefs)."""
    seen: list[object] = []

    def grasp_opt(b, r, p):
        seen.append(p)
        yield [(f"grasp-near({p})",)]

    info = {"sample-pose": StreamInfo(opt_gen_fn=lambda b, r: iter([[(f"{b}-somewhere-in-{r}",)]])),
            "plan-grasp": StreamInfo(opt_gen_fn=grasp_opt)}
    s = solve(make_problem(), algorithm="adaptive", max_time=30, stream_info=info,
              settings=EngineSettings(optimistic_objects=mode))  # type: ignore[arg-type]
    assert s.solved and s.stats["stream_errors"] == 0
    assert seen and all(isinstance(p, str) and "-somewhere-in-" in p for p in seen)


@pytest.mark.parametrize("algorithm", ["adaptive", "bilevel", "focused"])
@pytest.mark.parametrize("mode", ["pddlstream", "unique"])
def test_both_positions_solve_and_only_pddlstream_refines(algorithm, mode, tmp_path):
    log = tmp_path / "events.jsonl"
    s = solve(make_problem(), algorithm=algorithm, max_time=60, seed=0, optimistic_objects=mode, event_log=str(log))
    assert s.solved, s.reason
    assert sorted(args[:2] for _, args in s.plan) == [("b1", "r1"), ("b2", "r2"), ("b3", "r1")]
    assert all(not str(v).startswith("#") for _, args in s.plan for v in args)
    events = [json.loads(line) for line in log.read_text().splitlines()]
    first = next(e for e in events if e["event"] == "planner" and e["outcome"] == "solved")  # at limit 2
    if mode == "pddlstream":
        assert s.stats["refinements"] >= 1 and any(e["event"] == "refine" for e in events)
        assert first["objects"] == 3 + 2 + 2  # blocks, regions, one shared pose and one shared grasp
    else:
        assert s.stats["refinements"] == 0 and not any(e["event"] == "refine" for e in events)
        assert first["objects"] == 3 + 2 + 12


def test_a_shared_result_costs_a_planning_round_of_effort():
    state = RunState(make_problem(), planner=FastDownwardPlanner(), engine=EngineSettings(optimistic_objects="pddlstream"))
    state.facts.expand(1)
    r = state.facts.opt_results[0]
    assert r.opt_level == 1 and state.facts.result_effort(r) == pytest.approx(100 + state.task.effort["sample-pose"])
    units = RunState(make_problem(), planner=FastDownwardPlanner(),
                     engine=EngineSettings(optimistic_objects="pddlstream", unit_efforts=True))
    units.facts.expand(1)
    assert units.facts.result_effort(units.facts.opt_results[0]) == 1.0  # unit efforts: every finite effort is 1


def test_profiles_and_bad_values():
    assert make_settings("paper").engine.optimistic_objects == "pddlstream"
    with pytest.raises(ConfigError, match="engine.optimistic_objects"):
        make_settings("llmtamp", {"engine.optimistic_objects": "shared"})
    with pytest.raises(ConfigError, match="not inputs of the stream"):
        solve(make_problem(), max_time=10, stream_info={"sample-pose": StreamInfo(opt_gen_fn=PartialInputs("?q"))})
    with pytest.raises(ConfigError, match="'\\?parameter' names"):
        PartialInputs("r")
    with pytest.raises(ConfigError, match="PartialInputs or a callable"):
        StreamInfo(opt_gen_fn=3)


@pytest.mark.parametrize("planner", ["adaptive", "bilevel"])
def test_the_paper_profile_refines_shared_objects_on_packing(planner):
    """packing-3 under `paper`: every block's pose is one `#o` and its IK conf another, so the first plan needs
    refinement; an IK instance made after the walk offers the shared conf again, and that fact must join (base
    motions to it) at once, or the replan at the same limit found nothing and ADAPTIVE gave up."""
    settings = make_settings("paper", {"engine.balance": "work_units"})
    record = execute(RunSpec(planner=planner, domain="packing-3", seed=0, time_limit_s=60, settings=settings))
    assert record.outcome == "solved", (record.outcome, record.error)
    assert record.planner_calls > 4  # the refinements' replans on top of the four limits of the unique run


def test_an_action_on_a_shared_object_stands_for_the_instances_it_names():
    from llmtamp.algorithms.optimistic import named_by

    poses = [("b1", "r1"), ("b1", "r2"), ("b2", "r1")]  # sample-pose instances offering one shared '#o'
    assert named_by(("place", "b1", "#o0", "r2"), poses) == [1]  # inputs all named: that instance only
    assert named_by(("place", "b1", "#o0"), poses) == [0, 1]  # the region comes from the goal: either of b1's
    assert named_by(("move", "#o0"), poses) == []
