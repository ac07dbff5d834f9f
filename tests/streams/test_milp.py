"""llmtamp.streams.milp: the HiGHS model optimizer procedures are written with."""

from __future__ import annotations

import math

import pytest

from llmtamp.streams.milp import Lin, LinearModel, OptimizerOutput, is_parameter


def test_an_integer_program_is_solved_to_its_optimum():
    m = LinearModel()
    x, y = m.var("x", lb=0, integer=True), m.var("y", lb=0, ub=3, integer=True)
    m.add(x + y >= 4.5)
    m.add(2 * x - y <= 1)
    m.minimize(3 * x + y)
    sol = m.solve()
    # y <= 3 forces x >= 2; 2x - y <= 1 then needs y >= 3: x = 2, y = 3 (cost 9)
    assert sol == {"x": 2, "y": 3} and all(isinstance(v, int) for v in sol.values())


def test_infeasible_models_and_violated_constant_constraints_give_none():
    m = LinearModel()
    x = m.var("x", lb=0, ub=1)
    m.add(x >= 2)
    assert m.solve() is None
    m = LinearModel()
    m.var("x", lb=0)
    m.add(Lin.of(2) >= 50, tag=3)
    assert m.solve() is None and m.violated == [3]


def test_continuous_values_and_a_model_without_variables():
    m = LinearModel()
    x = m.var("x", lb=-math.inf)
    m.add(x == 2.5)
    m.minimize(x)
    assert m.solve() == {"x": pytest.approx(2.5)}
    assert LinearModel().solve() == {}


def test_products_of_expressions_are_refused_and_helpers():
    m = LinearModel()
    x = m.var("x")
    with pytest.raises(TypeError, match="not linear"):
        x * x
    with pytest.raises(TypeError, match="a number or an expression"):
        Lin.of("?x")
    assert is_parameter("?o0") and not is_parameter("o0") and not is_parameter(3)
    assert not OptimizerOutput() and OptimizerOutput([(1,)])
