"""PDDL: s-expression reader, Domain/Problem model, writer, grounding helpers and a plan validator."""

from llmtamp.pddl.model import (
    TRUE,
    Action,
    AddEffect,
    And,
    AndEffect,
    Atom,
    Axiom,
    DelEffect,
    Domain,
    Exists,
    Forall,
    ForallEffect,
    FuncTerm,
    FunctionDef,
    Imply,
    Increase,
    Not,
    NumericFact,
    Or,
    Param,
    PredicateDef,
    Problem,
    When,
)
from llmtamp.pddl.files import load_domain, load_problem, read_source
from llmtamp.pddl.parser import parse_domain, parse_problem
from llmtamp.pddl.writer import write_domain, write_formula, write_problem

__all__ = [
    "TRUE", "Action", "AddEffect", "And", "AndEffect", "Atom", "Axiom", "DelEffect", "Domain", "Exists",
    "Forall", "ForallEffect", "FuncTerm", "FunctionDef", "Imply", "Increase", "Not", "NumericFact", "Or",
    "Param", "PredicateDef", "Problem", "When", "load_domain", "load_problem", "parse_domain", "parse_problem",
    "read_source", "write_domain", "write_formula", "write_problem",
]
