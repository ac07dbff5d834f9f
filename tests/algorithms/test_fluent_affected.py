"""A fluent stream's failure makes the earlier samples its state's facts name worth resampling (the reference's
compute_affected_downstream reads an instance's fluent facts as inputs too): placing b fails wherever a was
put first, so ADAPTIVE must draw another pose for a, not keep drawing poses for b."""

from __future__ import annotations

import itertools

from llmtamp import PDDLStreamProblem, solve
from llmtamp.algorithms.bindings import Skeleton
from llmtamp.algorithms.stream_plan import Step, StreamPlan
from llmtamp.pddl.model import Atom
from llmtamp.streams import from_fn, from_gen_fn
from llmtamp.streams.definitions import StreamDef

DOMAIN = """
(define (domain line)
  (:predicates (Next ?b ?n) (Pose ?b ?p) (Motion ?b ?p ?t) (Ready ?b) (AtPose ?b ?p))
  (:action place
    :parameters (?b ?p ?t ?n)
    :precondition (and (Next ?b ?n) (Pose ?b ?p) (Motion ?b ?p ?t) (Ready ?b))
    :effect (and (AtPose ?b ?p) (not (Ready ?b)) (Ready ?n))))
"""

STREAMS = """
(define (stream line)
  (:stream sample-pose :inputs (?b ?n) :domain (Next ?b ?n) :outputs (?p) :certified (Pose ?b ?p))
  (:stream motion :inputs (?b ?p) :domain (Pose ?b ?p) :fluents (AtPose) :outputs (?t)
    :certified (Motion ?b ?p ?t)))
"""


def _problem(calls: dict) -> PDDLStreamProblem:
    """a's first pose, a0, leaves b no room: every motion of b in a state where a sits at a0 fails."""

    def poses(block, _next):
        for i in itertools.count():
            yield (f"{block}{i}",)

    def motion(block, pose, fluents=()):
        calls[block] = calls.get(block, 0) + 1
        blocked = any(f[0].lower() == "atpose" and f[2] == "a0" for f in fluents)
        return None if blocked else (f"t-{pose}",)

    return PDDLStreamProblem(
        DOMAIN, STREAMS, {"sample-pose": from_gen_fn(poses), "motion": from_fn(motion)},
        init=[("Next", "a", "b"), ("Next", "b", "done"), ("Ready", "a")], goal=("Ready", "done"))


def test_adaptive_resamples_the_placement_that_blocks_a_fluent_motion():
    calls: dict = {}
    s = solve(_problem(calls), algorithm="adaptive", max_time=30)
    assert s.solved, s.reason
    placed = dict((args[0], args[1]) for name, args in s.plan if name == "place")
    assert placed["a"] != "a0"
    # one failed motion of b with a at a0 is enough to resample a's pose (before: b's poses, one by one)
    assert calls["b"] <= 3, calls


def test_skeleton_counts_fluent_fact_objects_as_dependencies():
    pose = StreamDef("sample-pose", "stream", ("?b",), (Atom("B", ("?b",)),), ("?p",), (Atom("Pose", ("?b", "?p")),))
    motion = StreamDef("motion", "stream", ("?b", "?p"), (Atom("Pose", ("?b", "?p")),), ("?t",),
                       (Atom("Motion", ("?b", "?p", "?t")),), fluents=("AtPose",))
    steps = [Step(pose, ("a",), ("#pa",)), Step(pose, ("b",), ("#pb",)),
             Step(motion, ("b", "#pb"), ("#t",), fluent_facts=(("AtPose", "a", "#pa"),))]
    sk = Skeleton(StreamPlan(steps, [], {}), 0, 0.0)
    assert sk.affected == [{0, 2}, {1, 2}, {2}]
    assert sk.incoming == [[], [], [1]]  # the complexity still rests on the inputs alone, as the reference's
