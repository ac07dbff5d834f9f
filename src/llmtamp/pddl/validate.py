"""Sequential plan validator that explains failures in terms an LLM (or a person) can act on.

On failure it names the step and the exact unsatisfied literals: the ground top-level conjuncts of the
precondition (or goal) that are false in the state where they were needed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from llmtamp.errors import ParseError
from llmtamp.pddl.model import And, Atom, Domain, Formula, NumericFact, Problem
from llmtamp.pddl.semantics import Evaluator, Universe, apply_action, substitute
from llmtamp.pddl.sexpr import SList, Sym, read_sexprs
from llmtamp.pddl.writer import write_formula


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


def parse_plan(text: str, file: str | None = None) -> list[tuple[str, tuple[str, ...]]]:
    """Read one `(action arg ...)` per line; `;` comments (e.g. FD's `; cost = 3`) are ignored."""
    plan = []
    for expr in read_sexprs(text, file):
        if not isinstance(expr, SList) or not expr or not all(isinstance(t, Sym) for t in expr):
            line, col = getattr(expr, "line", None), getattr(expr, "col", None)
            raise ParseError("expected (action arg ...) with plain names", file, line, col)
        plan.append((expr[0].lower(), tuple(t.lower() for t in expr[1:])))
    return plan


def ground_text(f: Formula, binding: dict[str, str]) -> str:
    return write_formula(substitute(f, binding))


def unsatisfied_conjuncts(ev: Evaluator, f: Formula, binding: dict[str, str]) -> list[str]:
    parts = list(f.parts) if isinstance(f, And) else [f]
    return [ground_text(p, binding) for p in parts if not ev.holds(p, binding)]


def validate_plan(domain: Domain, problem: Problem, plan: list[tuple[str, tuple[str, ...]]]) -> ValidationResult:
    universe = Universe(domain, problem.objects)
    known = set(universe.type_of)
    state = {(a.pred,) + a.args for a in problem.init if isinstance(a, Atom)}
    numeric = {(f.term.name,) + f.term.args: f.value for f in problem.init if isinstance(f, NumericFact)}
    uses_costs = problem.metric is not None
    cost = 0.0
    for i, (name, args) in enumerate(plan):
        action = domain.action(name)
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
            if p.type not in domain.supertypes(universe.type_of[a]):
                return ValidationResult(False, None, i, "bad_arguments", [], f"step {i + 1}: {a} is not a {p.type}")
        ev = Evaluator(domain, universe, state)
        binding = dict(zip([p.name for p in action.params], args))
        if not ev.holds(action.precondition, binding):
            missing = unsatisfied_conjuncts(ev, action.precondition, binding)
            step = f"({' '.join((name,) + args)})"
            return ValidationResult(
                False, None, i, "precondition", missing,
                f"step {i + 1} {step}: unsatisfied precondition {' '.join(missing)}",
            )
        state, eff = apply_action(ev, action, args, state)
        for term in eff.cost_terms:
            if isinstance(term, float):
                cost += term
            elif term in numeric:
                cost += numeric[term]
            else:
                text = "(" + " ".join(term) + ")"
                return ValidationResult(False, None, i, "undefined_cost", [text], f"step {i + 1}: no value for {text}")
    ev = Evaluator(domain, universe, state)
    if not ev.holds(problem.goal, {}):
        missing = unsatisfied_conjuncts(ev, problem.goal, {})
        return ValidationResult(False, None, None, "goal", missing, f"goal not reached: unsatisfied {' '.join(missing)}")
    return ValidationResult(True, cost if uses_costs else float(len(plan)), None, "ok", [], "plan is valid")


