"""Rovers(k): two camera rovers in two rooms image k objectives, sample a stone and a soil, report to a lander.

`make(k, seed)` builds the instance: one `numpy.random.Generator` from the seed draws the layout first and then
every stream sample. Action costs are unit (the domain has no cost function), as in the reference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.domains.base import DomainInstance
from llmtamp.domains.rovers import llm, render
from llmtamp.domains.rovers import scene as S
from llmtamp.domains.rovers.checks import RoverGeometry
from llmtamp.domains.rovers.simulate import MODES, RoverSimulator
from llmtamp.domains.rovers.streams import RoverStreams, stream_info
from llmtamp.domains.rovers.values import Conf, describe_value

_HERE = Path(__file__).parent
STORE = "store0"
LANDER = "lander"


def _init_and_goal(scene: S.RoverScene, starts: dict[str, Conf], cameras: dict[str, str]) -> tuple[list[tuple], tuple]:
    init: list[tuple] = [("Lander", LANDER), ("Store", STORE)]
    init += [("Mode", m) for m in MODES]
    for v, conf in starts.items():
        c = cameras[v]
        init += [("Rover", v), ("Conf", v, conf), ("AtConf", v, conf), ("Free", v, STORE), ("OnBoard", c, v)]
        init += [("Supports", c, m) for m in MODES]
    init += [("Objective", o) for o in scene.objectives]
    for r, kind in scene.rock_type.items():
        init += [("Rock", r), ("Type", r, kind)]
        if kind == "soil":
            init.append(("Soil", r))
    goal: list[Any] = ["and"]
    goal += [("ReceivedImage", o, "color") for o in scene.objectives]
    goal += [("exists", ["?r"], ("and", ("Type", "?r", kind), ("ReceivedAnalysis", "?r"))) for kind in ("stone", "soil")]
    goal += [("AtConf", v, conf) for v, conf in starts.items()]
    goal += [("Free", v, STORE) for v in starts]
    return init, tuple(goal)


def make(k: int, seed: int, algorithm: str = "adaptive") -> DomainInstance:
    """The rovers-k instance for `seed` (the stream settings are the same for every algorithm)."""
    rng = np.random.default_rng(seed)
    scene = S.generate(k, seed, rng)
    geometry = RoverGeometry(scene, rng)
    streams = RoverStreams(geometry, rng)
    starts = {v: Conf(v, q) for v, q in scene.starts.items()}
    cameras = {v: f"c{i}" for i, v in enumerate(scene.rovers)}
    init, goal = _init_and_goal(scene, starts, cameras)
    problem = PDDLStreamProblem(
        domain_pddl=(_HERE / "domain.pddl").read_text(),
        stream_pddl=(_HERE / "stream.pddl").read_text(),
        stream_map=streams.stream_map(),
        init=init,
        goal=goal,
    )
    return DomainInstance(
        name=f"rovers-{k}",
        family="rovers",
        k=k,
        seed=seed,
        problem=problem,
        stream_info=stream_info(),
        scene=scene,
        simulate=RoverSimulator(geometry, cameras, STORE),
        render=lambda path, plan=None: render.render_scene(scene, path, plan),
        render_gif=lambda path, plan: render.render_plan_gif(scene, path, plan),
        geometry_text=lambda: llm.geometry_text(scene),
        llm_samplers=llm.llm_samplers(geometry),
        describe_value=describe_value,
        streams=streams,
    )
