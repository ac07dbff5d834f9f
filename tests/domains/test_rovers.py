"""Rovers: layout, the geometric facts of DOMAINS.md, streams, the ground-truth simulator and pictures."""

import math

import numpy as np
import pytest
from PIL import Image

from llmtamp.domains import make_domain
from llmtamp.domains.rovers import make
from llmtamp.domains.rovers import scene as S
from llmtamp.domains.rovers.checks import RoverGeometry
from llmtamp.domains.rovers.values import Conf, Ray, Trajectory
from llmtamp.errors import ConfigError
from llmtamp.geometry.shapes import BoxSet

LOW = ("wall", "divider", "mound")


@pytest.fixture(scope="module")
def rovers4():
    return make(4, seed=3)


def _draw(inst, stream, *inputs, calls=60):
    it = inst.problem.stream_map[stream].make(*inputs)
    for _ in range(calls):
        try:
            out = next(it)
        except StopIteration:
            return None
        if out:
            return out[0]
    return None


def _starts(inst):
    return {f[1]: f[2] for f in inst.problem.init if f[0] == "AtConf"}


def build_plan(inst):
    """A plan made straight from the streams: each rover in turn does its jobs while the other waits at home;
    sight actions are kept only when the ground truth accepts the prefix (the waiting rover may block)."""
    scene = inst.scene
    starts = _starts(inst)
    cur = dict(starts)
    cams = {v: c for (p, c, v) in (f for f in inst.problem.init if f[0] == "OnBoard")}
    plan = []

    def move(v, q):
        (t,) = _draw(inst, "sample-motion", v, cur[v], q, calls=1)
        plan.append(("move", (v, cur[v], t, q)))
        cur[v] = q

    def sight(v, stream, target, steps):
        for _ in range(30):
            out = _draw(inst, stream, v, target)
            if out is None:
                return False
            mark = len(plan)
            move(v, out[0])
            plan.extend(steps(*out))
            if inst.simulate(plan).step is None:
                return True
            del plan[mark:]
            cur[v] = _current(plan, v, starts[v])
        return False

    todo = set(scene.objectives)
    rocks_needed = {"stone", "soil"}
    for v in scene.rovers:
        cur[v] = _current(plan, v, starts[v])
        for o in sorted(todo):

            def image(q, y, o=o, v=v):
                return [("calibrate", (v, q, y, o, cams[v])), ("take_image", (v, q, y, o, cams[v], "color"))]

            if sight(v, "obj-inv-visible", o, image):
                ok = sight(v, "com-inv-visible", "lander", lambda q, y, o=o, v=v: [("send_image", (v, q, y, "lander", o, "color"))])
                assert ok
                todo.discard(o)
        for r in sorted(scene.rocks):
            kind = scene.rock_type[r]
            if kind not in rocks_needed:
                continue
            above = _draw(inst, "sample-above", v, r, calls=20)
            if above is None:
                continue
            move(v, above[0])
            plan.append(("sample_rock", (v, above[0], r, "store0")))
            ok = sight(v, "com-inv-visible", "lander", lambda q, y, r=r, v=v: [("send_analysis", (v, q, y, "lander", r))])
            assert ok
            plan.append(("drop_rock", (v, "store0")))
            rocks_needed.discard(kind)
        move(v, starts[v])
    assert not todo and not rocks_needed
    return plan


def _current(plan, v, start):
    return next((args[3] for name, args in reversed(plan) if name == "move" and args[0] == v), start)


# ------------------------------------------------------------------------------------------- layout


def test_same_seed_same_layout_and_other_seed_differs():
    a, b, c = make(3, seed=7), make(3, seed=7), make(3, seed=8)
    assert a.geometry_text() == b.geometry_text()
    assert a.geometry_text() != c.geometry_text()
    assert np.array_equal(a.scene.fixed.centers, b.scene.fixed.centers)


