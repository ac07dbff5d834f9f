"""Local constraints on a rover configuration, shared by the engineered samplers, the LLM sampler checks and
the ground-truth simulator: limits, collision, range, field of view, occlusion by fixed bodies, reachability.
"""

from __future__ import annotations

import math

import numpy as np

from llmtamp.domains.base import SamplerCheck
from llmtamp.domains.rovers import scene as S
from llmtamp.domains.rovers.regions import DiscRegions
from llmtamp.domains.rovers.values import Conf, Ray
from llmtamp.geometry.rays import segments_hit_boxes, view_of_box
from llmtamp.geometry.shapes import BoxSet
from llmtamp.geometry.turn_drive_turn import TurnDriveTurnPlanner

OK = SamplerCheck(True)


class RoverGeometry:
    """Collision, sight-line and motion queries on one scene (the planner keeps its roadmap between calls)."""

    def __init__(self, scene: S.RoverScene, rng: np.random.Generator):
        self.scene = scene
        self.body = S.RoverBody(scene.fixed, S.PLAN_MARGIN)
        self.truth = S.RoverBody(scene.fixed, 0.0)
        bound = S.LIMIT - S.WALL_THICKNESS / 2
        self.planner = TurnDriveTurnPlanner(
            self.body.collides, (-bound, bound, -bound, bound), rng, spin_free=self.body.spin_free
        )
        self._blockers: dict[str, BoxSet] = {}
        self._regions: DiscRegions | None = None

    @property
    def regions(self) -> DiscRegions:
        """Free-space regions of the base disc (built on first use)."""
        if self._regions is None:
            self._regions = DiscRegions(self.scene.fixed)
        return self._regions

    def blockers(self, target: str) -> BoxSet:
        """Fixed bodies that may occlude a sight line to `target` (all but the target and its support)."""
        if target not in self._blockers:
            support = self.scene.objective_mound.get(target, "")
            self._blockers[target] = self.scene.obstacles_except(target, support)
        return self._blockers[target]

    # -------------------------------------------------------------------------------------- sight lines
    def sight_line(self, rover: str, target: str, conf: Conf) -> tuple[Ray | None, SamplerCheck]:
        """The ray (image cone to an objective, com ray to the lander) from conf, and why it fails if it does."""
        camera, yaw = S.camera_pose(conf.q)
        box = self.scene.target_box(target)
        ray: Ray | None
        if target == "lander":
            dist = math.hypot(box.x - camera[0], box.y - camera[1])
            if dist > S.COM_RANGE:
                return None, SamplerCheck(False, "out_of_range", f"{dist:.2f} m from the lander, range {S.COM_RANGE}")
            end = camera + dist * np.array([math.cos(yaw), math.sin(yaw), 0.0])
            ray = Ray(rover, target, "com", conf, start=camera, end=end)
            local = np.array([[end[0] - box.x, end[1] - box.y]]) @ _rot(-box.yaw).T
            if np.any(np.abs(local[0]) >= (box.hx, box.hy)):
                return ray, SamplerCheck(False, "not_visible", "the camera does not point at the lander")
            hit = segments_hit_boxes(camera[None], end[None], self.blockers(target), S.COM_RAY_RADIUS)[0]
        else:
            view = view_of_box(camera, yaw, box, S.CAMERA_HFOV, S.CAMERA_VFOV, S.CAMERA_DEPTH)
            pyramid = view.pyramid
            if not view.ok or pyramid is None:  # a view that is ok always has its pyramid
                ray = None if pyramid is None else Ray(rover, target, "image", conf, pyramid=pyramid)
                if view.reason == "too_far":
                    return ray, SamplerCheck(False, "out_of_range", f"near face {view.near_depth:.2f} m away, depth {S.CAMERA_DEPTH}")
                return ray, SamplerCheck(False, "not_visible", f"{target} is not wholly in the field of view ({view.reason})")
            ray = Ray(rover, target, "image", conf, pyramid=pyramid)
            hit = pyramid.hits(self.blockers(target))
        if np.any(hit):
            names = [n for n, h in zip(self.blockers(target).names, hit) if h]
            return ray, SamplerCheck(False, "not_visible", f"the sight line to {target} is blocked by {', '.join(names)}")
        return ray, OK

    def ray_hits_rover(self, ray: Ray, q: np.ndarray) -> bool:
        """Whether a rover standing at q blocks the ray."""
        box = S.occluder(q)
        if ray.kind == "com":
            assert ray.start is not None and ray.end is not None  # a com ray is a segment
            return bool(segments_hit_boxes(ray.start[None], ray.end[None], box, S.COM_RAY_RADIUS)[0, 0])
        assert ray.pyramid is not None  # an image ray is a pyramid
        return bool(ray.pyramid.hits(box)[0])

    # -------------------------------------------------------------------------------------- configurations
    def check_conf(
        self, rover: str, conf: Conf, target: str | None = None, explain: bool = True
    ) -> tuple[Ray | None, SamplerCheck]:
        """All local checks in order: limits, collision, (range, view, occlusion), reachability from the start.

        `explain=False` skips naming the obstacles hit (the engineered samplers do not need the message)."""
        x, y, _ = conf.q
        if not np.all(np.isfinite(conf.q)):
            return None, SamplerCheck(False, "format", "non-finite configuration")
        if abs(x) > S.LIMIT or abs(y) > S.LIMIT:
            return None, SamplerCheck(False, "out_of_bounds", f"({x:.2f}, {y:.2f}) is outside +-{S.LIMIT}")
        if self.body.collides(conf.q[None])[0]:
            what = self._collision_names(conf.q) if explain else "collides"
            return None, SamplerCheck(False, "collision", f"{rover} at ({x:.2f}, {y:.2f}) {what}")
        ray = None
        if target is not None:
            ray, check = self.sight_line(rover, target, conf)
            if not check.ok:
                return ray, check
        start = self.scene.starts[rover]
        if self.regions.separated(start, conf.q) or not self.planner.reachable(start, conf.q):
            return ray, SamplerCheck(False, "not_reachable", f"{rover} cannot drive from its start to ({x:.2f}, {y:.2f})")
        return ray, OK

    def _collision_names(self, q: np.ndarray) -> str:
        names = self.body.hit_names(q)
        return "hits " + ", ".join(names) if names else "leaves the floor"


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])
