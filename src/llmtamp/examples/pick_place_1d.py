"""The classic PDDLStream toy: 1D pick-and-place where the goal region is occupied and must be cleared first.

Blocks of width 1 sit on a line; a gripper at a 1D configuration picks a block at its pose. The goal asks
block b0 to be inside the goal region [goal_lo, goal_lo + 1.5], which initially holds b1, so b1 must be moved
away first. `n` blocks in all (n >= 2).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.llm_planners.templates import PROMPT_DIR
from llmtamp.streams import StreamInfo, from_fn, from_gen_fn, from_test

# The toy is also MODEL's worked example: its domain and stream files ship with the prompt set, where a prompt
# folder (`llm.prompts`) can replace them; the program below uses ours.
DOMAIN = (PROMPT_DIR / "model_example_domain.txt").read_text(encoding="utf-8")
STREAMS = (PROMPT_DIR / "model_example_streams.txt").read_text(encoding="utf-8")

WIDTH = 1.0


def make_problem(n: int = 2, seed: int = 0, goal_lo: float = 6.0) -> PDDLStreamProblem:
    if n < 2:
        raise ValueError("the toy needs at least 2 blocks (b0 and the blocker b1)")
    rng = np.random.default_rng(seed)
    regions = {"table": (-4.0 * n - 4.0, 4.0), "goal": (goal_lo, goal_lo + 1.5 * WIDTH)}
    blocks = [f"b{i}" for i in range(n)]
    poses = {"b0": 0.0, "b1": goal_lo + 0.75 * WIDTH}
    for i in range(2, n):
        poses[f"b{i}"] = -2.0 * i
    q0 = 0.0

    def sample_region(block: str, region: str) -> Iterator[tuple[float]]:
        lo, hi = regions[region]
        while True:
            yield (float(rng.uniform(lo + WIDTH / 2, hi - WIDTH / 2)),)

    def inverse_kinematics(block: str, pose: float) -> tuple[float]:
        return (float(pose),)

    def cfree(b1: str, p1: float, b2: str, p2: float) -> bool:
        return abs(p1 - p2) >= WIDTH

    def distance(q1: float, q2: float) -> float:
        return 1.0 + abs(q2 - q1)

    init = [("AtConf", q0), ("Conf", q0), ("HandEmpty",)]
    for r in regions:
        init.append(("Region", r))
    for b in blocks:
        init += [("Block", b), ("Pose", b, poses[b]), ("AtPose", b, poses[b])]
        if regions["table"][0] <= poses[b] <= regions["table"][1]:
            init.append(("Contained", b, poses[b], "table"))
        if regions["goal"][0] <= poses[b] - WIDTH / 2 and poses[b] + WIDTH / 2 <= regions["goal"][1]:
            init.append(("Contained", b, poses[b], "goal"))
    stream_map = {
        "sample-region": from_gen_fn(sample_region),
        "inverse-kinematics": from_fn(inverse_kinematics),
        "test-cfree": from_test(cfree),
        "distance": distance,
    }
    goal = ("In", "b0", "goal")
    return PDDLStreamProblem(DOMAIN, STREAMS, stream_map, init, goal)


STREAM_INFO = {"test-cfree": StreamInfo(p_success=1e-3)}
