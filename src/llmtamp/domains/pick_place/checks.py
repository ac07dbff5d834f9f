"""Deterministic geometric checks on one scene, shared by the streams, the LLM sampler and the simulator."""

from __future__ import annotations

import math

import numpy as np

from llmtamp.domains.base import SamplerCheck
from llmtamp.domains.pick_place import robot
from llmtamp.domains.pick_place.model import STABLE_Z_TOL, BaseConf, Grasp, Pose, Scene
from llmtamp.geometry.motion import footprint_free
from llmtamp.geometry.shapes import Box, BoxSet


class SceneChecks:
    """Collision and support queries against the fixed bodies of a scene (caches sweeps per (pose, grasp))."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self._fixed_except: dict[str | None, BoxSet] = {}
        self._approach: dict[tuple[Pose, Grasp], BoxSet] = {}
        self._boxes: dict[Pose, Box] = {}

    def fixed_except(self, surface: str | None) -> BoxSet:
        """The fixed bodies other than a surface's own slab."""
        if surface not in self._fixed_except:
            fixed = self.scene.fixed
            self._fixed_except[surface] = fixed.subset(np.array([n != surface for n in fixed.names], dtype=bool))
        return self._fixed_except[surface]

    def approach_sweep(self, pose: Pose, grasp: Grasp) -> BoxSet:
        key = (pose, grasp)
        if key not in self._approach:
            self._approach[key] = robot.approach_sweep(self.scene.blocks[pose.body], pose, grasp)
        return self._approach[key]

    def base_free(self, base: BaseConf) -> bool:
        return bool(footprint_free(robot.FOOTPRINT, self.scene.fixed, self.scene.limits, base.array)[0])

    def fixed_hits(self, boxes: BoxSet, surface: str | None) -> list[str]:
        """Names of fixed bodies (other than `surface`) that `boxes` collide with."""
        return self.names_hit(boxes, self.fixed_except(surface))

    def support(self, body: str, surface: str, pose: Pose) -> SamplerCheck:
        """Whether `pose` rests stably on `surface`: centre over it, footprint inside it, bottom on its top."""
        values = (pose.x, pose.y, pose.z, pose.yaw)
        if not all(math.isfinite(v) for v in values):
            return SamplerCheck(False, "format", f"non-finite pose {values}")
        surf = self.scene.surfaces[surface]
        s = surf.box
        c, sn = math.cos(s.yaw), math.sin(s.yaw)
        to_local = np.array([[c, -sn], [sn, c]])  # row vectors times this rotate by -yaw
        lx, ly = (np.array([pose.x - s.x, pose.y - s.y]) @ to_local).tolist()
        if abs(lx) > s.hx or abs(ly) > s.hy:
            return SamplerCheck(False, "out_of_bounds", f"centre ({pose.x:.3f}, {pose.y:.3f}) is not over {surface}")
        corners = (self.scene.block_box(body, pose).corners() - (s.x, s.y)) @ to_local
        if np.any(np.abs(corners[:, 0]) > s.hx + 1e-9) or np.any(np.abs(corners[:, 1]) > s.hy + 1e-9):
            return SamplerCheck(False, "not_stable", f"{body} would overhang the edge of {surface}")
        bottom = pose.z - self.scene.blocks[body].size[2] / 2
        if not -1e-9 <= bottom - surf.top <= STABLE_Z_TOL:
            return SamplerCheck(False, "not_stable", f"{body} bottom z={bottom:.3f} is not on {surface} (top {surf.top:.3f})")
        return SamplerCheck(True)

    def check_pose(self, body: str, surface: str, pose: Pose) -> SamplerCheck:
        """The local checks of sample-pose: stable on the surface and clear of every other fixed body."""
        result = self.support(body, surface, pose)
        if not result.ok:
            return result
        hits = self.fixed_hits(self.block_set(body, pose), surface)
        if hits:
            return SamplerCheck(False, "collision", f"{body} would collide with {', '.join(hits)}")
        return SamplerCheck(True)

    def supporting_surface(self, body: str, pose: Pose) -> str | None:
        """The surface `pose` rests on (the pose's own surface first), or None."""
        names = [pose.surface] if pose.surface in self.scene.surfaces else []
        names += [n for n in self.scene.surfaces if n != pose.surface]
        return next((n for n in names if self.support(body, n, pose).ok), None)

    def block_boxes(self, poses: dict[str, Pose | None], skip: str) -> BoxSet:
        """The blocks at their current poses, except `skip` and held ones."""
        items = [(b, p) for b, p in poses.items() if p is not None and b != skip]
        return BoxSet.from_boxes([self.scene.block_box(b, p) for b, p in items], [b for b, _ in items])

    @staticmethod
    def names_hit(boxes: BoxSet, others: BoxSet) -> list[str]:
        if not boxes.any_pairwise(others):
            return []
        return sorted({n for n, h in zip(others.names, np.any(boxes.pairwise(others), axis=0)) if h})

    def box_of(self, pose: Pose) -> Box:
        """The block's box at `pose` (cached per pose object)."""
        box = self._boxes.get(pose)
        if box is None:
            box = self._boxes[pose] = self.scene.block_box(pose.body, pose)
        return box

    def block_set(self, body: str, pose: Pose) -> BoxSet:
        return BoxSet.from_boxes([self.scene.block_box(body, pose)], [body])
