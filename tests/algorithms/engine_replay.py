"""Independent re-check of a returned plan: replay it with the PDDL validator on the certified facts.

The certificate holds the real facts the run established. Tests (including negated ones, which the engine
never writes as facts) and cost functions are recomputed here by calling the user's own callables on the
certificate's values, and every test fact the certificate claims must hold when re-checked. The plan is then
replayed on the *original* domain (not the engine's compiled one) with `llmtamp.pddl.validate`.
"""

from __future__ import annotations

import itertools

from llmtamp.algorithms.api import PDDLStreamProblem, Solution
from llmtamp.algorithms.objects import ObjectTable
from llmtamp.pddl import (
    And,
    Atom,
    FuncTerm,
    Not,
    NumericFact,
    Param,
    Problem,
    parse_domain,
)
from llmtamp.pddl.validate import ValidationResult, validate_plan
from llmtamp.streams.parser import parse_streams


def _goal(g, table: ObjectTable):
    head = g[0].lower()
    if head == "and":
        return And(tuple(_goal(p, table) for p in g[1:]))
    if head == "not":
        return Not(_goal(g[1], table))
    return Atom(head, tuple(table.name(a) for a in g[1:]))


def _flatten(g) -> list:
    if not isinstance(g, (tuple, list)):
        return [g]
    return [v for part in g[1:] for v in _flatten(part)]


def _bindings(domain_atoms, facts_by_pred, inputs):
    """All bindings of `inputs` under which every domain atom is a fact (nested-loop join, fine for tests)."""
    choices = [facts_by_pred.get(a.pred, []) for a in domain_atoms]
    for combo in itertools.product(*choices):
        b: dict[str, str] = {}
        ok = True
        for atom, fact in zip(domain_atoms, combo):
            for t, v in zip(atom.args, fact[1:]):
                if (b.setdefault(t, v) if t.startswith("?") else t) != v:
                    ok = False
        if ok:
            yield tuple(b[v] for v in inputs)


def replay(problem: PDDLStreamProblem, solution: Solution) -> ValidationResult:
    domain = parse_domain(problem.domain_pddl)
    streams = parse_streams(problem.stream_pddl, domain)
    table = ObjectTable(problem.constant_map, tuple(c.name for c in domain.constants))
    # Only facts over objects that the plan, the initial state or the goal mention: the plan must not rely
    # on any other sample (and re-checking tests over every pair of samples would be quadratic).
    plan = [(name, tuple(table.name(v) for v in args)) for name, args in solution.plan]
    mentioned = {a for _, args in plan for a in args} | {table.name(v) for f in problem.init for v in f[1:]
                                                        if not isinstance(v, tuple)}
    mentioned |= {table.name(v) for v in _flatten(problem.goal)} | {c.name for c in domain.constants}
    facts = {(f[0].lower(),) + tuple(table.name(v) for v in f[1:]) for f in solution.certificate}
    facts = {f for f in facts if set(f[1:]) <= mentioned}
    fns = {k.lower(): v for k, v in problem.stream_map.items()}
    by_pred: dict[str, list[tuple]] = {}
    for f in sorted(facts):
        by_pred.setdefault(f[0], []).append(f)
    numeric: list[NumericFact] = []
    derived: set[tuple] = set()
    for s in streams.streams:
        if s.kind not in ("test", "function"):
            continue
        user = fns[s.name]
        user = getattr(user, "fn", user)  # an adapter keeps the user's callable
        for inputs in set(_bindings(s.domain, by_pred, s.inputs)):
            values = [table.value(n) for n in inputs]
            if s.kind == "function":
                numeric.append(NumericFact(FuncTerm(s.name, inputs), float(user(*values))))
            elif user(*values):
                m = dict(zip(s.inputs, inputs))
                derived |= {(a.pred,) + tuple(m.get(t, t) for t in a.args) for a in s.certified}
    test_preds = {a.pred for s in streams.streams if s.kind == "test" for a in s.certified}
    claimed = {f for f in facts if f[0] in test_preds}
    assert claimed <= derived, f"certificate claims test facts that do not hold: {sorted(claimed - derived)[:5]}"
    names = {a for f in facts | derived for a in f[1:]}
    names |= {a for _, args in plan for a in args}
    constants = {c.name for c in domain.constants}
    uses_costs = any(f.name == "total-cost" for f in domain.functions)
    init = [Atom(f[0], f[1:]) for f in sorted(facts | derived)] + numeric
    if uses_costs:
        init.append(NumericFact(FuncTerm("total-cost", ()), 0.0))
    task = Problem("replay", domain.name, tuple(Param(n) for n in sorted(names - constants)), tuple(init),
                   _goal(problem.goal, table), ("minimize", FuncTerm("total-cost", ())) if uses_costs else None)
    return validate_plan(domain, task, plan)


def simulate_1d(problem: PDDLStreamProblem, plan, goal_region: tuple[float, float], width: float = 1.0) -> None:
    """Ground-truth physics of the 1D toy: picks at the block's pose, collision-free placements, b0 in the goal."""
    poses = {f[1]: f[2] for f in problem.init if f[0] == "AtPose"}
    conf = next(f[1] for f in problem.init if f[0] == "AtConf")
    held = None
    for name, args in plan:
        if name == "move":
            assert args[0] == conf, f"move from {args[0]} but the gripper is at {conf}"
            conf = args[1]
        elif name == "pick":
            b, p, q = args
            assert held is None and poses.get(b) == p and q == conf == p, (name, args)
            held = b
            del poses[b]
        elif name == "place":
            b, p, q = args
            assert held == b and q == conf == p, (name, args)
            for other, p2 in poses.items():
                assert abs(p2 - p) >= width, f"{b} at {p} collides with {other} at {p2}"
            poses[b] = p
            held = None
        else:
            raise AssertionError(f"unknown action {name}")
    lo, hi = goal_region
    assert "b0" in poses and lo <= poses["b0"] - width / 2 and poses["b0"] + width / 2 <= hi, poses
