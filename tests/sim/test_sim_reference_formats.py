"""Answers in the reference's formats (Placements: / Positions: / --Poses--: / --Configurations--:), read from
prompts worded as the reference's: the headers and fields come from the prompt, the geometry from its AABBs."""

from __future__ import annotations

import math
import re

from llmtamp.sim.answer import respond

PLACEMENT_SYSTEM = """You are an expert in geometric reasoning: you find stable placements of objects on surfaces.
Surfaces are given as axis-aligned bounding boxes (AABBs); the object by the x and y sizes of its AABB.
Give 50 stable placements per request, spread over many positions. Then write the header line
Placements:
followed by one placement per line, (surface_index, yaw, x, y), with the yaw in radians, for example
(0, 0.1, 0.2, 0.3)
"""


def _request(block: str) -> str:
    return ("Request 1: Surfaces ((lower_x, lower_y), (upper_x, upper_y)):\n"
            "0: plate ((-0.135, -0.135), (0.135, 0.135))\n"
            f"Object {block} extents (size_x, size_y): (0.070, 0.070)\n\n"
            "Give 50 placements (surface_index, yaw, x, y) under the header Placements:")


def _tuples(text: str, header: str) -> list[tuple[float, ...]]:
    body = text.split(header, 1)[1]
    return [tuple(float(v) for v in re.split(r"[,\s]+", m.strip())) for m in re.findall(r"\(([^()]*)\)", body)]


def test_reference_placements_fit_the_surface_and_keep_blocks_apart(planners):
    firsts = []
    users = []
    for block in ("b1", "b2", "b3"):
        users.append(_request(block))
        messages = [{"role": "system", "content": PLACEMENT_SYSTEM}]
        for i, u in enumerate(users):
            messages.append({"role": "user", "content": u})
            if i < len(users) - 1:
                messages.append({"role": "assistant", "content": "Placements:\n(0, 0, 0, 0)"})
        answer = respond("sim:ideal", "direct", 0, messages, planners)
        values = _tuples(answer.text, "Placements:")
        assert len(values) == 50 and all(len(v) == 4 and v[0] == 0 for v in values)
        assert all(abs(x) <= 0.135 - 0.035 and abs(y) <= 0.135 - 0.035 for _, _, x, y in values)
        firsts.append(values[0][2:])
    for a in range(3):
        for b in range(a + 1, 3):
            assert math.dist(firsts[a], firsts[b]) >= 0.1  # each block its own slot, fingers' room between


SIGHT_SYSTEM = """You are an expert in geometric reasoning: you find base positions (x y) from which a rover sees a target.
Maximum distance from the rover to the target: 2.
Fixed obstacles ((lower_x, lower_y), (upper_x, upper_y)):
  wall_north: ((-2.550, 2.450), (2.550, 2.550))
  post0: ((1.485, 1.973), (1.585, 2.073))
Give 3 positions per request. Then write the header line
Positions:
followed by one position per line, (x, y), for example
(0.1, 0.2)
"""


def test_reference_positions_are_in_range_and_clear(planners):
    request = ("Request 1: The base of rover v0 can only be placed within x in [-2.5, 2.5], y in [-2.5, 2.5], theta in "
               "[-pi, pi].\nTarget point: (1.994, 2.159, 0.200) (o1); the base must be within 2 of it\n\n"
               "Give 3 positions (x, y) under the header Positions:")
    answer = respond("sim:ideal", "direct", 0, [{"role": "system", "content": SIGHT_SYSTEM},
                                                {"role": "user", "content": request}], planners)
    values = _tuples(answer.text, "Positions:")
    assert len(values) == 3 and all(len(v) == 2 for v in values)
    for x, y in values:
        assert 0.6 <= math.dist((x, y), (1.994, 2.159)) <= 2.0 and abs(x) < 2.5 and y < 2.45 - 0.2
        assert not (1.485 - 0.2 < x < 1.585 + 0.2 and 1.973 - 0.2 < y < 2.073 + 0.2)


def test_refusal_and_format_errors_in_the_asked_format(planners):
    messages = [{"role": "system", "content": PLACEMENT_SYSTEM}, {"role": "user", "content": _request("b1")}]
    refused = respond("sim:p_refuse=1", "direct", 0, messages, planners).text
    assert refused.split("Placements:", 1)[1].strip() == "none"
    garbled = respond("sim:p_format=1", "direct", 0, messages, planners).text
    assert " m," in garbled.split("Placements:", 1)[1]
