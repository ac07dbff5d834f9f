"""Continuous values of the Rovers streams: configurations, sight lines and base trajectories.

Identity equality (`eq=False`): the engine interns values by object, so two samples at the same numbers stay
two objects, as in the reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from llmtamp.geometry.rays import Pyramid
from llmtamp.geometry.turn_drive_turn import path_length


@dataclass(eq=False)
class Conf:
    """Base configuration (x, y, theta) of one rover."""

    rover: str
    q: np.ndarray

    def __post_init__(self) -> None:
        self.q = np.asarray(self.q, dtype=float).reshape(3)

    def __repr__(self) -> str:
        return f"q({self.rover}: {self.q[0]:.2f}, {self.q[1]:.2f}, {self.q[2]:.2f})"


@dataclass(eq=False)
class Ray:
    """A sight line from `conf` to `target`: a view pyramid ("image") or a thin segment ("com")."""

    rover: str
    target: str
    kind: str  # "image" | "com"
    conf: Conf
    pyramid: Pyramid | None = None
    start: np.ndarray | None = None
    end: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"y({self.kind} {self.rover}->{self.target})"

    def outline(self) -> np.ndarray:
        """Planar points for drawing: the pyramid outline or the segment's two ends."""
        if self.pyramid is not None:
            return self.pyramid.footprint()
        assert self.start is not None and self.end is not None  # a segment view has both ends
        return np.vstack([self.start[:2], self.end[:2]])


@dataclass(eq=False)
class Trajectory:
    """Turn-drive-turn base motion as waypoints (K, 3); each leg is a pure turn or a straight drive."""

    rover: str
    waypoints: np.ndarray

    def __repr__(self) -> str:
        w = self.waypoints
        return f"t({self.rover}: {len(w)} wps, {path_length(w):.2f} m)"


def describe_value(value: object) -> str:
    """Compact text for prompts: numbers for confs, endpoints for rays, a summary for trajectories."""
    if isinstance(value, Conf):
        x, y, th = value.q
        return f"conf of {value.rover} at x={x:.3f} y={y:.3f} theta={th:.3f}"
    if isinstance(value, Ray):
        x, y, th = value.conf.q
        what = "view cone" if value.kind == "image" else "communication ray"
        return f"{what} of {value.rover} to {value.target} from x={x:.3f} y={y:.3f} theta={th:.3f}"
    if isinstance(value, Trajectory):
        a, b = value.waypoints[0], value.waypoints[-1]
        return (
            f"trajectory of {value.rover} from ({a[0]:.2f}, {a[1]:.2f}, {a[2]:.2f}) to ({b[0]:.2f}, {b[1]:.2f}, "
            f"{b[2]:.2f}), {len(value.waypoints)} waypoints, {path_length(value.waypoints):.2f} m"
        )
    return repr(value)
