"""Read a PDDL task out of a planning prompt's text and plan it with Fast Downward.

The simulator sees only what a model sees: the system prompt (the domain's actions and derived predicates
written as PDDL) and the first user message (objects, initial facts, goal literals, the ground action list).
It does not depend on the wording around them: every `(:action ...)` and `(:derived ...)` form is taken from
the system text, and the facts, goal and ground actions from the sections of the problem text whose header
names them ("Initial state", "Goal", "... action instances ..."), or from PDDL `(:init ...)` / `(:goal ...)`
forms when the prompt carries a problem file. Predicates are declared from their use. Action costs are
dropped (the prompts leave numeric facts out), so Fast Downward finds a shortest plan.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

from llmtamp.errors import LlmTampError
from llmtamp.pddl.model import Atom, Domain, Problem
from llmtamp.pddl.parser import parse_domain, parse_problem
from llmtamp.pddl.sexpr import SExpr, SList, read_sexprs
from llmtamp.pddl.validate import validate_plan
from llmtamp.planners.pool import PlannerPool

_REQUIREMENTS = (
    ":strips :typing :equality :negative-preconditions :disjunctive-preconditions :existential-preconditions "
    ":universal-preconditions :derived-predicates :conditional-effects"
)
_COST = re.compile(r"\(\s*increase\s+\(\s*total-cost\s*\)\s+(?:\([^()]*\)|[-0-9.eE]+)\s*\)", re.IGNORECASE)
_HEADER = re.compile(r"^\s*([A-Za-z][^:()]{0,80}?)\s*(?:\([^)]*\))?\s*:\s*$")
_CONNECTIVES = {"and", "or", "not", "imply", "exists", "forall", "when", "="}
# a flat atom whose words the s-expression reader would split the same way (single spaces, no '?' ';' '"')
_FLAT = re.compile(r'\((?:[^\s()?;"]+ )*[^\s()?;"]+\)')


class PromptError(LlmTampError):
    """The prompt does not hold a task the simulator can read."""


@dataclass
class Task:
    domain: Domain
    problem: Problem
    ground: list[str]  # the ground action instances the prompt lists, as "(name arg ...)"


def balanced_forms(text: str, start: str) -> list[str]:
    """Every balanced parenthesised substring of `text` that begins with `start` (e.g. "(:action")."""
    out = []
    lowered = text.lower()
    i = lowered.find(start)
    while i >= 0:
        depth, j = 0, i
        while j < len(text):
            c = text[j]
            if c == "(":
                depth += 1
            elif c == ")":
                depth -= 1
                if depth == 0:
                    break
            j += 1
        if depth == 0:
            out.append(text[i:j + 1])
        i = lowered.find(start, j + 1)
    return out


def sections(text: str) -> dict[str, list[str]]:
    """Header line ("Initial state:", "Valid ground action instances (12):") -> the lines after it."""
    out: dict[str, list[str]] = {}
    current: list[str] | None = None
    for line in text.splitlines():
        m = _HEADER.match(line)
        if m and not line.lstrip().startswith("("):
            current = out.setdefault(m.group(1).strip().lower(), [])
            continue
        if current is not None:
            current.append(line)
    return out


def atom_form(line: str) -> str:
    """A fact line in the reference's rendering (`Atom pred(a, b)`, `NegatedAtom pred(a)`) as a PDDL literal;
    any other line unchanged."""
    s = line.strip()
    negated = s.startswith("NegatedAtom ")
    if not (negated or s.startswith("Atom ")):
        return line
    pred, _, rest = s.split(" ", 1)[1].partition("(")
    args = " ".join(a.strip() for a in rest.rstrip().rstrip(")").split(",") if a.strip())
    form = f"({' '.join(t for t in (pred.strip(), args) if t)})"
    return f"(not {form})" if negated else form


def line_forms(lines: list[str]) -> list[str]:
    """The top-level parenthesised forms in `lines` (doubled parentheses of one action unwrapped; facts in the
    reference's `Atom pred(a, b)` rendering read as literals)."""
    out = []
    for line in lines:
        s = atom_form(line).split(";", 1)[0].strip()
        if s.startswith("(") and s.endswith(")") and s.count("(") == 1 and s.count(")") == 1:
            out.append(s)  # one flat form, as most lines are (a fact): what the scan below would find
            continue
        depth, begin = 0, None
        for i, c in enumerate(s):
            if c == "(":
                if depth == 0:
                    begin = i
                depth += 1
            elif c == ")" and depth > 0:
                depth -= 1
                if depth == 0 and begin is not None:
                    form = s[begin:i + 1]
                    while form.startswith("((") and form.endswith("))") and form.count("(") == 2:
                        form = form[1:-1]
                    out.append(form)
    return out


def _find(secs: dict[str, list[str]], *words: str) -> list[str] | None:
    for key, lines in secs.items():
        if all(w in key for w in words):
            return lines
    return None


def _atoms(node: SExpr, out: dict[str, int]) -> None:
    """Collect predicate arities from a formula s-expression (variables lists of quantifiers skipped)."""
    if not isinstance(node, SList) or not node or isinstance(node[0], SList):
        if isinstance(node, SList):
            for child in node:
                _atoms(child, out)
        return
    head = str(node[0]).lower()
    if head in ("exists", "forall") and len(node) == 3:
        _atoms(node[2], out)
    elif head in _CONNECTIVES or head.startswith(":"):
        for child in node[1:]:
            _atoms(child, out)
    elif head not in ("increase", "total-cost"):
        out[head] = len(node) - 1


def _declared_predicates(forms: list[str]) -> str:
    arity: dict[str, int] = {}
    for form in forms:
        if _FLAT.fullmatch(form) and form.isprintable():  # a fact: split without the reader (~1,000 a task)
            _atoms(SList(form[1:-1].split(" ")), arity)
            continue
        for node in read_sexprs(form, "prompt"):
            if isinstance(node, SList) and node and str(node[0]).lower() == ":action":
                for i, item in enumerate(node):
                    if str(item).lower() in (":precondition", ":effect") and i + 1 < len(node):
                        _atoms(node[i + 1], arity)
            elif isinstance(node, SList) and node and str(node[0]).lower() == ":derived":
                for child in node[1:]:
                    _atoms(child, arity)
            else:
                _atoms(node, arity)
    return " ".join(f"({p} {' '.join(f'?x{i}' for i in range(n))})" for p, n in sorted(arity.items()))


def read_task(system: str, problem_text: str) -> Task:
    """The PDDL task of a planning prompt; PromptError when the text does not hold one."""
    actions = [_COST.sub("", a) for a in balanced_forms(system, "(:action")]
    axioms = balanced_forms(system, "(:derived")
    if not actions:
        raise PromptError("the system prompt lists no (:action ...)")
    secs = sections(problem_text)
    init_forms = balanced_forms(problem_text, "(:init")
    goal_forms = balanced_forms(problem_text, "(:goal")
    if init_forms:
        init = [f for f in line_forms([init_forms[0][len("(:init"):-1]])]
    else:
        lines = _find(secs, "init")
        if lines is None:
            raise PromptError("the problem text has no initial state")
        init = line_forms(lines)
    if goal_forms:
        goal = [goal_forms[0][len("(:goal"):-1].strip()]
    else:
        lines = _find(secs, "goal")
        if lines is None:
            raise PromptError("the problem text has no goal")
        goal = line_forms(lines)
    ground_lines = _find(secs, "action")
    ground = line_forms(ground_lines) if ground_lines else []
    ground = [" ".join(g.split()).lower() for g in ground]
    init = [f for f in init if not f.lstrip("( ").startswith("=")]
    preds = _declared_predicates(actions + axioms + init + goal)
    objects: set[str] = set()
    for form in init + ground:
        objects.update(t for t in form.strip("()").split()[1:] if not t.startswith("?"))
    domain_text = (
        f"(define (domain sim-task) (:requirements {_REQUIREMENTS}) (:predicates {preds}) "
        f"{' '.join(axioms)} {' '.join(actions)})"
    )
    try:
        domain = parse_domain(domain_text, "prompt-domain")
        problem = parse_problem(
            f"(define (problem sim-task) (:domain sim-task) (:objects {' '.join(sorted(objects))}) "
            f"(:init {' '.join(init)}) (:goal (and {' '.join(goal)})))",
            domain,
            "prompt-problem",
        )
    except LlmTampError as exc:
        raise PromptError(f"the prompt's task does not read as PDDL: {exc}") from None
    return Task(domain, problem, ground)


def plan(task: Task, planners: PlannerPool, time_limit: float = 60.0) -> list[tuple[str, tuple[str, ...]]] | None:
    """A plan for `task` from a warm Fast Downward borrowed from `planners` (the server's); None when there is none."""
    with planners.lend() as fd:
        result = fd.solve(task.domain, task.problem, time_limit=time_limit)
    if not result.solved or result.plan is None:
        return None
    return [(name.lower(), tuple(a.lower() for a in args)) for name, args in result.plan]


def breaks_precondition(task: Task, plan_: list[tuple[str, tuple[str, ...]]]) -> list[tuple[str, tuple[str, ...]]] | None:
    """The plan with one step left out such that a later step's precondition fails; None if no such step."""
    for i in range(len(plan_) - 1):
        candidate = plan_[:i] + plan_[i + 1:]
        if validate_plan(task.domain, task.problem, candidate).reason == "precondition":
            return candidate
    return None


def without(task: Task, objects: set[str]) -> Task:
    """The task with every initial fact about `objects` removed (so no plan can use them)."""
    init = tuple(f for f in task.problem.init if not (isinstance(f, Atom) and objects & set(f.args)))
    return Task(task.domain, replace(task.problem, init=init), task.ground)


def action_text(step: tuple[str, tuple[str, ...]]) -> str:
    return "(" + " ".join((step[0],) + step[1]) + ")"
