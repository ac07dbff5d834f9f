"""The public problem/solve API: `from llmtamp import PDDLStreamProblem, solve`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from llmtamp.streams.adapters import StreamFn


@dataclass
class PDDLStreamProblem:
    """A PDDL domain, a stream file, the Python streams, and init/goal over raw Python values.

    `init` holds fact tuples like ``('AtPose', 'b1', pose)`` and ``('=', ('Dist', q1, q2), 3.0)``; `goal` is a
    tuple formula (``('and', ...)``, ``('not', f)``, ``('exists', ['?x'], f)``, ``('forall', [...], f)``, an
    atom tuple). Values are interned per run; strings that name domain constants stay constants.
    """

    domain_pddl: str
    stream_pddl: str
    stream_map: dict[str, StreamFn | Any]
    init: list[tuple]
    goal: tuple
    constant_map: dict[str, Any] = field(default_factory=dict)


@dataclass
class Solution:
    plan: list[tuple[str, tuple]] | None
    cost: float = math.inf
    certificate: list[tuple] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    reason: str = ""  # "solved", "timeout", "gave_up"

    @property
    def solved(self) -> bool:
        return self.plan is not None
