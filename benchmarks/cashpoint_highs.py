"""A HiGHS procedure for PDDLStream's examples/cashpoint optimizer (optimizer.pddl's `:optimizer gurobi`).

The example's own `create_optimizer` builds a Gurobi model (gurobipy is not installable here); this builds the
same model with llmtamp.streams.milp (scipy.optimize.milp, HiGHS), written for llmtamp from the example's model,
not from its code:

* one variable per cash parameter of a (wcash ?c) / (pcash ?c) / (mcash ?c) fact, >= 0, integer (or continuous);
  a withdrawal within [min_take, max_take], a wallet at most max_wallet;
* (ge c1 c2): c1 >= c2; (withdraw w p1 p2 m1 m2): p1 + w = p2 and m1 - w = m2;
* minimise the sum of the (withdrawcost w) terms.

It answers the outputs' values (one assignment) or, with no solution, an empty OptimizerOutput. `create_optimizer`
has the example's signature and wraps the procedure as the example does (PDDLStream's `from_list_fn`, answering
PDDLStream's own OptimizerOutput class, when PDDLStream is importable, so PDDLStream itself can run it; else the
plain procedure, which llmtamp takes as it is). llmtamp gets the same wrapped object as PDDLStream.
"""

from __future__ import annotations

import math
from typing import Any

from llmtamp.streams.milp import Lin, LinearModel, OptimizerOutput, is_parameter

CASH = ("wcash", "pcash", "mcash")


def cashpoint_procedure(min_take: float = 0, max_take: float = math.inf, max_wallet: float = math.inf,
                        max_time: float = 5, integer: bool = True):
    def fn(outputs: list, facts: list, hint: Any = None) -> OptimizerOutput:
        model = LinearModel()
        for fact in facts:
            if fact[0] in CASH and is_parameter(fact[1]):
                v = model.var(fact[1], lb=0, integer=integer)
                if fact[0] == "wcash":
                    model.add(v >= min_take)
                    if max_take < math.inf:
                        model.add(v <= max_take)
                if fact[0] == "pcash" and max_wallet < math.inf:
                    model.add(v <= max_wallet)

        def term(x: Any) -> Any:
            return model.var(x) if is_parameter(x) else x

        costs = []
        for index, fact in enumerate(facts):
            if fact[0] == "minimize":
                func, *args = fact[1]
                if func == "withdrawcost":
                    costs.append(term(args[0]))
            elif fact[0] == "ge":
                c1, c2 = map(term, fact[1:])
                model.add(Lin.of(c1) >= c2, tag=index)
            elif fact[0] == "withdraw":
                w, p1, p2, m1, m2 = map(term, fact[1:])
                model.add(Lin.of(p1) + w == p2, tag=index)
                model.add(Lin.of(m1) - w == m2, tag=index)
        model.minimize(costs)
        solution = model.solve(time_limit=max_time)
        if solution is None:
            return OptimizerOutput()
        return OptimizerOutput(assignments=[tuple(solution[o] if is_parameter(o) else o for o in outputs)])
    return fn


def create_optimizer(min_take: float = 0, max_take: float = math.inf, max_wallet: float = math.inf,
                     max_time: float = 5, integer: bool = True, diagnose: bool = True, verbose: bool = True):
    """examples/cashpoint/optimizer.py's signature (diagnose and verbose are Gurobi's printing: unused)."""
    fn = cashpoint_procedure(min_take, max_take, max_wallet, max_time, integer)
    try:
        from pddlstream.language.generator import from_list_fn
        from pddlstream.language.optimizer import OptimizerOutput as PddlstreamOutput
    except ImportError:
        return fn

    def as_pddlstream(outputs: list, facts: list, hint: Any = None) -> Any:
        out = fn(outputs, facts, hint)  # PDDLStream tests its answer by its own class
        return PddlstreamOutput(out.assignments, out.facts, out.infeasible)
    return from_list_fn(as_pddlstream)