def test_layout_follows_the_specification():
    inst = make_domain("rovers-3", seed=11)
    sc = inst.scene
    assert inst.name == "rovers-3" and len(sc.objectives) == 3 and len(sc.posts) == 8
    assert sorted(sc.rock_type.values()) == ["soil"] * 3 + ["stone"] * 3
    for o, box in sc.objectives.items():
        mound = sc.mounds[sc.objective_mound[o]]
        assert box.z0 == pytest.approx(mound.z1) and box.z1 == pytest.approx(mound.z1 + 0.2)
        xmin, ymin, xmax, ymax = box.aabb()
        mxmin, mymin, mxmax, mymax = mound.aabb()
        assert mxmin <= xmin and xmax <= mxmax and mymin <= ymin and ymax <= mymax
    fixed = sc.fixed
    posts = fixed.subset([i for i, n in enumerate(fixed.names) if n.startswith("post")])
    others = fixed.subset([i for i, n in enumerate(fixed.names) if not n.startswith(("post", "o"))])
    assert not posts.pairwise(others, margin=0.0099).any()
    for rock in sc.rocks.values():
        flat = BoxSet(fixed.centers, fixed.halves, fixed.yaws, np.tile([0.0, 1.0], (len(fixed), 1)))
        assert not flat.hits(type(rock)(rock.x, rock.y, rock.yaw, rock.hx, rock.hy, 0.0, 1.0), margin=0.199).any()
    with pytest.raises(ConfigError, match="k=5"):
        make(5, seed=0)


# ------------------------------------------------------------------------------------------- facts


def test_each_rover_reaches_only_its_own_room(rovers4):
    geo = RoverGeometry(rovers4.scene, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    counts = {("v0", True): 0, ("v0", False): 0, ("v1", True): 0, ("v1", False): 0}
    for _ in range(300):
        q = np.array([*rng.uniform(-2.3, 2.3, 2), rng.uniform(-math.pi, math.pi)])
        if geo.body.collides(q[None])[0]:
            continue
        for v, sign in (("v0", 1), ("v1", -1)):
            reach = geo.planner.reachable(rovers4.scene.starts[v], q)
            counts[(v, reach)] += 1
            if reach:
                assert sign * q[0] > S.ROVER_RADIUS  # never across the divider
    assert counts[("v0", True)] > 50 and counts[("v1", True)] > 50
    # A cross-room motion query fails even with the roadmap grown to its limit.
    assert geo.planner.plan(rovers4.scene.starts["v0"], rovers4.scene.starts["v1"]) is None


def _visible_confs(geo, rover, target, rng, n=250):
    box = geo.scene.target_box(target)
    found = []
    for _ in range(n):
        a, d = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 2.0)
        x, y = box.x + d * math.cos(a), box.y + d * math.sin(a)
        conf = Conf(rover, (x, y, math.atan2(box.y - y, box.x - x)))
        if geo.check_conf(rover, conf, target, explain=False)[1].ok:
            found.append(conf)
    return found


def test_outer_objectives_only_from_their_room_inner_from_both():
    rng = np.random.default_rng(2)
    seen = {"outer_own": 0, "outer_other": 0, "inner": set()}
    for seed in (0, 1):
        inst = make(4, seed=seed)
        geo = RoverGeometry(inst.scene, np.random.default_rng(seed))
        for o, mound in inst.scene.objective_mound.items():
            mx = inst.scene.mounds[mound].x
            for v, side in (("v0", 1), ("v1", -1)):
                n = len(_visible_confs(geo, v, o, rng))
                if abs(mx) > 1.0:
                    seen["outer_own" if side * mx > 0 else "outer_other"] += n
                elif n:
                    seen["inner"].add((seed, o, v))
    assert seen["outer_own"] > 0 and seen["outer_other"] == 0
    # Inner objectives were seen by both rovers (for at least one of them in each seed).
    assert {v for (_, _, v) in seen["inner"]} == {"v0", "v1"}


def test_low_structures_never_block_sight_lines(rovers4):
    geo = RoverGeometry(rovers4.scene, np.random.default_rng(4))
    names = rovers4.scene.fixed.names
    low = rovers4.scene.fixed.subset([i for i, n in enumerate(names) if n.startswith(LOW)])
    tall = rovers4.scene.fixed.subset([i for i, n in enumerate(names) if not n.startswith(LOW)])
    assert np.all(low.zs[:, 1] <= 0.1 + 1e-12) and np.all(tall.zs[:, 1] >= 0.3 - 1e-12)
    rng = np.random.default_rng(5)
    tried = 0
    for _ in range(300):
        v = str(rng.choice(["v0", "v1"]))
        target = str(rng.choice(list(rovers4.scene.objectives) + ["lander"]))
        box = rovers4.scene.target_box(target)
        x, y = rng.uniform(-2.4, 2.4, 2)
        conf = Conf(v, (x, y, math.atan2(box.y - y, box.x - x)))
        ray, check = geo.sight_line(v, target, conf)
        if ray is None or ray.kind == "image" and ray.pyramid is None:
            continue
        tried += 1
        if ray.kind == "image":
            assert not ray.pyramid.hits(low).any()
        else:
            from llmtamp.geometry.rays import segments_hit_boxes

            assert not segments_hit_boxes(ray.start[None], ray.end[None], low, S.COM_RAY_RADIUS).any()
    assert tried > 100
    # A com ray from the right room to the lander crosses the divider and is not blocked by it.
    conf = Conf("v0", (1.0, -2.0, math.pi))
    ray, check = geo.sight_line("v0", "lander", conf)
    assert ray.start[0] > 0 > ray.end[0] and check.reason != "not_visible"


