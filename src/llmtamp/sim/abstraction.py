"""MODEL answers: a PDDLStream abstraction written for the problem a MODEL prompt describes.

The simulator plays a model that knows the standard pick-and-place abstraction (mobile manipulator: base
motions, picks and places with grasps, inverse kinematics, collision tests; the project's own
`domains/pick_place/*.pddl`, read as static text, is that knowledge). It answers when the prompt's actions and
functions are the ones that abstraction uses, and writes the instance from the prompt: named values ("q0 = base
at ...", "p1 = b2 at ... on table"), symbols with their unary facts, blocks, surfaces and types from the scene
text, and the goal from its words ("all N blocks on the plate", "some green block on the plate"). Any other
problem gets `--Cannot--:` (the simulator knows no other abstraction; MODEL is run on blocked and packing).
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources

from llmtamp.sim.geometry import read_scene

_FUNCTION = re.compile(r"^\s*([A-Za-z][\w-]*)\(([^)]*)\)(?:\s*->\s*\(([^)]*)\))?:", re.MULTILINE)
_ACTION = re.compile(r"^\s*\((\w[\w-]*)((?:\s+\?\w+)*)\)", re.MULTILINE)
_VALUE = re.compile(r"^\s*(\w+) = (.*)$", re.MULTILINE)
_SYMBOL = re.compile(r"^\s{2}(\S+)(?: \(([^)]*)\))?\s*$")


@cache
def _knowledge() -> tuple[str, str]:
    pkg = resources.files("llmtamp.domains.pick_place")
    return pkg.joinpath("domain.pddl").read_text(), pkg.joinpath("stream.pddl").read_text()


def _between(text: str, start: str, stop: str) -> str:
    i = text.find(start)
    if i < 0:
        return ""
    j = text.find(stop, i + len(start))
    return text[i + len(start): j if j >= 0 else None]


def _names(pddl: str, keyword: str) -> set[str]:
    return {m.lower() for m in re.findall(rf"\({re.escape(keyword)}\s+\(?([\w-]+)", pddl)}


def write_abstraction(prompt: str) -> str | None:
    """The five answer sections for the problem `prompt` describes, or None when it is not pick and place."""
    domain, streams = _knowledge()
    offered = {m.group(1).lower() for m in _FUNCTION.finditer(prompt)}
    actions = {m.group(1).lower() for m in _ACTION.finditer(_between(prompt, "Actions the simulator", "Write the"))}
    declared = _names(streams, ":stream") | _names(streams, ":function")
    if not actions or actions != _names(domain, ":action") or not declared <= offered:
        return None
    scene = read_scene(prompt)
    init = ["(CanMove)"]
    blocks, surfaces = list(scene.blocks), list(scene.surfaces)
    poses: dict[str, str] = {}
    for name, text in _VALUE.findall(_between(prompt, "Named initial values", "Available functions")):
        if text.startswith("base at"):
            init += [f"(BConf {name})", f"(AtBConf {name})"]
            continue
        m = re.match(r"(\S+) at .* on (\S+)$", text)
        if m and m.group(1) in scene.blocks:
            poses[m.group(1)] = name
            init += [f"(Pose {m.group(1)} {name})", f"(AtPose {m.group(1)} {name})",
                     f"(Supported {m.group(1)} {name} {m.group(2)})"]
    types = dict(re.findall(r"^\s*(\S+): [\d.]+ x [\d.]+ x [\d.]+ \([^),]*, type (\w+)\)", prompt, re.MULTILINE))
    arms, loose = [], []
    for line in _between(prompt, "Symbols", "Named initial values").splitlines()[1:]:
        m = _SYMBOL.match(line)
        if not m:
            continue
        symbol, tags = m.group(1), [t.strip() for t in (m.group(2) or "").split(",") if t.strip()]
        init += [f"({t} {symbol})" for t in tags]
        if "Arm" in tags:
            arms.append(symbol)
        elif not tags and symbol not in surfaces and symbol not in types.values():
            loose.append(symbol)
    for arm in arms:  # the arm's one named configuration (its carry posture)
        init += [f"(AConf {arm} {c})" for c in loose] + [f"(AtAConf {arm} {c})" for c in loose]
    init += [f"(Type {b} {t})" for b, t in types.items()]
    init += [f"(Stackable {b} {s})" for b in blocks for s in surfaces]
    goal = _goal(prompt, blocks)
    if goal is None:
        return None
    mapping = [f"{n} -> {n}" for n in sorted(declared)]
    return "\n".join([
        "I use the standard pick-and-place abstraction.",
        "--Domain--:", domain.strip(),
        "--Streams--:", streams.strip(),
        "--Mapping--:", *mapping,
        "--Init--:", *init,
        "--Goal--:", goal,
    ])


def _goal(prompt: str, blocks: list[str]) -> str | None:
    words = _between(prompt, "The problem:", "\n").lower()
    m = re.search(r"all \d+ blocks on the (\w+)", words)
    if m:
        return " ".join(f"(On {b} {m.group(1)})" for b in blocks)
    m = re.search(r"some (\w+) block on the (\w+)", words)
    if m:
        return f"(exists (?g) (and (Type ?g {m.group(1)}) (On ?g {m.group(2)})))"
    return None
