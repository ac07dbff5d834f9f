"""Sequential plan validator that explains failures in terms an LLM (or a person) can act on.

On failure it names the step and the exact unsatisfied literals: the ground top-level conjuncts of the
precondition (or goal) that are false in the state where they were needed.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from llmtamp.errors import ParseError
from llmtamp.pddl.model import AddEffect, And, Atom, DelEffect, Domain, Formula, NumericFact, Problem
from llmtamp.pddl.semantics import Evaluator, StateIndex, Universe, apply_action, substitute
from llmtamp.pddl.walk import effect_leaves
from llmtamp.pddl.writer import write_formula
from llmtamp.text import without_bom


@dataclass
class ValidationResult:
    valid: bool
    cost: float | None = None
    failed_step: int | None = None  # 0-based index of the failing action, None for a goal failure
    reason: str = ""  # "ok", "unknown_action", "bad_arguments", "precondition", "goal", "undefined_cost"
    unsatisfied: list[str] = field(default_factory=list)
    message: str = ""

    def to_json(self) -> dict:
        return {
            "valid": self.valid,
            "cost": self.cost,
            "failed_step": self.failed_step,
            "reason": self.reason,
            "unsatisfied": list(self.unsatisfied),
        }


_PLAN_TOKEN = re.compile(r"[()]|;[^\n]*|[^\s();]+")


def iter_plan(text: str, file: str | None = None) -> Iterator[tuple[str, tuple[str, ...]]]:
    """The steps of a plan text, one `(action arg ...)` each; `;` comments (e.g. FD's `; cost = 3`) are ignored.
    A generator over the text, holding one step at a time, so a plan of millions of steps needs no more memory
    than its text."""
    text = without_bom(text)

    def error(msg: str, pos: int) -> ParseError:
        line = text.count("\n", 0, pos) + 1
        return ParseError(msg, file, line, pos - (text.rfind("\n", 0, pos) + 1) + 1)

    step: list[str] | None = None
    start = 0
    for m in _PLAN_TOKEN.finditer(text):
        tok = m.group()
        if tok[0] == ";":
            continue
        if not tok.isprintable():  # first, so a stray byte order mark or control character is named wherever it is
            raise error(f"invalid character in token {tok!r}", m.start())
        if tok == "(":
            if step is not None:
                raise error("expected (action arg ...) with plain names", start)
            step, start = [], m.start()
        elif tok == ")":
            if step is None:
                raise error("unexpected ')'", m.start())
            if not step:
                raise error("expected (action arg ...) with plain names", start)
            yield step[0], tuple(step[1:])
            step = None
        elif step is None:
            raise error("expected (action arg ...) with plain names", m.start())
        else:
            step.append(tok.lower())
    if step is not None:
        raise error("unclosed '(' (missing ')')", start)


def parse_plan(text: str, file: str | None = None) -> list[tuple[str, tuple[str, ...]]]:
    """All steps of a plan text (see iter_plan)."""
    return list(iter_plan(text, file))


def ground_text(f: Formula, binding: dict[str, str]) -> str:
    return write_formula(substitute(f, binding))


def unsatisfied_conjuncts(ev: Evaluator, f: Formula, binding: dict[str, str]) -> list[str]:
    parts = list(f.parts) if isinstance(f, And) else [f]
    return [ground_text(p, binding) for p in parts if not ev.holds(p, binding)]


def validate_plan(domain: Domain, problem: Problem, plan: Iterable[tuple[str, tuple[str, ...]]]) -> ValidationResult:
    """Simulate `plan` (any iterable of steps, consumed once) from the initial state."""
    universe = Universe(domain, problem.objects)
    known = set(universe.type_of)
    # atoms no action adds or deletes are indexed once, shared by every step's evaluator (a bound TAMP plan's
    # task holds thousands of static facts; re-indexing them per step was most of a validation)
    changed = {leaf.atom.pred for a in domain.actions for leaf, _, _ in effect_leaves(a.effect)
               if isinstance(leaf, (AddEffect, DelEffect))}
    atoms = [(a.pred,) + a.args for a in problem.init if isinstance(a, Atom)]
    static = StateIndex(a for a in atoms if a[0] not in changed)
    state = {a for a in atoms if a[0] in changed}
    numeric = {(f.term.name,) + f.term.args: f.value for f in problem.init if isinstance(f, NumericFact)}
    uses_costs = problem.metric is not None
    actions = {a.name: a for a in domain.actions}
    cost = 0.0
    steps = 0
    for i, (name, args) in enumerate(plan):
        steps = i + 1
        action = actions.get(name)
        if action is None:
            return ValidationResult(False, None, i, "unknown_action", [], f"step {i + 1}: unknown action {name!r}")
        if len(args) != len(action.params):
            return ValidationResult(
                False, None, i, "bad_arguments", [],
                f"step {i + 1}: {name} takes {len(action.params)} arguments, got {len(args)}",
            )
        for p, a in zip(action.params, args):
            if a not in known:
                return ValidationResult(False, None, i, "bad_arguments", [], f"step {i + 1}: unknown object {a!r}")
            if not universe.is_a(a, p.type):
                return ValidationResult(False, None, i, "bad_arguments", [], f"step {i + 1}: {a} is not a {p.type}")
        ev = Evaluator(domain, universe, state, shared=static)
        binding = dict(zip([p.name for p in action.params], args))
        if not ev.holds(action.precondition, binding):
            missing = unsatisfied_conjuncts(ev, action.precondition, binding)
            step = f"({' '.join((name,) + args)})"
            return ValidationResult(
                False, None, i, "precondition", missing,
                f"step {i + 1} {step}: unsatisfied precondition {' '.join(missing)}",
            )
        state, eff = apply_action(ev, action, args, state)
        for term in eff.cost_terms if uses_costs else ():  # without a metric costs are not read (Fast Downward)
            if isinstance(term, float):
                cost += term
            elif term in numeric:
                cost += numeric[term]
            else:
                text = "(" + " ".join(term) + ")"
                return ValidationResult(False, None, i, "undefined_cost", [text], f"step {i + 1}: no value for {text}")
    ev = Evaluator(domain, universe, state, shared=static)
    if not ev.holds(problem.goal, {}):
        missing = unsatisfied_conjuncts(ev, problem.goal, {})
        return ValidationResult(False, None, None, "goal", missing, f"goal not reached: unsatisfied {' '.join(missing)}")
    return ValidationResult(True, cost if uses_costs else float(steps), None, "ok", [], "plan is valid")


