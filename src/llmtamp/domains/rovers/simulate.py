"""Ground-truth replay of a Rovers plan: every step is re-checked in the geometry against the current state.

Nothing certified by the streams is trusted: confs are re-tested for collision, trajectories are re-sampled
finely and checked without the planning margin, sight lines are rebuilt from the configuration and tested
against the fixed bodies and the other rover where it stands now.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from llmtamp.domains.base import SimResult
from llmtamp.domains.rovers.checks import RoverGeometry
from llmtamp.domains.rovers.values import Conf, Ray, Trajectory
from llmtamp.geometry.turn_drive_turn import densify, wrap

TRUTH_STEP, TRUTH_ANGLE_STEP = 0.01, 0.01
SAME_TOL = 1e-6
MODES = ("color",)


class PlanViolation(Exception):
    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason, self.message = reason, message


@dataclass
class RoverState:
    confs: dict[str, np.ndarray]
    calibrated: set[str] = field(default_factory=set)  # rovers whose camera is calibrated
    images: set[tuple[str, str, str]] = field(default_factory=set)  # (rover, objective, mode)
    received_images: set[tuple[str, str]] = field(default_factory=set)
    analyzed: set[tuple[str, str]] = field(default_factory=set)
    received_analysis: set[str] = field(default_factory=set)
    full: set[str] = field(default_factory=set)  # rovers whose store holds a sample


class RoverSimulator:
    def __init__(self, geometry: RoverGeometry, cameras: dict[str, str], store: str):
        self.g = geometry
        self.scene = geometry.scene
        self.cameras = cameras  # rover -> camera
        self.store = store

    def __call__(self, plan: list[tuple[str, tuple]]) -> SimResult:
        state = RoverState({v: q.copy() for v, q in self.scene.starts.items()})
        for i, step in enumerate(plan):
            try:
                name, args = step
                handler = getattr(self, f"_{name}", None)
                if handler is None:
                    raise PlanViolation("invalid_action", f"unknown action {name!r}")
                handler(state, *args)
            except PlanViolation as err:
                return SimResult(False, i, err.reason, f"step {i} {_show(step)}: {err.message}")
            except (TypeError, ValueError, AttributeError, KeyError) as err:
                return SimResult(False, i, "invalid_action", f"step {i} {_show(step)}: malformed ({err})")
        missing = self._goal_missing(state)
        if missing:
            return SimResult(False, None, "goal", "goal not reached: " + "; ".join(missing))
        return SimResult(True, None, "", "plan is valid")

    # -------------------------------------------------------------------------------------- helpers
    def _rover(self, v: str) -> None:
        if v not in self.scene.starts:
            raise PlanViolation("invalid_action", f"{v!r} is not a rover")

    def _at(self, state: RoverState, v: str, conf: Conf) -> None:
        self._rover(v)
        if not isinstance(conf, Conf) or conf.rover != v:
            raise PlanViolation("invalid_action", f"{conf!r} is not a configuration of {v}")
        if not _same(state.confs[v], conf.q):
            raise PlanViolation("precondition", f"{v} is at {_fmt(state.confs[v])}, not at {conf!r}")

    def _sight(self, state: RoverState, v: str, conf: Conf, ray: Ray, target: str, kind: str) -> None:
        if not isinstance(ray, Ray) or (ray.rover, ray.target, ray.kind) != (v, target, kind) or not _same(ray.conf.q, conf.q):
            raise PlanViolation("invalid_action", f"{ray!r} is not a {kind} ray of {v} at {conf!r} to {target}")
        fresh, check = self.g.sight_line(v, target, conf)
        if not check.ok:
            raise PlanViolation(check.reason, check.message)
        assert fresh is not None  # a passing sight line has its ray
        for other, q in state.confs.items():
            if other != v and self.g.ray_hits_rover(fresh, q):
                raise PlanViolation("blocked", f"{other} at {_fmt(q)} blocks the sight line to {target}")

    def _camera(self, v: str, c: str) -> None:
        if self.cameras.get(v) != c:
            raise PlanViolation("precondition", f"camera {c!r} is not on board {v}")

    # -------------------------------------------------------------------------------------- actions
    def _move(self, state: RoverState, v: str, q1: Conf, t: Trajectory, q2: Conf) -> None:
        self._at(state, v, q1)
        if not isinstance(t, Trajectory) or t.rover != v or not isinstance(q2, Conf) or q2.rover != v:
            raise PlanViolation("invalid_action", f"{t!r} is not a trajectory of {v} to a conf of {v}")
        w = t.waypoints
        if not (_same(w[0], q1.q) and _same(w[-1], q2.q)):
            raise PlanViolation("not_reachable", f"{t!r} does not run from {q1!r} to {q2!r}")
        turns_or_drives = np.all(
            (np.abs(wrap(np.diff(w[:, 2]))) < SAME_TOL) | (np.hypot(np.diff(w[:, 0]), np.diff(w[:, 1])) < SAME_TOL)
        )
        if not turns_or_drives:
            raise PlanViolation("not_reachable", f"{t!r} has a leg that turns while driving")
        dense = densify(w, TRUTH_STEP, TRUTH_ANGLE_STEP)
        hits = self.g.truth.collides(dense)
        if np.any(hits):
            q = dense[int(np.argmax(hits))]
            names = self.g.truth.hit_names(q)
            raise PlanViolation("collision", f"{v} hits {', '.join(names) or 'the floor limits'} at {_fmt(q)}")
        state.confs[v] = q2.q.copy()

    def _calibrate(self, state: RoverState, v: str, q: Conf, y: Ray, o: str, c: str) -> None:
        self._at(state, v, q)
        self._camera(v, c)
        self._sight(state, v, q, y, o, "image")
        state.calibrated.add(v)

    def _take_image(self, state: RoverState, v: str, q: Conf, y: Ray, o: str, c: str, m: str) -> None:
        self._at(state, v, q)
        self._camera(v, c)
        if m not in MODES:
            raise PlanViolation("precondition", f"camera {c} does not support mode {m!r}")
        if v not in state.calibrated:
            raise PlanViolation("precondition", f"camera {c} of {v} is not calibrated")
        self._sight(state, v, q, y, o, "image")
        state.images.add((v, o, m))
        state.calibrated.discard(v)

    def _send_image(self, state: RoverState, v: str, q: Conf, y: Ray, l: str, o: str, m: str) -> None:  # noqa: E741 - the action's parameter names
        self._at(state, v, q)
        if (v, o, m) not in state.images:
            raise PlanViolation("precondition", f"{v} has no {m} image of {o}")
        self._sight(state, v, q, y, l, "com")
        state.received_images.add((o, m))

    def _sample_rock(self, state: RoverState, v: str, q: Conf, r: str, s: str) -> None:
        self._at(state, v, q)
        if s != self.store:
            raise PlanViolation("invalid_action", f"{s!r} is not a store")
        rock = self.scene.rocks.get(r)
        if rock is None:
            raise PlanViolation("invalid_action", f"{r!r} is not a rock")
        if np.hypot(q.q[0] - rock.x, q.q[1] - rock.y) > SAME_TOL:
            raise PlanViolation("precondition", f"{v} at {q!r} is not above {r}")
        if v in state.full:
            raise PlanViolation("precondition", f"the store of {v} is full")
        state.full.add(v)
        state.analyzed.add((v, r))

    def _send_analysis(self, state: RoverState, v: str, q: Conf, y: Ray, l: str, r: str) -> None:  # noqa: E741
        self._at(state, v, q)
        if (v, r) not in state.analyzed:
            raise PlanViolation("precondition", f"{v} has not analyzed {r}")
        self._sight(state, v, q, y, l, "com")
        state.received_analysis.add(r)

    def _drop_rock(self, state: RoverState, v: str, s: str) -> None:
        self._rover(v)
        if s != self.store or v not in state.full:
            raise PlanViolation("precondition", f"the store {s!r} of {v} is not full")
        state.full.discard(v)

    # -------------------------------------------------------------------------------------- goal
    def _goal_missing(self, state: RoverState) -> list[str]:
        missing = []
        for kind in ("stone", "soil"):
            if not any(self.scene.rock_type[r] == kind for r in state.received_analysis):
                missing.append(f"no {kind} analysis received")
        for o in self.scene.objectives:
            if (o, "color") not in state.received_images:
                missing.append(f"no color image of {o} received")
        for v, q in self.scene.starts.items():
            if not _same(state.confs[v], q):
                missing.append(f"{v} is not back at its start")
        missing += [f"the store of {v} is full" for v in sorted(state.full)]
        return missing


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Same configuration: positions equal, headings equal modulo a full turn."""
    return bool(np.allclose(a[:2], b[:2], atol=SAME_TOL) and abs(float(wrap(a[2] - b[2]))) < SAME_TOL)


def _fmt(q: np.ndarray) -> str:
    return f"({q[0]:.2f}, {q[1]:.2f}, {q[2]:.2f})"


def _show(step: tuple[str, tuple]) -> str:
    try:
        name, args = step
        return f"{name}({', '.join(map(repr, args))})"
    except (TypeError, ValueError):
        return repr(step)
