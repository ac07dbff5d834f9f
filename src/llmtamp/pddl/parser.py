"""PDDL domain/problem reader: s-expressions -> model, with file:line:col on every error."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from llmtamp.errors import ParseError, ValidationError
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
    Effect,
    Exists,
    Forall,
    ForallEffect,
    Formula,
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
    is_var,
)
from llmtamp.pddl.semantics import stratify
from llmtamp.pddl.sexpr import SExpr, SList, Sym, keyword_values, read_sexprs, where

SUPPORTED_REQUIREMENTS = {
    ":strips",
    ":typing",
    ":negative-preconditions",
    ":equality",
    ":disjunctive-preconditions",
    ":existential-preconditions",
    ":universal-preconditions",
    ":quantified-preconditions",
    ":conditional-effects",
    ":derived-predicates",
    ":action-costs",
    ":adl",
    ":numeric-fluents",
}
NUMERIC_COMPARISONS = frozenset({"<", "<=", ">", ">="})
# Sections of PDDL 2.1 and PDDL+ that a reader of classical PDDL can name instead of calling them unknown.
UNSUPPORTED_SECTIONS = {":durative-action": "temporal PDDL 2.1", ":process": "PDDL+", ":event": "PDDL+"}


class _Reader:
    """Carries the file name for located errors and the declared symbols for semantic checks."""

    def __init__(self, file: str | None, pddlstream: bool = False, extra_predicates: dict[str, int] | None = None,
                 extra_functions: dict[str, int] | None = None) -> None:
        self.file = file
        self.pddlstream = pddlstream  # PDDLStream's reader: implicit total-cost, repeated identical predicates
        self.extra_predicates = dict(extra_predicates or {})  # declared elsewhere (a stream file's certified facts)
        self.extra_functions = dict(extra_functions or {})  # declared elsewhere (a stream file's :function heads)
        self.implicit_functions: list[FunctionDef] = []
        self.predicates: dict[str, int] = {}
        self.functions: dict[str, int] = {}
        self.types: set[str] = {"object"}
        self.constants: dict[str, str] = {}
        self.objects: set[str] | None = None  # names a ground term may use; None = unchecked
        self.check_symbols = True

    def error(self, msg: str, node: object) -> ParseError:
        line, col = where(node)
        return ParseError(msg, self.file, line, col)

    # ---- small pieces --------------------------------------------------------------------------------------
    def sym(self, node: object, what: str) -> str:
        if not isinstance(node, Sym):
            raise self.error(f"expected {what}, got a list", node)
        return node.lower()

    def name(self, node: SExpr, what: str) -> str:
        """A symbol that names something (domain, action, predicate, function): never a ?variable."""
        text = self.sym(node, what)
        if is_var(text):
            raise self.error(f"expected {what}, got the variable {text!r}", node)
        return text

    def lst(self, node: object, what: str) -> SList:
        if not isinstance(node, SList):
            raise self.error(f"expected {what} in parentheses, got {node!r}", node)
        return node

    def typed_list(
        self, node: SExpr, variables: bool, repeats: bool = False, either: bool = False
    ) -> tuple[Param, ...]:
        """`a b - t c` as Params. `repeats`: a name may occur twice (Fast Downward allows it where names are only
        placeholders: predicate and function declarations, and the :types list, where a repeated type gets both
        parents). `either`: a type may be `(either t1 t2 ...)`, which Fast Downward reads only in predicate
        declarations (and ignores there); it is kept as the text "(either t1 t2)"."""
        items = self.lst(node, "a typed list")
        out: list[Param] = []
        pending: list[Sym] = []
        seen: set[str] = set()
        i = 0
        while i < len(items):
            tok = items[i]
            name = self.sym(tok, "a name")
            if name == "-":
                if not pending or i + 1 >= len(items):
                    raise self.error("'-' must follow names and precede a type", tok)
                tname = self._type_name(items[i + 1], either)
                out.extend(Param(p.lower(), tname) for p in pending)
                pending = []
                i += 2
                continue
            if name.startswith("-"):  # else `boat -object` in :types declares a type named '-object'
                raise self.error(f"{name!r}: a type needs a space after '-' (write '- {name[1:]}')", tok)
            if variables != is_var(name):
                raise self.error(f"expected a {'variable ?x' if variables else 'name'}, got {name!r}", tok)
            if name in seen and not repeats:
                raise self.error(f"duplicate name {name!r}", tok)
            seen.add(name)
            pending.append(tok)
            i += 1
        out.extend(Param(p.lower(), "object") for p in pending)
        return tuple(out)

    def _type_name(self, tnode: SExpr, either: bool) -> str:
        if isinstance(tnode, SList):
            if not tnode or not isinstance(tnode[0], Sym) or tnode[0].lower() != "either":
                raise self.error("expected a type name or (either TYPE ...)", tnode)
            if not either:
                raise self.error("'either' types are only read in predicate declarations (as Fast Downward does)", tnode)
            if len(tnode) < 2:
                raise self.error("(either) needs at least one type", tnode)
            return "(either " + " ".join(self._type_name(t, False) for t in tnode[1:]) + ")"
        tname = self.sym(tnode, "a type")
        if self.check_symbols and tname not in self.types:
            raise self.error(f"unknown type {tname!r}", tnode)
        return tname

    def term(self, node: SExpr, scope: set[str]) -> str:
        name = self.sym(node, "a term")
        if is_var(name):
            if name not in scope:
                raise self.error(f"unbound variable {name}", node)
        elif self.objects is not None and name not in self.objects:
            raise self.error(f"unknown object {name!r}", node)
        return name

    def quantified(self, node: SExpr, scope: set[str]) -> tuple[Param, ...]:
        """The variable list of forall/exists; a name already bound outside would be ambiguous, so it is refused."""
        params = self.typed_list(node, variables=True)
        for p in params:
            if p.name in scope:
                raise self.error(f"quantified variable {p.name} shadows a variable of the same name", node)
        return params

    # ---- formulas --------------------------------------------------------------------------------------------
    def atom(self, node: SExpr, scope: set[str], allow_derived: bool = True) -> Atom:
        items = self.lst(node, "an atom")
        if not items:
            raise self.error("empty atom", node)
        pred = self.sym(items[0], "a predicate name")
        if is_var(pred):
            raise self.error(f"expected a predicate name, got the variable {pred!r}", items[0])
        if pred in NUMERIC_COMPARISONS or (pred == "=" and any(isinstance(a, SList) for a in items[1:])):
            raise self.error(f"numeric condition ({pred} ...) is not supported (numeric fluents; only action costs)",
                             node)
        args = tuple(self.term(a, scope) for a in items[1:])
        if pred == "=":
            if len(args) != 2:
                raise self.error("'=' takes two arguments", node)
            return Atom("=", args)
        if not self.check_symbols:
            return Atom(pred, args)
        if pred not in self.predicates:
            raise self.error(f"undeclared predicate {pred!r}", items[0])
        if self.predicates[pred] != len(args):
            raise self.error(f"predicate {pred!r} takes {self.predicates[pred]} arguments, got {len(args)}", node)
        return Atom(pred, args)

    def formula(self, node: SExpr, scope: set[str]) -> Formula:
        items = self.lst(node, "a formula")
        if not items:
            return TRUE
        head = items[0].lower() if isinstance(items[0], Sym) else None
        if head == "and":
            return And(tuple(self.formula(x, scope) for x in items[1:]))
        if head == "or":
            return Or(tuple(self.formula(x, scope) for x in items[1:]))
        if head == "not":
            if len(items) != 2:
                raise self.error("'not' takes one formula", node)
            return Not(self.formula(items[1], scope))
        if head == "imply":
            if len(items) != 3:
                raise self.error("'imply' takes two formulas", node)
            return Imply(self.formula(items[1], scope), self.formula(items[2], scope))
        if head in ("exists", "forall"):
            if len(items) != 3:
                raise self.error(f"'{head}' takes a variable list and a formula", node)
            params = self.quantified(items[1], scope)
            inner = scope | {p.name for p in params}
            body = self.formula(items[2], inner)
            return (Exists if head == "exists" else Forall)(params, body)
        return self.atom(node, scope)

    # ---- effects ---------------------------------------------------------------------------------------------
    def effect(self, node: SExpr, scope: set[str], derived: frozenset[str]) -> Effect:
        items = self.lst(node, "an effect")
        if not items:
            return AndEffect(())
        head = items[0].lower() if isinstance(items[0], Sym) else None
        if head == "and":
            return AndEffect(tuple(self.effect(x, scope, derived) for x in items[1:]))
        if head == "forall":
            if len(items) != 3:
                raise self.error("'forall' effect takes a variable list and an effect", node)
            params = self.quantified(items[1], scope)
            return ForallEffect(params, self.effect(items[2], scope | {p.name for p in params}, derived))
        if head == "when":
            if len(items) != 3:
                raise self.error("'when' takes a condition and an effect", node)
            return When(self.formula(items[1], scope), self.effect(items[2], scope, derived))
        if head == "increase":
            if len(items) != 3:
                raise self.error("'increase' takes a function term and a value", node)
            target = self.func_term(items[1], scope)
            if target.name != "total-cost":
                raise self.error("only (increase (total-cost) ...) is supported", items[1])
            return Increase(target, self.numeric_value(items[2], scope))
        if head in ("decrease", "assign", "scale-up", "scale-down"):
            raise self.error(f"numeric effect '{head}' is not supported (only increase total-cost)", node)
        if head == "not":
            if len(items) != 2:
                raise self.error("'not' takes one atom", node)
            atom = self.atom(items[1], scope)
            self._check_effect_atom(atom, items[1], derived)
            return DelEffect(atom)
        atom = self.atom(node, scope)
        self._check_effect_atom(atom, node, derived)
        return AddEffect(atom)

    def _check_effect_atom(self, atom: Atom, node: SExpr, derived: frozenset[str]) -> None:
        if atom.pred == "=":
            raise self.error("an effect cannot change equality", node)
        if atom.pred in derived:
            raise self.error(f"derived predicate {atom.pred!r} cannot appear in an effect", node)

    def func_term(self, node: SExpr, scope: set[str]) -> FuncTerm:
        items = self.lst(node, "a function term")
        if not items:
            raise self.error("empty function term", node)
        name = self.name(items[0], "a function name")
        args = tuple(self.term(a, scope) for a in items[1:])
        if not self.check_symbols:
            return FuncTerm(name, args)
        if name not in self.functions and self.pddlstream and name == "total-cost" and not args:
            self.functions[name] = 0
            self.implicit_functions.append(FunctionDef(name, ()))
        if name not in self.functions:
            raise self.error(f"undeclared function {name!r}", items[0])
        if self.functions[name] != len(args):
            raise self.error(f"function {name!r} takes {self.functions[name]} arguments, got {len(args)}", node)
        return FuncTerm(name, args)

    def number(self, node: SExpr) -> float:
        text = self.sym(node, "a number")
        try:
            value = float(text)
        except ValueError:
            raise self.error(f"expected a number, got {text!r}", node) from None
        if not math.isfinite(value):
            raise self.error(f"expected a finite number, got {text!r}", node)
        return value

    def numeric_value(self, node: SExpr, scope: set[str]) -> float | FuncTerm:
        if isinstance(node, SList):
            return self.func_term(node, scope)
        return self.cost(node)

    def cost(self, node: SExpr) -> float:
        """A number used as an action cost (the only numeric fluents supported): PDDL requires it >= 0."""
        value = self.number(node)
        if value < 0:
            raise self.error(f"action costs must be non-negative, got {node}", node)
        return value

    # ---- domain ----------------------------------------------------------------------------------------------
    def domain(self, text: str) -> Domain:
        body = self._define(text, "domain")
        name = self._header(body, "domain")
        sections: dict[str, Any] = {}  # an SList per section, but a list of SLists for :action and :derived
        for sec in body[2:]:
            sec = self.lst(sec, "a domain section")
            if not sec or not isinstance(sec[0], Sym):
                raise self.error("expected a section like (:predicates ...)", sec)
            key = sec[0].lower()
            if key in (":action", ":derived"):
                sections.setdefault(key, []).append(sec)
            elif key in (":requirements", ":types", ":constants", ":predicates", ":functions"):
                if key in sections:
                    raise self.error(f"duplicate section {key}", sec)
                sections[key] = sec
            elif key in UNSUPPORTED_SECTIONS:
                raise self.error(f"{key} is not supported ({UNSUPPORTED_SECTIONS[key]})", sec[0])
            else:
                raise self.error(f"unknown domain section {key!r}", sec[0])
        requirements = self._requirements(sections.get(":requirements"))
        types = self._types(sections.get(":types"))
        constants = self.typed_list(self.lst(sections[":constants"], ":constants").tail(), False) if ":constants" in sections else ()
        self.constants = {c.name: c.type for c in constants}
        self.objects = set(self.constants)
        predicates = self._predicates(sections.get(":predicates"))
        functions = self._functions(sections.get(":functions")) + self._extra_functions()
        axioms = tuple(self._axiom(sec) for sec in sections.get(":derived", []))
        derived = frozenset(a.name for a in axioms)
        if axioms:
            try:
                stratify(Domain(name, axioms=axioms))
            except ValidationError as exc:
                raise self.error(str(exc), sections[":derived"][0]) from None
        actions: list[Action] = []
        for sec in sections.get(":action", []):
            action = self._action(sec, derived)
            if any(a.name == action.name for a in actions):
                raise self.error(f"duplicate action {action.name!r}", sec)
            actions.append(action)
        functions = functions + tuple(self.implicit_functions)
        return Domain(name, requirements, types, constants, predicates, functions, tuple(actions), axioms)

    def _define(self, text: str, kind: str) -> SList:
        exprs = read_sexprs(text, self.file)
        if len(exprs) != 1:
            node = exprs[1] if len(exprs) > 1 else Sym("", 1, 1)
            raise self.error(f"expected exactly one (define ({kind} ...) ...)", node)
        body = self.lst(exprs[0], "(define ...)")
        if not body or not isinstance(body[0], Sym) or body[0].lower() != "define" or len(body) < 2:
            raise self.error(f"expected (define ({kind} NAME) ...)", body)
        return body

    def _header(self, body: SList, kind: str) -> str:
        head = self.lst(body[1], f"({kind} NAME)")
        if len(head) != 2 or not isinstance(head[0], Sym) or head[0].lower() != kind:
            raise self.error(f"expected ({kind} NAME)", head)
        return self.name(head[1], f"a {kind} name")

    def _requirements(self, sec: SList | None) -> tuple[str, ...]:
        if sec is None:
            return ()
        out = []
        for tok in sec[1:]:
            req = self.sym(tok, "a requirement")
            if req not in SUPPORTED_REQUIREMENTS:
                raise self.error(f"unsupported requirement {req}", tok)
            out.append(req)
        return tuple(out)

    def _types(self, sec: SList | None) -> tuple[tuple[str, str], ...]:
        if sec is None:
            return ()
        items = sec[1:]
        # declare all names first so a type may be used as a parent before its own line
        for tok in items:
            if isinstance(tok, Sym) and tok != "-":
                self.types.add(tok.lower())
        params = self.typed_list(sec.tail(), variables=False, repeats=True)
        if any(p.name == "object" and p.type != "object" for p in params):
            raise self.error("the type 'object' cannot have a parent type", sec)
        out = tuple((p.name, p.type) for p in params if p.name != "object")
        parents: dict[str, list[str]] = {}
        for t, p in out:
            parents.setdefault(t, []).append(p)
        state: dict[str, int] = {}  # 1 = on the current path, 2 = done; a type reached again on its path is a cycle

        def visit(t: str) -> None:
            stack = [(t, iter(parents.get(t, ())))]
            state[t] = 1
            while stack:
                cur, todo = stack[-1]
                nxt = next(todo, None)
                if nxt is None:
                    state[cur] = 2
                    stack.pop()
                elif state.get(nxt) == 1:
                    raise self.error(f"cyclic type hierarchy at {nxt!r}", sec)
                elif nxt not in state:
                    state[nxt] = 1
                    stack.append((nxt, iter(parents.get(nxt, ()))))

        for t in parents:
            if t not in state:
                visit(t)
        return out

    def _predicates(self, sec: SList | None) -> tuple[PredicateDef, ...]:
        out = []
        for item in (sec or [None])[1:] if sec is not None else []:
            item = self.lst(item, "a predicate declaration")
            if not item:
                raise self.error("empty predicate declaration", item)
            name = self.name(item[0], "a predicate name")
            params = self.typed_list(item.tail(), variables=True, repeats=True, either=True)
            if self.pddlstream and name in self.predicates and self.predicates[name] == len(params):
                continue  # PDDLStream's reader keeps the first of repeated declarations
            if name in self.predicates or name == "=":
                raise self.error(f"duplicate predicate {name!r}", item[0])
            self.predicates[name] = len(params)
            out.append(PredicateDef(name, params))
        for name, arity in sorted(self.extra_predicates.items()):
            if name in self.predicates:
                continue
            params = tuple(Param(f"?x{i}") for i in range(arity))
            self.predicates[name] = arity
            out.append(PredicateDef(name, params))
        return tuple(out)

    def _functions(self, sec: SList | None) -> tuple[FunctionDef, ...]:
        if sec is None:
            return ()
        out = []
        items = list(sec[1:])
        i = 0
        while i < len(items):
            item = items[i]
            if isinstance(item, Sym) and item == "-":
                if i == 0 or isinstance(items[i - 1], Sym):
                    raise self.error("'- number' must follow a function declaration", item)
                if i + 1 >= len(items) or not isinstance(items[i + 1], Sym) or items[i + 1].lower() != "number":
                    raise self.error("function type must be 'number'", item)
                i += 2
                continue
            item = self.lst(item, "a function declaration")
            if not item:
                raise self.error("empty function declaration", item)
            name = self.name(item[0], "a function name")
            if name in self.functions:
                raise self.error(f"duplicate function {name!r}", item[0])
            params = self.typed_list(item.tail(), variables=True, repeats=True)
            self.functions[name] = len(params)
            out.append(FunctionDef(name, params))
            i += 1
        return tuple(out)

    def _extra_functions(self) -> tuple[FunctionDef, ...]:
        out = []
        for name, arity in sorted(self.extra_functions.items()):
            if name not in self.functions:
                self.functions[name] = arity
                out.append(FunctionDef(name, tuple(Param(f"?x{i}") for i in range(arity))))
        return tuple(out)

    def _action(self, sec: SList, derived: frozenset[str]) -> Action:
        if len(sec) < 2:
            raise self.error("action needs a name", sec)
        name = self.name(sec[1], "an action name")
        kw = keyword_values(sec, 2, (":parameters", ":precondition", ":effect"), self.file)
        params = self.typed_list(kw[":parameters"], variables=True) if ":parameters" in kw else ()
        scope = {p.name for p in params}
        pre = self.formula(kw[":precondition"], scope) if ":precondition" in kw else TRUE
        eff = self.effect(kw[":effect"], scope, derived) if ":effect" in kw else AndEffect(())
        return Action(name, params, pre, eff)

    def _axiom(self, sec: SList) -> Axiom:
        if len(sec) != 3:
            raise self.error("expected (:derived (PRED ?args) FORMULA)", sec)
        head = self.lst(sec[1], "(PRED ?args)")
        if not head:
            raise self.error("empty derived head", head)
        name = self.name(head[0], "a predicate name")
        if name not in self.predicates:
            raise self.error(f"derived predicate {name!r} is not declared in :predicates", head[0])
        params = self.typed_list(head.tail(), variables=True)
        if len(params) != self.predicates[name]:
            raise self.error(f"derived predicate {name!r} takes {self.predicates[name]} arguments", head)
        return Axiom(name, params, self.formula(sec[2], {p.name for p in params}))

    # ---- problem ---------------------------------------------------------------------------------------------
    def problem(self, text: str, domain: Domain | None) -> Problem:
        if domain is not None:
            self.predicates = {p.name: len(p.params) for p in domain.predicates}
            self.functions = {f.name: len(f.params) for f in domain.functions}
            self.types = {"object"} | {t for pair in domain.types for t in pair}
            self.constants = {c.name: c.type for c in domain.constants}
        else:
            self.check_symbols = False
        body = self._define(text, "problem")
        name = self._header(body, "problem")
        sections: dict[str, SList] = {}
        for sec in body[2:]:
            sec = self.lst(sec, "a problem section")
            if not sec or not isinstance(sec[0], Sym):
                raise self.error("expected a section like (:init ...)", sec)
            key = sec[0].lower()
            if key not in (":domain", ":requirements", ":objects", ":init", ":goal", ":metric"):
                raise self.error(f"unknown problem section {key!r}", sec[0])
            if key in sections:
                raise self.error(f"duplicate section {key}", sec)
            sections[key] = sec
        if ":domain" not in sections:
            raise self.error("missing (:domain NAME)", body)
        sec = sections[":domain"]
        if len(sec) != 2:
            raise self.error("expected (:domain NAME)", sec)
        domain_name = self.name(sec[1], "a domain name")
        if domain is not None and domain_name != domain.name:
            raise self.error(f"problem is for domain {domain_name!r}, not {domain.name!r}", sec[1])
        reqs = self._requirements(sections.get(":requirements"))
        objects: tuple[Param, ...] = ()
        if ":objects" in sections:  # read first: init and goal may only name declared objects
            sec = sections[":objects"]
            objects = self.typed_list(sec.tail(), variables=False)
            for tok in sec[1:]:
                if isinstance(tok, Sym) and tok.lower() in self.constants:
                    raise self.error(f"object {tok.lower()!r} is already a constant of the domain", tok)
        if domain is not None:
            self.objects = {o.name for o in objects} | set(self.constants)
        init = self._init(sections[":init"][1:]) if ":init" in sections else ()
        if ":goal" not in sections:
            raise self.error("missing (:goal ...)", body)
        sec = sections[":goal"]
        if len(sec) != 2:
            raise self.error("expected (:goal FORMULA)", sec)
        goal = self.formula(sec[1], set())
        metric = None
        if ":metric" in sections:
            sec = sections[":metric"]
            if len(sec) != 3 or self.sym(sec[1], "minimize/maximize") not in ("minimize", "maximize"):
                raise self.error("expected (:metric minimize (total-cost))", sec)
            metric = (sec[1].lower(), self.func_term(sec[2], set()))
        return Problem(name, domain_name, objects, init, goal, metric, reqs)

    def _init(self, items: Iterable[SExpr]) -> tuple[Atom | NumericFact, ...]:
        out: list[Atom | NumericFact] = []
        values: dict[tuple[str, ...], float] = {}
        for item in items:
            item = self.lst(item, "an init fact")
            if item and isinstance(item[0], Sym) and item[0] == "=":
                if len(item) != 3:
                    raise self.error("expected (= (f args) number)", item)
                fact = NumericFact(self.func_term(item[1], set()), self.cost(item[2]))
                key = (fact.term.name, *fact.term.args)
                if values.setdefault(key, fact.value) != fact.value:  # as Fast Downward: a repeat must agree
                    raise self.error(f"conflicting values for ({' '.join(key)}): {values[key]:g} and {fact.value:g}", item)
                out.append(fact)
                continue
            atom = self.atom(item, set())
            out.append(atom)
        return tuple(out)


def parse_domain(
    text: str, file: str | None = None, *, pddlstream: bool = False, extra_predicates: dict[str, int] | None = None,
    extra_functions: dict[str, int] | None = None,
) -> Domain:
    """Parse a domain. `pddlstream=True` reads as PDDLStream does: `total-cost` needs no declaration and an
    identical repeated predicate declaration is kept once; `extra_predicates` and `extra_functions` (name ->
    arity) are declared beside the domain's own where it lacks them (predicates a stream file certifies, functions
    a stream file defines with `(:function (NAME ?args) ...)`: PDDLStream's reader needs no `:functions` entry)."""
    return _Reader(file, pddlstream, extra_predicates, extra_functions).domain(text)


def parse_problem(text: str, domain: Domain | None = None, file: str | None = None) -> Problem:
    """Parse a problem; with `domain`, predicates, functions and objects are checked against it."""
    return _Reader(file).problem(text, domain)
