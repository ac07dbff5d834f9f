"""The Rovers stream functions (DOMAINS.md), their adapters and priors.

Samplers draw base configurations around a target and keep the first that passes every local check
(`RoverGeometry.check_conf`); after their attempt budget they yield nothing for that call, and the next call
starts afresh (the reference's "3 tries, then reset"). An instance whose target is provably out of the rover's
reach (for example an outer-mound objective from the other room) is exhausted at once instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from typing import TypeVar

import numpy as np

from llmtamp.domains.rovers import scene as S
from llmtamp.domains.rovers.checks import RoverGeometry
from llmtamp.domains.rovers.values import Conf, Ray, Trajectory
from llmtamp.streams import StreamFn, StreamInfo, from_fn, from_gen_fn, from_test

IMAGE_TRIES, COM_TRIES, ABOVE_TRIES = 3, 25, 1
IMAGE_RANGE = S.CAMERA_DEPTH
_Out = TypeVar("_Out")  # what a sampler returns


def out_of_reach(geometry: RoverGeometry, rover: str, target: str, max_range: float) -> bool:
    """True when no place the rover can reach lies within `max_range` of the target (exact, from the base disc's
    free space): no sampler, engineered or LLM, can give a value for that instance."""
    scene = geometry.scene
    box = scene.rocks[target] if target in scene.rocks else scene.target_box(target)
    return not geometry.regions.reaches_within(scene.starts[rover], (box.x, box.y), max_range)


def facing_conf(rover: str, target_xy: tuple[float, float], x: float, y: float) -> Conf:
    """The base at (x, y) turned to face the target."""
    return Conf(rover, np.array([x, y, math.atan2(target_xy[1] - y, target_xy[0] - x)]))


class RoverStreams:
    """Python side of stream.pddl for one scene; `rng` drives every sample."""

    def __init__(self, geometry: RoverGeometry, rng: np.random.Generator):
        self.geometry = geometry
        self.scene = geometry.scene
        self.rng = rng

    def _inverse_visible(self, rover: str, target: str, max_range: float, tries: int) -> tuple[Conf, Ray] | None:
        box = self.scene.target_box(target)
        for _ in range(tries):
            angle = self.rng.uniform(-math.pi, math.pi)
            dist = self.rng.uniform(0.0, max_range)
            conf = facing_conf(rover, (box.x, box.y), box.x + dist * math.cos(angle), box.y + dist * math.sin(angle))
            ray, check = self.geometry.check_conf(rover, conf, target, explain=False)
            if check.ok:
                assert ray is not None  # a passing check towards a target has its ray
                return conf, ray
        return None

    def obj_inv_visible(self, rover: str, objective: str) -> tuple[Conf, Ray] | None:
        return self._inverse_visible(rover, objective, IMAGE_RANGE, IMAGE_TRIES)

    def com_inv_visible(self, rover: str, lander: str) -> tuple[Conf, Ray] | None:
        return self._inverse_visible(rover, lander, S.COM_RANGE, COM_TRIES)

    def sample_above(self, rover: str, rock: str) -> tuple[Conf] | None:
        box = self.scene.rocks[rock]
        for _ in range(ABOVE_TRIES):
            conf = Conf(rover, np.array([box.x, box.y, self.rng.uniform(-math.pi, math.pi)]))
            if self.geometry.check_conf(rover, conf, explain=False)[1].ok:
                return (conf,)
        return None

    def sample_motion(self, rover: str, q1: Conf, q2: Conf) -> tuple[Trajectory] | None:
        waypoints = self.geometry.planner.plan(q1.q, q2.q)
        return None if waypoints is None else (Trajectory(rover, waypoints),)

    def test_cfree_ray_conf(self, ray: Ray, rover: str, conf: Conf) -> bool:
        """True when rover at conf leaves the ray clear (always for the ray's own rover)."""
        return rover == ray.rover or not self.geometry.ray_hits_rover(ray, conf.q)

    def _repeat(self, sample: Callable[[str, str], _Out], max_range: float) -> Callable[[str, str], Iterator[_Out]]:
        """A generator function: `sample(rover, target)` on every request, or nothing at all when the target is
        `out_of_reach`, so the engine learns at once that the instance is dead."""

        def gen(rover: str, target: str) -> Iterator[_Out]:
            if out_of_reach(self.geometry, rover, target, max_range):
                return
            while True:
                yield sample(rover, target)

        return gen

    def stream_map(self) -> dict[str, StreamFn]:
        return {
            "obj-inv-visible": from_gen_fn(self._repeat(self.obj_inv_visible, IMAGE_RANGE)),
            "com-inv-visible": from_gen_fn(self._repeat(self.com_inv_visible, S.COM_RANGE)),
            "sample-above": from_gen_fn(self._repeat(self.sample_above, 0.0)),
            "sample-motion": from_fn(self.sample_motion),
            "test-cfree-ray-conf": from_test(self.test_cfree_ray_conf),
        }


def stream_info() -> dict[str, StreamInfo]:
    """Priors as in the reference: motion planning is the expensive stream."""
    return {"sample-motion": StreamInfo(overhead=10.0)}
