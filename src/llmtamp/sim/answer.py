"""Answer one chat-completions conversation the way the simulated model would, from the prompt text alone.

The component is recognised from the system prompt's answer format: five `--Domain--:`... sections (MODEL),
`--Plan--:` with a values section (INTEGRATED), `--Plan--:` alone (PDDL), or a candidates header (POSES
samplers). Headers and value fields are read from the prompt, so the answers follow whichever prompt profile
asked. Every answer first plays the correct one (Fast Downward's plan, geometrically valid values, the right
abstraction), then applies the error model with the conversation's own random stream (see errormodel.py).
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass
from functools import lru_cache

from llmtamp.algorithms.optimistic import named_by
from llmtamp.planners.pool import PlannerPool
from llmtamp.sim import geometry, pddl_task
from llmtamp.sim.errormodel import calibrated
from llmtamp.sim.abstraction import write_abstraction
from llmtamp.sim.errormodel import ErrorModel, request_rng

PLAN = "--Plan--:"
MAX_REPLANS = 6  # INTEGRATED: plans tried without '#' values that no position satisfies
VALUE_HEADERS = ("--Values--:", "--Poses--:", "--Configurations--:")
SAMPLER_HEADERS = ("Candidates:", "Placements:", "Positions:")
FIELD_NAMES = {"x", "y", "z", "yaw", "theta", "θ", "surface_index"}
# both read requests a client sends: every separator and digit run can be matched one way only (linear time)
_FIELDS = re.compile(r"\(((?:[A-Za-zθ_]+(?:\s+|\s*,\s+))+[A-Za-zθ_]+)\)")
_COUNT = re.compile(r"(?<!\d)(\d+)\s+(?:[a-z]+\s+)?(?:candidates|placements|positions|configurations)\b", re.IGNORECASE)
_OPEN_VALUE = re.compile(r"^(#\S+) = ([\w-]+)\(([^)]*)\)(?::\s*\(([^)]*)\))?", re.MULTILINE)
_ALIAS = re.compile(r"^(\S+): the scene's (\S+)$", re.MULTILINE)
_MARGIN = re.compile(r"clear of every obstacle by ([\d.]+) m")
_BAND = re.compile(r"about ([\d.]+)-([\d.]+) m")
_WITHIN = re.compile(r"within ([\d.]+)(?: m)? of")
_AT = re.compile(r"(?:objective|lander|target)\s*(\S*)\s+at \(([-\d.]+), ([-\d.]+)\)")
_ATPOSE = re.compile(r"\batpose[( ]\s*([\w#-]+),?\s+([\w#-]+)\)")
_POSE_TEXT = re.compile(r"^(\S+): (\S+) at x=([-\d.]+) y=([-\d.]+) \S+ \S+ on (\S+)$", re.MULTILINE)
_TARGET = re.compile(r"Target point: \(([-\d.]+), ([-\d.]+)(?:, [-\d.]+)?\)(?: \((\S+)\))?")


@dataclass
class Answer:
    text: str
    thoughts: str = ""
    component: str = "other"  # what the prompt asked of the model (`component`), set by `respond`


def component(system: str) -> str:
    if "--Domain--:" in system and "--Streams--:" in system:
        return "model"
    if PLAN in system:
        return "integrated" if any(h in system for h in VALUE_HEADERS) else "pddl"
    if any(h in system for h in SAMPLER_HEADERS):
        return "sampling"
    return "other"


def _header(system: str, choices: tuple[str, ...]) -> str:
    """The header the prompt asks for: the one its text names last (answer formats come last)."""
    return max(choices, key=lambda h: system.rfind(h))


def respond(model: str, mode: str, seed: int | None, messages: list[dict], planners: PlannerPool,
            repeat: int = 0) -> Answer:
    """The answer to the last user turn of `messages` (OpenAI message dicts, system first if any), asked for the
    `repeat`-th time before; plans come from Fast Downward planners borrowed from `planners`."""
    rng = request_rng(seed, model, messages, repeat)
    system = "\n".join(m["content"] for m in messages if m["role"] == "system")
    users = [m["content"] for m in messages if m["role"] == "user"]
    kind = component(system)
    em = calibrated(ErrorModel.parse(model), kind, mode)
    rates = em.rates(mode)
    if kind == "model":
        answer = _model_answer(users[0], rates, rng)
    elif kind in ("pddl", "integrated"):
        answer = _plan_answer(kind, system, users, rates, rng, em, mode, planners)
    elif kind == "sampling":
        answer = _sampler_answer(system, users, rates, rng)
    else:
        answer = Answer("I can only answer planning, sampling and modelling prompts.")
    answer.component = kind
    return answer


# ---- PDDL and INTEGRATED ------------------------------------------------------------------------------------
def _thoughts(plan: list, em: ErrorModel, mode: str) -> str:
    if mode != "thinking":
        return ""
    words = max(1, em.thinking_tokens * 3 // 4)  # ~0.75 words a token
    out = []
    for i, step in enumerate(plan or [None]):
        what = pddl_task.action_text(step) if step else "the goal"
        out.append(f"Step {i + 1}: consider {what}; " + " ".join(["check", "preconditions", "and", "effects"] * (words // 4)))
    return "\n".join(out)


@lru_cache(maxsize=64)
def _planned(system: str, problem: str, planners: PlannerPool) -> tuple[pddl_task.Task, tuple | None]:
    """The task a prompt states and Fast Downward's plan for it, read and planned once per prompt: every turn of
    a chat (feedback, repeated asks) states the same task in its first user message, and a run asks many turns."""
    task = pddl_task.read_task(system, problem)
    plan = pddl_task.plan(task, planners)
    return task, (tuple(plan) if plan is not None else None)


def _plan_answer(
    kind: str, system: str, users: list[str], rates: dict, rng: random.Random, em: ErrorModel, mode: str, planners: PlannerPool
) -> Answer:
    try:
        task, first = _planned(system, users[0], planners)
    except pddl_task.PromptError as exc:
        return Answer(f"I cannot read the task: {exc}")
    plan = list(first) if first is not None else None
    values: list[str] = []
    for _ in range(MAX_REPLANS if kind == "integrated" else 0):
        if plan is None:
            break
        # a '#' value the plan needs but no position satisfies (e.g. a target in another room): plan without it
        values, missing = _values(system, system + "\n" + users[0], plan, rates, rng, attempt=len(users) - 1)
        if not missing:
            break
        task = pddl_task.without(task, missing)
        plan = pddl_task.plan(task, planners)
    if plan is None:
        return Answer("No sequence of the listed actions reaches the goal, so there is no plan.", _thoughts([], em, mode))
    thoughts = _thoughts(plan, em, mode)
    if rng.random() < rates["p_refuse"]:
        return Answer("I could not find a plan that reaches the goal.", thoughts)
    lines = [pddl_task.action_text(s) for s in plan]
    if rng.random() < rates["p_precondition"]:
        broken = pddl_task.breaks_precondition(task, plan)
        if broken is not None:
            lines = [pddl_task.action_text(s) for s in broken]
    # the rates added later draw only when set, so that every earlier spec replays the same random stream
    if rates["p_goal"] and rng.random() < rates["p_goal"] and len(lines) > 1:
        lines = lines[:-1]
    if rng.random() < rates["p_invalid"] and lines:
        i = rng.randrange(len(lines))
        lines[i] = _invalid(lines[i], set(task.ground))
    if rng.random() < rates["p_format"]:
        lines = [f"Step {i + 1}: {line.strip('()')}" for i, line in enumerate(lines)]
    text = ["Here is the plan.", PLAN, *lines]
    if kind == "integrated" and not (rates["p_omit_values"] and rng.random() < rates["p_omit_values"]):
        text += values
    return Answer("\n".join(text), thoughts)


def _invalid(line: str, ground: set[str]) -> str:
    """An action that is not in the list: the same action with its arguments reversed, or a made-up name."""
    parts = line.strip("()").split()
    if len(parts) > 2:
        reversed_ = "(" + " ".join([parts[0]] + parts[:0:-1]) + ")"
        if reversed_ not in ground:
            return reversed_
    return "(" + " ".join([parts[0] + "-fast"] + parts[1:]) + ")"


def _values(system: str, prompt: str, plan: list, rates: dict, rng: random.Random, attempt: int) -> tuple[list[str], set[str]]:
    """The values section(s): one line per '#' object of the plan that the prompt lists as still to be given,
    and the '#' objects for which no value satisfies the prompt.

    Our format puts every value under --Values--: as `(#OBJ INPUTS): (FIELDS)`; the reference's puts placements
    under --Poses--: as `(#p OBJ SURFACE): (x y z theta)` and rover configurations under --Configurations--: as
    `(#q ROVER #RAY TARGET): (x y)`; whichever headers the system prompt names are used."""
    used = {a for _, args in plan for a in args}
    alias = dict(_ALIAS.findall(prompt))
    scene = geometry.read_scene(prompt)
    entries: list[_Entry] = []
    missing: set[str] = set()
    open_values = _OPEN_VALUE.findall(prompt)
    for name, stream, inputs, fields in _stood_for(open_values, plan):
        if name not in used:
            continue
        args = inputs.split()
        real = [alias.get(a, a) for a in args]
        value = _propose(prompt, scene, stream, real, 1, attempt, rng, rates["p_collide"])
        if not value:
            missing.add(name)
            continue
        names = fields.split() if fields else ["x", "y", "yaw"]
        placement = bool(real) and real[0] in scene.blocks
        if placement and "--Poses--:" in system:
            header, names = "--Poses--:", ["x", "y", "z", "theta"]
        elif not placement and "--Configurations--:" in system:
            ray = next((a for _, step in plan if name in step for a in step[step.index(name) + 1:] if a.startswith("#")), "")
            header, names, args = "--Configurations--:", ["x", "y"], [args[0], ray, *args[1:]]
        else:
            header = "--Values--:"
        entries.append(_Entry(header, name, args, names, value[0], placement))
    # the rates added later draw only when set, so that every earlier spec replays the same random stream
    if rates["p_conflict"] and rng.random() < rates["p_conflict"]:
        _conflict(entries, prompt, plan, rng)
    sections: dict[str, list[str]] = {}
    for e in entries:
        sections.setdefault(e.header, []).append(
            f"({' '.join([e.name] + e.args)}): ({' '.join(_fmt(v) for v in _ordered(e.value, e.fields))})")
    if not sections:
        return [_header(system, VALUE_HEADERS)], missing
    return [line for header, lines in sections.items() for line in (header, *lines)], missing


@dataclass
class _Entry:
    """One value line of an INTEGRATED answer, before it is written."""

    header: str
    name: str
    args: list[str]  # the line's inputs as the prompt names them (block and surface for a placement)
    fields: list[str]
    value: tuple
    placement: bool


def _standing(prompt: str) -> dict[str, tuple[str, float, float]]:
    """Where each block stands at the prompt's state: block -> (surface, x, y), read from its `atpose` fact and
    the description of that pose (`v10: v2 at x=4.500 y=0.300 ... on v7`)."""
    described = {m.group(1): m.groups()[1:] for m in _POSE_TEXT.finditer(prompt)}
    out = {}
    for block, pose in _ATPOSE.findall(prompt):
        d = described.get(pose)
        if d is not None and d[0] == block:
            out[block] = (d[3], float(d[1]), float(d[2]))
    return out


def _conflict(entries: list[_Entry], prompt: str, plan: list, rng: random.Random) -> None:
    """Make the answer's placements unrefinable together while each still passes its local checks (on its
    surface, clear of fixed bodies): on each surface, a block takes the spot another block of the answer is given
    there, else the spot where another block stands on that surface while it is placed (the plan does not
    pick that block before). Every surface, since a shared '#' object gets a value per surface and only the
    engine's refinement tells which one the plan uses. A surface that offers neither (one block, no neighbour
    standing on it) keeps its values."""
    places = [e for e in entries if e.placement and len(e.args) >= 2]
    standing = _standing(prompt)
    for surface in dict.fromkeys(e.args[1] for e in places):  # every surface: the answer may give a shared '#'
        on = [e for e in places if e.args[1] == surface]  # object a value per surface, the plan uses one of them
        pairs = [(a, b) for i, a in enumerate(on) for b in on[i + 1:] if a.args[0] != b.args[0]]
        if pairs:
            a, b = pairs[rng.randrange(len(pairs))]
            b.value = (a.value[0], a.value[1], b.value[2])
            continue
        spots = []
        for e in on:
            step = next((i for i, (_, args) in enumerate(plan) if e.name in args and e.args[0] in args), len(plan))
            for block, (where, x, y) in standing.items():
                picked = any(act == "pick" and block in args for act, args in plan[:step])
                if block != e.args[0] and where == surface and not picked:
                    spots.append((e, x, y))
        if spots:
            e, x, y = spots[rng.randrange(len(spots))]
            e.value = (x, y, e.value[2])


def _stood_for(open_values: list[tuple[str, str, str, str]], plan: list) -> list[tuple[str, str, str, str]]:
    """The open values to answer: a shared '#' object is listed once per instance (`#o2 = sample-pose(v8 v16)`,
    `#o2 = sample-pose(v12 v16)`); of those, only the instances the plan's actions using it stand for."""
    by_name: dict[str, list[tuple[str, str, str, str]]] = {}
    for line in open_values:
        by_name.setdefault(line[0], []).append(line)
    out = []
    for name, lines in by_name.items():
        if len(lines) == 1:
            out += lines
            continue
        chosen: set[int] = set()
        for _, args in plan:
            if name in args:
                chosen.update(named_by(args, [tuple(line[2].split()) for line in lines]))
        out += [lines[i] for i in sorted(chosen)]
    return out


