"""Scripted "models" for the LLM planner tests: they read the prompt they are sent and answer from it.

`FdResponder` rebuilds the PDDL task from the system prompt (predicates, axioms, actions) and the problem
message (objects, initial state, goal), solves it with Fast Downward and answers in the required format; so a
test passes only if the prompts carry everything a planner needs. For INTEGRATED it also gives a value for
every '#' value the plan needs, drawn from a fresh copy of the domain's engineered sampler.
"""

from __future__ import annotations

import re

from llmtamp.pddl.parser import parse_domain, parse_problem
from llmtamp.planners.fast_downward import FastDownwardPlanner
from llmtamp.sim.pddl_task import atom_form

_COST = re.compile(r"\(increase \(total-cost\) (?:\([^()]*\)|[-0-9.e]+)\)")
_REQ = ":strips :typing :equality :negative-preconditions :disjunctive-preconditions :existential-preconditions :derived-predicates :conditional-effects"


def section(text: str, title: str, until: str) -> str:
    m = re.search(re.escape(title) + r"[^\n]*\n(.*?)\n" + until, text, re.DOTALL)
    assert m, f"prompt lacks {title!r}"
    return m.group(1).strip()


def rebuild_task(system: str, prompt: str):
    """(domain, problem) from the prompts, action costs dropped (FD plans with unit costs)."""
    preds = section(system, "Predicates:", r"\nDerived predicates")
    axioms = section(system, "Derived predicates", r"\nActions:")
    actions = section(system, "Actions:", r"\n(?:Each problem|Action costs|A fact)")
    axioms = "" if axioms == "(none)" else axioms
    name = re.search(r"Domain: (\S+)", system).group(1)
    domain_text = f"(define (domain {name}) (:requirements {_REQ}) (:predicates {preds}) {axioms} {_COST.sub('', actions)})"
    domain = parse_domain(domain_text, "prompt-domain")
    objects = section(prompt, "Objects:", r"\nInitial state:").replace(": object", "")
    init = "\n".join(atom_form(line) for line in section(prompt, "Initial state:", r"\nGoal").splitlines())
    goal = "\n".join(atom_form(line) for line in section(prompt, "Goal", r"\nValid ground action").splitlines()
                     if line.strip() != "Conjunction")
    problem_text = (
        f"(define (problem p) (:domain {name}) (:objects {'' if objects == '(none)' else objects}) "
        f"(:init {'' if init == '(none)' else init}) (:goal (and {goal})))"
    )
    return domain, parse_problem(problem_text, domain, "prompt-problem")


class FdResponder:
    """Callable responder `(role, system, messages) -> str` answering every planning request with FD's plan."""

    def __init__(self, domain_instance=None, *, fixed: dict | None = None, mangles: list | None = None,
                 reference: bool = False):
        self.reference = reference  # answer INTEGRATED values in the reference's --Poses--: format
        self.fd = FastDownwardPlanner()
        self.instance = domain_instance
        self.fixed = dict(fixed or {})  # (stream, input names) -> numbers to give instead of a sampled value
        self.mangles = list(mangles or [])  # answer -> wrong answer, applied to the first answers with a plan
        self.calls = 0
        self.samplers: dict = {}

    def __call__(self, role: str, system: str, messages: list[dict]) -> str:
        self.calls += 1
        if role == "sampling":
            return placements(messages[-1]["content"])
        first = messages[0]["content"]
        domain, problem = rebuild_task(system, first)
        result = self.fd.solve(domain, problem, time_limit=30)
        if not result.solved:
            return "I do not see any plan that reaches the goal with these action instances."
        lines = ["Here is my plan.", "--Plan--:"] + [f"({' '.join((n,) + a)})" for n, a in result.plan]
        if role == "integrated":
            values = self.values(first, result.plan)
            reference = self.reference or "--Poses--:" in system  # the header the prompt asks for
            if reference:  # (#p b s): (x y yaw) -> (x y z theta), z ignored by the reader
                values = [re.sub(r": \(([^ ]+) ([^ ]+) ([^ )]+)\)$", r": (\1 \2 0.5 \3)", v) for v in values]
            lines += ["--Poses--:" if reference else "--Values--:"] + values
        answer = "\n".join(lines)
        return self.mangles.pop(0)(answer) if self.mangles else answer

    def values(self, prompt: str, plan) -> list[str]:
        used = {a for _, args in plan for a in args if a.startswith("#")}
        alias = dict(re.findall(r"^(\S+): the scene's (\S+)$", prompt, re.MULTILINE))
        out = []
        for m in re.finditer(r"^(#\S+) = ([\w-]+)\(([^)]*)\): \(([^)]*)\)$", prompt, re.MULTILINE):
            name, stream, inputs, fields = m.group(1), m.group(2), tuple(m.group(3).split()), m.group(4).split()
            if name not in used:
                continue
            key = (stream, inputs)
            if key in self.fixed:
                out.append(f"({name} {' '.join(inputs)}): ({' '.join(map(str, self.fixed[key]))})")
                continue
            if key not in self.samplers:
                fn = {k.lower(): v for k, v in self.instance.problem.stream_map.items()}[stream]
                self.samplers[key] = fn.make(*(alias.get(n, n) for n in inputs))
            batch = []
            while not batch:
                batch = next(self.samplers[key])
            value = batch[0]
            nums = numbers_of(value, fields)
            out.append(f"({name} {' '.join(inputs)}): ({' '.join(f'{x:.6f}' for x in nums)})")
        return out

    def close(self) -> None:
        self.fd.close()


def numbers_of(value: tuple, fields: list[str]) -> list[float]:
    """The answer numbers of an engineered stream output (a pose: x y yaw; a rover conf: x y theta)."""
    first = value[0]
    if hasattr(first, "q"):
        return list(first.q)[: len(fields)]
    aliases = {"theta": "yaw"}  # the reference format's (x y z theta): z is ignored by the reader
    return [0.0 if f == "z" else float(getattr(first, aliases.get(f, f))) for f in fields]


def placements(request: str) -> str:
    """Answer a POSES placement request from the surface rectangle it names: three mutually clear slots
    (as for three blocks on the plate), then two more. A request in our words gets `Candidates:` (x, y, yaw);
    one in the reference's (numbered surface AABBs) gets `Placements:` (surface index, yaw, x, y)."""
    m = re.search(r"resting on \S+ \(centre \(([-0-9.]+), ([-0-9.]+)\), size ([0-9.]+) x ([0-9.]+)\)", request)
    ref = re.search(r"^0: \S+ \(\(([-0-9.]+), ([-0-9.]+)\), \(([-0-9.]+), ([-0-9.]+)\)\)", request, re.MULTILINE)
    assert m or ref, f"not a placement request: {request[:200]!r}"
    if m:
        cx, cy, w, h = map(float, m.groups())
    else:
        x0, y0, x1, y1 = map(float, ref.groups())
        cx, cy, w, h = (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0
    a, b = 0.26 * w, 0.26 * h
    slots = [(cx - a, cy - b), (cx + a, cy - b), (cx, cy + b), (cx - a, cy + b), (cx + a, cy + b)]
    if m:
        return "\n".join(["Candidates:"] + [f"({x:.4f}, {y:.4f}, 0.0)" for x, y in slots])
    return "\n".join(["Placements:"] + [f"(0, 0.0, {x:.4f}, {y:.4f})" for x, y in slots])
