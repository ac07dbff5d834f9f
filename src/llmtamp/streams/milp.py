"""A small mixed-integer linear model solved by HiGHS (scipy.optimize.milp), for writing `:optimizer` procedures.

PDDLStream's optimizer examples build their models with Gurobi; this gives the same shape of code with a solver
that installs from PyPI:

    model = LinearModel()
    x = model.var("?o0", lb=0, integer=True)
    model.add(x + 2 >= 5, tag=0)
    model.minimize(x)
    solution = model.solve()          # {key: value} or None when infeasible (or no solution in the time limit)

`OptimizerOutput` (llmtamp.streams.adapters, re-exported here) is the procedure's answer in PDDLStream's shape
(assignments, facts, infeasible); llmtamp also takes PDDLStream's own class, by its attributes.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp  # at import: a procedure's first call pays no import (seconds here)

from llmtamp.streams.adapters import OptimizerOutput


def is_parameter(x: Any) -> bool:
    """A procedure's free variable: a `?name` string (the other terms of its facts are values)."""
    return isinstance(x, str) and x.startswith("?")


Number = int | float


class Lin:
    """A linear expression: coefficients per variable index plus a constant. Compare it (>=, <=, ==) to get a
    constraint for `LinearModel.add`."""

    __hash__ = None  # type: ignore[assignment]  # == builds a constraint

    def __init__(self, coeffs: dict[int, float] | None = None, const: float = 0.0):
        self.coeffs = dict(coeffs or {})
        self.const = float(const)

    @staticmethod
    def of(x: Lin | Number) -> Lin:
        if isinstance(x, Lin):
            return x
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise TypeError(f"a linear term must be a number or an expression, got {type(x).__name__}: {x!r}")
        return Lin(const=x)

    def __add__(self, other: Lin | Number) -> Lin:
        o = Lin.of(other)
        c = dict(self.coeffs)
        for k, v in o.coeffs.items():
            c[k] = c.get(k, 0.0) + v
        return Lin(c, self.const + o.const)

    __radd__ = __add__

    def __neg__(self) -> Lin:
        return Lin({k: -v for k, v in self.coeffs.items()}, -self.const)

    def __sub__(self, other: Lin | Number) -> Lin:
        return self + (-Lin.of(other))

    def __rsub__(self, other: Lin | Number) -> Lin:
        return Lin.of(other) + (-self)

    def __mul__(self, k: Number) -> Lin:
        if isinstance(k, Lin):
            raise TypeError("a product of two expressions is not linear")
        return Lin({i: v * k for i, v in self.coeffs.items()}, self.const * k)

    __rmul__ = __mul__

    def __ge__(self, other: Lin | Number) -> Constraint:
        return Constraint(self - other, 0.0, math.inf)

    def __le__(self, other: Lin | Number) -> Constraint:
        return Constraint(self - other, -math.inf, 0.0)

    def __eq__(self, other: object) -> Constraint:  # type: ignore[override]
        if not isinstance(other, (Lin, int, float)):
            return NotImplemented
        return Constraint(self - other, 0.0, 0.0)


@dataclass(frozen=True)
class Constraint:
    """lb <= expr <= ub."""

    expr: Lin
    lb: float
    ub: float

    def holds(self, tol: float = 1e-9) -> bool:
        """For an expression without variables: whether its constant lies within the bounds."""
        return self.lb - tol <= self.expr.const <= self.ub + tol


class LinearModel:
    """Variables (by key), linear constraints (each with an optional tag, e.g. the index of the fact it comes
    from), a linear objective to minimise; `solve` hands it to HiGHS."""

    def __init__(self) -> None:
        self.keys: list[Hashable] = []
        self.index: dict[Hashable, int] = {}
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.integer: list[bool] = []
        self.rows: list[tuple[Constraint, Any]] = []
        self.objective = Lin()
        self.violated: list[Any] = []  # tags of constraints without variables that do not hold
        self.status = ""  # HiGHS's message after solve

    def var(self, key: Hashable, lb: float = -math.inf, ub: float = math.inf, integer: bool = False) -> Lin:
        """The variable `key` (made on first use with these bounds)."""
        if key not in self.index:
            self.index[key] = len(self.keys)
            self.keys.append(key)
            self.lb.append(lb)
            self.ub.append(ub)
            self.integer.append(integer)
        return Lin({self.index[key]: 1.0})

    def has(self, key: Hashable) -> bool:
        return key in self.index

    def add(self, constraint: Constraint, tag: Any = None) -> None:
        if not constraint.expr.coeffs:
            if not constraint.holds():
                self.violated.append(tag)
            return
        self.rows.append((constraint, tag))

    def minimize(self, expr: Lin | Number | Iterable[Lin | Number]) -> None:
        if isinstance(expr, (Lin, int, float)):
            self.objective = Lin.of(expr)
        else:
            total = Lin()
            for e in expr:
                total = total + e
            self.objective = total

    def solve(self, time_limit: float | None = None) -> dict[Hashable, float] | None:
        """An optimal (or, at the time limit, the best found) assignment, integers rounded; None if there is none."""
        if self.violated:
            self.status = "a constraint without variables does not hold"
            return None
        n = len(self.keys)
        if n == 0:
            self.status = "no variables"
            return {}
        c = np.zeros(n)
        for i, v in self.objective.coeffs.items():
            c[i] = v
        constraints = []
        if self.rows:
            a = np.zeros((len(self.rows), n))
            lo, hi = np.empty(len(self.rows)), np.empty(len(self.rows))
            for r, (con, _) in enumerate(self.rows):
                for i, v in con.expr.coeffs.items():
                    a[r, i] = v
                lo[r], hi[r] = con.lb - con.expr.const, con.ub - con.expr.const
            constraints.append(LinearConstraint(a, lo, hi))
        options = {"time_limit": float(time_limit)} if time_limit is not None else {}
        res = milp(c, constraints=constraints, integrality=np.array(self.integer, dtype=int),
                   bounds=Bounds(np.array(self.lb), np.array(self.ub)), options=options)
        self.status = str(res.message)
        if res.x is None:
            return None
        return {k: (int(round(x)) if integer else float(x)) for k, x, integer in zip(self.keys, res.x, self.integer)}


__all__ = ["Constraint", "Lin", "LinearModel", "OptimizerOutput", "is_parameter"]