def _propose(prompt: str, scene: geometry.Scene, stream: str, inputs: list[str], count: int, attempt: int,
             rng: random.Random, p_collide: float) -> list[tuple]:
    if len(inputs) >= 2 and inputs[0] in scene.blocks and inputs[1] in scene.surfaces:
        return geometry.placements(scene, inputs[0], inputs[1], count, attempt, rng, p_collide)
    if len(inputs) >= 2 and inputs[0] in scene.starts:
        target = geometry.box_centre(scene, inputs[1])
        if target is None:
            return []
        return geometry.sight_positions(prompt, inputs[0], target, _band(prompt, stream, scene), _margin(prompt),
                                        count, attempt, rng, p_collide)
    return []


def _band(text: str, stream: str, scene: geometry.Scene) -> tuple[float, float]:
    """The distance band a sight request states (imaging 'about A-B m', communication 'within B m')."""
    about = text.find(f"value of {stream} means")
    facts = text.find(f"Facts for {stream}(")  # the reference's facts, per instance (protocol.prompt_hints = false)
    if about >= 0:
        part = text[about:].split("\n", 1)[0]
    elif facts >= 0:  # this stream's block: up to the next instance's facts
        end = text.find("\nFacts for ", facts + 1)
        part = text[facts:end if end >= 0 else len(text)]
    else:
        part = text
    m = _BAND.search(part)
    if m:
        return float(m.group(1)), float(m.group(2))
    m = _WITHIN.search(part)
    if m:
        hi = float(m.group(1))
        return (0.45, hi) if "lander" in part.lower() or "send data" in part.lower() else (0.35 * hi, hi)
    imaging, com = scene.ranges
    return (0.65, imaging) if "obj" in stream else (0.45, com)


