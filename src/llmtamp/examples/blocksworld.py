"""A discrete blocksworld whose static facts come from streams, and an infeasible variant.

Nothing static about blocks is given in `init` except that they are blocks: which block may go on which
(`Stackable`, a test on the blocks' sizes) and where on the table a block may stand (`Spot`/`Placeable`, a
finite generator of table spots) are certified by streams. The stream space is finite (a finite spot list,
one-shot tests), so INCREMENTAL can enumerate it and an unreachable goal must end as "gave up".
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams import from_gen_fn, from_test

DOMAIN = """
(define (domain stream-blocksworld)
  (:requirements :strips :derived-predicates :negative-preconditions)
  (:predicates (Block ?b) (Spot ?s) (Placeable ?b ?s) (Stackable ?a ?b)
               (On ?a ?b) (OnSpot ?b ?s) (Clear ?b) (HandEmpty) (Holding ?b) (Occupied ?s))
  (:derived (Occupied ?s) (exists (?b) (OnSpot ?b ?s)))
  (:action pick-spot
    :parameters (?b ?s)
    :precondition (and (Block ?b) (OnSpot ?b ?s) (Clear ?b) (HandEmpty))
    :effect (and (Holding ?b) (not (OnSpot ?b ?s)) (not (Clear ?b)) (not (HandEmpty))))
  (:action place-spot
    :parameters (?b ?s)
    :precondition (and (Placeable ?b ?s) (Holding ?b) (not (Occupied ?s)))
    :effect (and (OnSpot ?b ?s) (Clear ?b) (HandEmpty) (not (Holding ?b))))
  (:action unstack
    :parameters (?a ?b)
    :precondition (and (Block ?a) (Block ?b) (On ?a ?b) (Clear ?a) (HandEmpty))
    :effect (and (Holding ?a) (Clear ?b) (not (On ?a ?b)) (not (Clear ?a)) (not (HandEmpty))))
  (:action stack
    :parameters (?a ?b)
    :precondition (and (Stackable ?a ?b) (Holding ?a) (Clear ?b))
    :effect (and (On ?a ?b) (Clear ?a) (HandEmpty) (not (Holding ?a)) (not (Clear ?b)))))
"""

STREAMS = """
(define (stream stream-blocksworld)
  (:stream find-spot
    :inputs (?b) :domain (Block ?b)
    :outputs (?s) :certified (and (Spot ?s) (Placeable ?b ?s)))
  (:stream test-stackable
    :inputs (?a ?b) :domain (and (Block ?a) (Block ?b))
    :certified (Stackable ?a ?b)))
"""


def _problem(sizes: dict[str, int], tower: list[str], goal: tuple, spots: int) -> PDDLStreamProblem:
    """`tower` is the initial stack, bottom first, standing on spot `s0`; the other blocks stand on their own spots."""
    names = [f"s{i}" for i in range(spots)]

    def find_spot(block: str) -> Iterator[tuple[str]]:
        yield from ((s,) for s in names)  # finite: the generator is exhausted after the last spot

    def stackable(a: str, b: str) -> bool:
        return a != b and sizes[a] < sizes[b]

    init: list[tuple] = [("HandEmpty",)]
    loose = [b for b in sizes if b not in tower]
    for b in sizes:
        init.append(("Block", b))
    if tower:
        init.append(("OnSpot", tower[0], names[0]))
        init += [("On", upper, lower) for lower, upper in itertools.pairwise(tower)]
        init.append(("Clear", tower[-1]))
    for i, b in enumerate(loose, start=1 if tower else 0):
        init += [("OnSpot", b, names[i]), ("Clear", b)]
    stream_map = {"find-spot": from_gen_fn(find_spot), "test-stackable": from_test(stackable)}
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, goal)


def make_problem(n: int = 3) -> PDDLStreamProblem:
    """Build the tower b0 on b1 on ... on b(n-1); block bi has size i + 1 and only a smaller block may be stacked.

    Initially the blocks stand one per spot, except that the largest, b(n-1), sits on b(n-2) (a stacking the
    sizes forbid, which only `unstack` undoes), so the plan must first put b(n-1) on a free spot found by
    `find-spot`.
    """
    if n < 2:
        raise ValueError("a tower needs at least 2 blocks")
    blocks = [f"b{i}" for i in range(n)]
    sizes = {b: i + 1 for i, b in enumerate(blocks)}  # b0 is the smallest
    goal = ("and",) + tuple(("On", blocks[i], blocks[i + 1]) for i in range(n - 1))
    tower = [blocks[n - 2], blocks[n - 1]]
    return _problem(sizes, tower, goal, spots=n + 1)


def make_infeasible(n: int = 3) -> PDDLStreamProblem:
    """Same world, but the goal asks the largest block to stand on the smallest: no stream can certify that."""
    blocks = [f"b{i}" for i in range(n)]
    sizes = {b: i + 1 for i, b in enumerate(blocks)}
    goal = ("On", blocks[-1], blocks[0])
    return _problem(sizes, [], goal, spots=n)
