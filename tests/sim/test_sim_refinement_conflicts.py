"""INTEGRATED answers whose placements pass the local checks but cannot be refined together (`p_conflict`): the
calibration takes the rate measured in the reference's chats (sim/data/reference_integrated_refinement.csv), a
long run of answers gives it, and such values fail the engine's collision test, not the sampler's own checks."""

from __future__ import annotations

import csv
import math
import re
from importlib import resources

import pytest
from scipy import stats

from llmtamp.domains.packing import make
from llmtamp.domains.pick_place.instance import streams_of
from llmtamp.domains.pick_place.model import Pose
from llmtamp.sim import calibration
from llmtamp.sim.answer import respond

NAME = "gemini-2.5-flash"
P_MIN = 1e-4  # a correct fit fails a test this strict once in 10,000 draws of the whole run

SYSTEM = """You are a task and motion planner. Domain:
(:action pick :parameters (?o ?p) :precondition (and (atpose ?o ?p) (handempty)) :effect (and (holding ?o) (not (atpose ?o ?p)) (not (handempty))))
(:action place :parameters (?o ?p ?r) :precondition (and (holding ?o) (supported ?o ?p ?r)) :effect (and (atpose ?o ?p) (on ?o ?r) (handempty) (not (holding ?o))))
Answer with the header --Plan--: followed by one action per line, then the header --Poses--: and one line
(#POSE OBJECT SURFACE): (x y z theta) per '#' pose of the plan."""
USER = """Initial state:
(atpose b1 p1)
(atpose b2 p2)
(handempty)
(supported b1 p1 table)
(supported b2 p2 table)
(supported b1 #o2 plate)
(supported b2 #o2 plate)
Goal:
(on b1 plate)
(on b2 plate)
Valid ground action instances (4):
(pick b1 p1)
(pick b2 p2)
(place b1 #o2 plate)
(place b2 #o2 plate)

Computed values:
p1: b1 at x=0.500 y=0.000 z=0.800 yaw=0.00 on table
p2: b2 at x=0.500 y=0.200 z=0.800 yaw=0.00 on table

Values to give:
#o2 = sample-pose(b1 plate): (x y z theta)
#o2 = sample-pose(b2 plate): (x y z theta)
Facts for sample-pose(b1 plate): Surfaces ((lower_x, lower_y), (upper_x, upper_y)):
0: plate ((-0.135, -0.135), (0.135, 0.135))
Object b1 extents (size_x, size_y): (0.070, 0.070)
Facts for sample-pose(b2 plate): Surfaces ((lower_x, lower_y), (upper_x, upper_y)):
0: plate ((-0.135, -0.135), (0.135, 0.135))
Object b2 extents (size_x, size_y): (0.070, 0.070)
"""
_VALUE = re.compile(r"^\(#o2 (b\d) plate\): \(([-\d.]+) ([-\d.]+) [-\d.]+ [-\d.]+\)$", re.MULTILINE)


def _rows() -> list[dict[str, str]]:
    text = resources.files("llmtamp.sim").joinpath("data", calibration.REFINEMENT[NAME]).read_text()
    return list(csv.DictReader(text.splitlines()))


def _placements(text: str) -> dict[str, tuple[float, float]]:
    return {b: (float(x), float(y)) for b, x, y in _VALUE.findall(text.split("--Poses--:", 1)[-1])}


def test_the_cells_take_the_rate_measured_in_the_chats_and_fall_back_where_the_chats_lack_it():
    row = next(r for r in _rows() if (r["base"], r["mode"], r["domain"]) == ("adaptive", "direct", "packing-3"))
    measured = int(row["conflict_placing"]) / int(row["accepted_placing"])
    # the answers that gave the values themselves conflict about as often (a cross-check of the reading)
    assert abs(int(row["conflict"]) / int(row["accepted_with_values"]) - measured) < 0.1
    c = calibration.cell(NAME, "integrated", "direct", "packing-3", "adaptive")
    assert c is not None and c.rates["p_conflict"] == pytest.approx(measured) and 0.5 < measured < 1
    # THINKING chats kept the thoughts only: the value sets the answers left in the next prompt give the rate
    row = next(r for r in _rows() if (r["base"], r["mode"], r["domain"]) == ("bilevel", "thinking", "packing-5"))
    c = calibration.cell(NAME, "integrated", "thinking", "packing-5", "bilevel")
    assert c is not None and c.rates["p_conflict"] == pytest.approx(int(row["value_sets_overlap"]) / int(row["value_sets"]))
    assert calibration.cell(NAME, "integrated", "direct", "rovers-2", "adaptive").rates["p_conflict"] == 0  # type: ignore[union-attr]
    assert calibration.cell(NAME, "pddl", "direct", "packing-3", "adaptive").rates["p_conflict"] == 0  # type: ignore[union-attr]


def test_a_long_run_of_integrated_answers_conflicts_at_the_measured_rate(planners):
    rate = calibration.cell(NAME, "integrated", "direct", "packing-3", "adaptive").rates["p_conflict"]  # type: ignore[union-attr]
    messages = [{"role": "system", "content": SYSTEM}, {"role": "user", "content": USER}]
    n, conflicts = 300, 0
    for seed in range(n):
        got = _placements(respond(f"sim:p_conflict={rate}", "direct", seed, messages, planners).text)
        assert set(got) == {"b1", "b2"}
        assert all(abs(x) <= 0.1 and abs(y) <= 0.1 for x, y in got.values())  # each stays on the plate
        conflicts += got["b1"] == got["b2"]  # one block takes the other's spot
    assert stats.binomtest(conflicts, n, rate).pvalue > P_MIN, (conflicts, n, rate)
    ideal = _placements(respond("sim:ideal", "direct", 0, messages, planners).text)
    assert math.dist(ideal["b1"], ideal["b2"]) >= 0.07  # the ideal model keeps them apart


def test_without_a_second_block_on_the_surface_a_block_takes_a_standing_blocks_spot(planners):
    user = USER.replace("(supported b2 #o2 plate)\n", "").replace("(on b2 plate)\n", "") \
        .replace("(place b2 #o2 plate)\n", "").replace("#o2 = sample-pose(b2 plate): (x y z theta)\n", "")
    user = user.replace("plate", "table").replace("p2: b2 at x=0.500 y=0.200", "p2: b2 at x=0.100 y=0.050")
    user = user.replace("0: table ((-0.135, -0.135), (0.135, 0.135))", "0: table ((-0.3, -0.3), (0.3, 0.3))")
    messages = [{"role": "system", "content": SYSTEM}, {"role": "user", "content": user}]
    text = respond("sim:p_conflict=1", "direct", 0, messages, planners).text
    assert "(#o2 b1 table): (0.1000 0.0500 " in text, text  # b2 stands there and the plan does not move it


def test_conflicting_values_pass_the_samplers_checks_and_fail_the_collision_test():
    inst = make(k=3, seed=0)
    streams = streams_of(inst)
    check = inst.llm_samplers["sample-pose"].check
    (first,) = next(p for p in streams.sample_pose("b1", "plate") if p is not None)
    same = Pose("b2", first.x, first.y, first.z, first.yaw, "plate")  # b2 given b1's spot on the plate
    assert check(("b2", "plate"), (same,)).ok
    assert not streams.cfree_pose_pose("b2", same, "b1", first)
    b3 = inst.scene.initial["b3"]  # b1 where b3 still stands
    onto = Pose("b1", b3.x, b3.y, b3.z, b3.yaw, b3.surface)
    assert check(("b1", b3.surface), (onto,)).ok
    assert not streams.cfree_pose_pose("b1", onto, "b3", b3)