def _margin(text: str) -> float:
    m = _MARGIN.search(text)
    return float(m.group(1)) if m else 0.02


def _ordered(value: tuple, names: list[str], z: float = 0.0) -> list[float]:
    """The value's numbers in the asked order (surface_index: 0, the one surface listed; z: 0, which the
    reference's reader ignores and recomputes)."""
    x, y, angle = value
    table = {"x": x, "y": y, "yaw": angle, "theta": angle, "θ": angle, "z": z}
    return [table.get(n.lower(), 0.0) for n in names]


def _fmt(v: float) -> str:
    return f"{v:.4f}"


# ---- POSES --------------------------------------------------------------------------------------------------
def _request_inputs(request: str, scene: geometry.Scene) -> tuple[str, list[str], tuple[float, float] | None]:
    """(stream kind, inputs, target position) of one sampler request, read from its words."""
    words = re.findall(r"[\w#-]+", request)
    block = next((w for w in words if w in scene.blocks), None)
    if block is not None:
        on = re.search(r"\bon (\w+)", request)
        surface = on.group(1) if on and on.group(1) in scene.surfaces else next((w for w in words if w in scene.surfaces), None)
        return "placement", [block, surface or ""], None
    rover = re.search(r"rover (\w+)", request)
    target = _AT.search(request)
    if rover and target:
        name = target.group(1) if target.group(1) and target.group(1) != "at" else ""
        return "sight", [rover.group(1), name], (float(target.group(2)), float(target.group(3)))
    target = _TARGET.search(request)
    if rover and target:
        return "sight", [rover.group(1), target.group(3) or ""], (float(target.group(1)), float(target.group(2)))
    return "unknown", [], None