def test_other_rover_blocks_a_ray_only_where_it_stands(rovers4):
    geo = RoverGeometry(rovers4.scene, np.random.default_rng(6))
    conf = Conf("v0", (1.0, -2.0, math.pi))
    ray, _ = geo.sight_line("v0", "lander", conf)
    cfree = rovers4.problem.stream_map["test-cfree-ray-conf"]
    on_ray = Conf("v1", (-0.6, -2.0 + S.CAMERA_OFFSET[1], 0.0))
    off_ray = Conf("v1", (-0.6, -1.0, 0.0))
    assert next(cfree.make(ray, "v1", on_ray)) == []
    assert next(cfree.make(ray, "v1", off_ray)) == [()]
    assert next(cfree.make(ray, "v0", Conf("v0", (1.0, -2.0, 0.0)))) == [()]  # its own rover


# ------------------------------------------------------------------------------------------- streams


def test_stream_outputs_satisfy_their_certificates(rovers4):
    geo = RoverGeometry(rovers4.scene, np.random.default_rng(8))
    q, y = _draw(rovers4, "obj-inv-visible", "v0", "o0")
    assert isinstance(q, Conf) and isinstance(y, Ray) and q.rover == "v0" and y.kind == "image"
    assert geo.check_conf("v0", q, "o0")[1].ok
    _, y2 = _draw(rovers4, "com-inv-visible", "v1", "lander")
    assert y2.kind == "com" and math.dist(y2.start[:2], y2.end[:2]) <= S.COM_RANGE
    rock = next(r for r in rovers4.scene.rocks if rovers4.scene.rocks[r].x > 0.3)
    (qa,) = _draw(rovers4, "sample-above", "v0", rock)
    assert np.allclose(qa.q[:2], (rovers4.scene.rocks[rock].x, rovers4.scene.rocks[rock].y))
    start = _starts(rovers4)["v0"]
    (t,) = _draw(rovers4, "sample-motion", "v0", start, q, calls=1)
    assert isinstance(t, Trajectory) and np.allclose(t.waypoints[0], start.q) and "wps" in repr(t)
    assert "trajectory of v0" in rovers4.describe_value(t) and "x=" in rovers4.describe_value(q)


def test_samplers_give_up_per_call_and_go_on_or_stop_when_impossible(rovers4):
    sc = rovers4.scene
    # The right-room rover can never image an objective on the left outer mound: the instance is dead at once.
    outer_left = next(o for o, m in sc.objective_mound.items() if sc.mounds[m].x < -1)
    assert list(rovers4.problem.stream_map["obj-inv-visible"].make("v0", outer_left)) == []
    left_rock = next(r for r, b in sc.rocks.items() if b.x < -0.3)
    assert list(rovers4.problem.stream_map["sample-above"].make("v0", left_rock)) == []
    # A possible one: some calls yield nothing (3 tries failed), later calls still yield.
    inner_right = next(o for o, m in sc.objective_mound.items() if 0 < sc.mounds[m].x < 1)
    it = rovers4.problem.stream_map["obj-inv-visible"].make("v0", inner_right)
    outcomes = [bool(next(it)) for _ in range(30)]
    assert any(outcomes) and not all(outcomes)


# ------------------------------------------------------------------------------------------- simulator


@pytest.fixture(scope="module")
def plan4(rovers4):
    return build_plan(rovers4)


def test_stream_built_plan_is_valid(rovers4, plan4):
    result = rovers4.simulate(plan4)
    assert result.valid, result.message


