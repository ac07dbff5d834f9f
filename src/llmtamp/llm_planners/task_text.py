"""PDDL domains and tasks as prompt text: the compiled domain's parts, objects, facts, goal literals, actions.

The PDDL and INTEGRATED components show the model the domain the engine plans with (negated tests compiled
to `failed--TEST` facts, BILEVEL's `blocks--ACTION` constraints), so every rule it is told about is one the
checker applies. Numeric facts are left out: costs are not the PDDL component's business.
"""

from __future__ import annotations

from llmtamp.algorithms.compile import FAILED_PREFIX
from llmtamp.algorithms.failure_constraints import BLOCKS_PREFIX
from llmtamp.pddl.model import And, Atom, Domain, Formula, Not, Param, Problem
from llmtamp.pddl.writer import write_action, write_axiom, write_formula, write_params


def _head(name: str, params: tuple[Param, ...]) -> str:
    return f"({' '.join([name] + ([write_params(params)] if params else []))})"


def domain_fields(domain: Domain, notes: bool = True) -> dict[str, str]:
    """Fields of the *_system templates: domain_name, predicates, axioms, actions, notes (what the engine's
    `failed--` and `blocks--` facts mean; left out under `protocol.prompt_hints = false`, as the reference
    explained neither)."""
    preds = [_head(p.name, p.params) for p in domain.predicates]
    lines = notes_for(domain) if notes else []
    return {
        "domain_name": domain.name,
        "predicates": "\n".join(preds) or "(none)",
        "axioms": "\n".join(write_axiom(ax).strip() for ax in domain.axioms) or "(none)",
        "actions": "\n".join(write_action(a).strip() for a in domain.actions),
        "notes": ("\n" + "\n".join(lines) + "\n") if lines else "",
    }


def notes_for(domain: Domain) -> list[str]:
    notes = []
    if any(p.name.startswith(FAILED_PREFIX) for p in domain.predicates):
        notes.append(
            f"A fact ({FAILED_PREFIX}TEST args) records that the geometric test TEST was computed for those "
            "arguments and failed (for example, two placements collide); such facts can only appear in the "
            "initial state."
        )
    if any(p.name.startswith(BLOCKS_PREFIX) for p in domain.predicates):
        notes.append(
            f"A fact ({BLOCKS_PREFIX}ACTION ...) records that an object is in the way of that action; it is removed "
            "when the object is moved, so move the blocking object first."
        )
    return notes


def goal_literals(goal: Formula) -> list[str]:
    """The goal's top-level conjuncts as text (the goal formula itself, never a compiled axiom atom)."""
    parts = goal.parts if isinstance(goal, And) else (goal,)
    return [write_formula(p) for p in parts]


def atoms(problem: Problem, style: str = "pddl") -> list[str]:
    """The initial facts as prompt lines: `(pred a b)`, or (style "atoms") `Atom pred(a, b)`, the rendering of
    PDDLStream's translator that the reference's prompts showed."""
    facts = [f for f in problem.init if isinstance(f, Atom)]
    if style == "atoms":
        return sorted(atom_text(f) for f in facts)
    return sorted(str(f) for f in facts)


def atom_text(atom: Atom) -> str:
    return f"Atom {atom.pred}({', '.join(atom.args)})"


def _goal_atoms_text(goal: Formula) -> str:
    """The goal as the reference's prompts showed it: `Conjunction` over `Atom` / `NegatedAtom` lines."""
    parts = goal.parts if isinstance(goal, And) else (goal,)
    lines = []
    for p in parts:
        if isinstance(p, Atom):
            lines.append("    " + atom_text(p))
        elif isinstance(p, Not) and isinstance(p.arg, Atom):
            lines.append("    Negated" + atom_text(p.arg))
        else:
            lines.append("    " + write_formula(p))
    return "\n".join(["Conjunction", *lines]) if len(parts) > 1 else lines[0].strip()


def action_text(name: str, args: tuple[str, ...]) -> str:
    return "(" + " ".join((name,) + tuple(args)) + ")"


def problem_fields_actions(ground_actions: list[str], style: str = "pddl") -> list[str]:
    """The ground instances as listed: one per line, doubled parentheses in the reference's rendering."""
    return [f"({a})" for a in ground_actions] if style == "atoms" else list(ground_actions)


def problem_fields(problem: Problem, ground_actions: list[str], style: str = "pddl") -> dict[str, str]:
    """Fields of pddl_problem: objects, init, goal, n_actions, actions. `style` (protocol.task_rendering):
    "pddl" (ours) or "atoms" (the reference's: `NAME: object` lines, `Atom pred(a, b)` facts, a `Conjunction`
    goal, instances in doubled parentheses)."""
    if style == "atoms":
        return {
            "objects": "\n".join(f"{p.name}: object" for p in sorted(problem.objects, key=lambda o: o.name)) or "(none)",
            "init": "\n".join(atoms(problem, style)) or "(none)",
            "goal": _goal_atoms_text(problem.goal),
            "n_actions": str(len(ground_actions)),
            "actions": "\n".join(problem_fields_actions(ground_actions, style)) or "(none)",
        }
    return {
        "objects": " ".join(p.name for p in problem.objects) or "(none)",
        "init": "\n".join(atoms(problem)) or "(none)",
        "goal": "\n".join(goal_literals(problem.goal)),
        "n_actions": str(len(ground_actions)),
        "actions": "\n".join(ground_actions) or "(none)",
    }