def _field_names(text: str) -> list[str]:
    """The last parenthesised list of value fields in `text`, e.g. "(x, y, yaw)" or "(surface_index, yaw, x, y)"."""
    for group in reversed(_FIELDS.findall(text)):
        names = [f for f in re.split(r"[,\s]+", group) if f]
        if names and all(n.lower() in FIELD_NAMES for n in names):
            return names
    return []


def _sampler_answer(system: str, users: list[str], rates: dict, rng: random.Random) -> Answer:
    header = _header(system, SAMPLER_HEADERS)
    scene = geometry.read_scene(system + "\n" + "\n".join(users))  # objects in the order the chat names them
    request = users[-1]
    kind, inputs, target = _request_inputs(request, scene)
    names = _field_names(request) or _field_names(system) or ["x", "y", "yaw"]
    counts = _COUNT.findall(request) or _COUNT.findall(system)
    count = max(1, min(int(counts[-1]), 100)) if counts else 5
    attempt = sum(1 for u in users[:-1] if _request_inputs(u, scene)[1] == inputs)
    if rng.random() < rates["p_refuse"]:
        return Answer(f"I do not think a valid value exists.\n{header}\nnone")
    if kind == "placement":
        values = geometry.placements(scene, inputs[0], inputs[1], count, attempt, rng, rates["p_collide"])
    elif kind == "sight":
        assert target is not None  # _request_inputs gives every "sight" request a target
        lower = request.lower()
        stream = "com" if "lander" in lower or "send data" in lower else "obj"
        values = geometry.sight_positions(system + "\n" + "\n".join(users), inputs[0], target, _band(request, stream, scene),
                                          _margin(request + system), count, attempt, rng, rates["p_collide"])
    else:
        values = []
    if not values:
        return Answer(f"I found no value that satisfies the request.\n{header}\nnone")
    lines = ["(" + ", ".join(_fmt(v) for v in _ordered(value, names)) + ")" for value in values]
    if rng.random() < rates["p_format"]:
        lines = [line.replace(", ", " m, ", 1) for line in lines]
    return Answer("\n".join(["Candidates that satisfy the request:", header, *lines]))


# ---- MODEL --------------------------------------------------------------------------------------------------
def _model_answer(prompt: str, rates: dict, rng: random.Random) -> Answer:
    if rng.random() < rates["p_refuse"]:
        return Answer("--Cannot--:\nThe given functions do not seem enough to model this problem.")
    text = write_abstraction(prompt)
    if text is None:
        return Answer("--Cannot--:\nI know no abstraction for this problem with these functions.")
    if rng.random() < rates["p_format"]:
        text = text.replace("--Mapping--:", "Mapping (informal):", 1)
    return Answer(text)