def test_simulator_names_the_first_invalid_step(rovers4, plan4):
    i = next(k for k, (n, _) in enumerate(plan4) if n == "calibrate")
    no_calibration = plan4[:i] + plan4[i + 1 :]
    res = rovers4.simulate(no_calibration)
    assert not res.valid and res.step == i and res.reason == "precondition" and "take_image" in res.message

    j = next(k for k, (n, _) in enumerate(plan4) if n == "move")
    name, (v, q1, t, q2) = plan4[j]
    wrong = plan4[:j] + [(name, (v, q1, t, Conf(v, q2.q + (0.5, 0.0, 0.0))))] + plan4[j + 1 :]
    res = rovers4.simulate(wrong)
    assert not res.valid and res.step == j and res.reason == "not_reachable" and f"step {j} move" in res.message

    post = next(iter(rovers4.scene.posts.values()))
    through = Trajectory(v, np.array([q1.q, [post.x, post.y, q1.q[2]], q1.q]))
    res = rovers4.simulate(plan4[:j] + [("move", (v, q1, through, q1))] + plan4[j:])
    assert not res.valid and res.step == j and res.reason == "collision" and "post" in res.message

    res = rovers4.simulate(plan4[:-1])
    assert not res.valid and res.step is None and res.reason == "goal" and "start" in res.message

    res = rovers4.simulate([("fly", ("v0",))])
    assert not res.valid and res.step == 0 and res.reason == "invalid_action"


def test_sight_lines_are_rechecked_against_the_other_rover(rovers4, plan4):
    # v0 goes first in the built plan; park v1 on v0's first com ray beforehand: that send must fail as blocked.
    k = next(i for i, (n, a) in enumerate(plan4) if n in ("send_image", "send_analysis") and a[0] == "v0")
    ray = plan4[k][1][2]
    geo = RoverGeometry(rovers4.scene, np.random.default_rng(0))
    start = _starts(rovers4)["v1"]
    spot = None
    for p in np.linspace(ray.start[:2], ray.end[:2], 80):
        q = Conf("v1", (p[0], p[1], 0.0))
        if p[0] < -0.3 and geo.check_conf("v1", q)[1].ok and geo.ray_hits_rover(ray, q.q):
            spot = q
            break
    assert spot is not None
    (t,) = _draw(rovers4, "sample-motion", "v1", start, spot, calls=1)
    res = rovers4.simulate([("move", ("v1", start, t, spot))] + plan4)
    assert not res.valid and res.step == k + 1 and res.reason == "blocked" and "v1" in res.message
    assert next(rovers4.problem.stream_map["test-cfree-ray-conf"].make(ray, "v1", spot)) == []


# ------------------------------------------------------------------------------------------- pictures


def test_pictures_are_written(rovers4, plan4, tmp_path):
    png = rovers4.render(tmp_path / "scene.png")
    plan_png = rovers4.render(tmp_path / "plan.png", plan4)
    with Image.open(png) as im:
        assert im.size[0] > 400 and im.size[1] > 400
    assert plan_png.stat().st_size > png.stat().st_size  # paths and cones drawn on top
    gif = rovers4.render_gif(tmp_path / "plan.gif", plan4[:6])
    with Image.open(gif) as im:
        assert im.n_frames == 7


def test_disc_regions_split_the_rooms_and_contain_planned_paths(rovers4):
    from scipy import ndimage

    from llmtamp.domains.rovers.regions import DiscRegions, _label_regions
    from llmtamp.geometry.turn_drive_turn import densify

    rng = np.random.default_rng(12)
    for _ in range(10):
        grid = rng.random((30, 41)) < 0.55
        ours, n = _label_regions(grid)
        ref, n_ref = ndimage.label(grid, structure=np.ones((3, 3)))
        assert n == n_ref and len(set(zip(ours.ravel().tolist(), ref.ravel().tolist()))) == n + 1

    regions = DiscRegions(rovers4.scene.fixed)
    starts = rovers4.scene.starts
    assert regions.separated(starts["v0"], starts["v1"])
    geo = RoverGeometry(rovers4.scene, np.random.default_rng(13))
    for v in ("v0", "v1"):
        for _ in range(5):
            q, _ = _draw(rovers4, "com-inv-visible", v, "lander")
            path = geo.planner.plan(starts[v], q.q)
            assert path is not None
            labels = {regions.label(p) for p in densify(path, 0.005, 0.05)}
            assert labels == {regions.label(starts[v])}
