"""Reader for `(define (stream NAME) ...)` files, with the PDDLStream rules checked and located."""

from __future__ import annotations

from collections.abc import Sequence

from llmtamp.errors import ParseError
from llmtamp.pddl.model import Atom, Domain, FuncTerm
from llmtamp.pddl.sexpr import SExpr, SList, Sym, keyword_values, read_sexprs, where
from llmtamp.streams.definitions import OptimizerDef, StreamDef, StreamFile


# PDDLStream entries we do not implement: refused by name, never ignored
UNSUPPORTED = {
    ":state-stream": "write a :stream with :fluents instead",
}


class _StreamReader:
    def __init__(self, file: str | None, domain: Domain | None):
        self.file = file
        self.domain = domain
        self.predicates = {p.name: len(p.params) for p in domain.predicates} if domain else None
        self.undeclared: dict[str, int] = {}  # predicates the domain does not declare -> arity (PDDLStream allows them)
        self.atom_uses: list[tuple[str, int, str | None, int | None, int | None]] = []

    def error(self, msg: str, node: SExpr) -> ParseError:
        line, col = where(node)
        return ParseError(msg, self.file, line, col)

    def sym(self, node: SExpr, what: str) -> str:
        if not isinstance(node, Sym):
            raise self.error(f"expected {what}, got a list", node)
        return node.lower()

    def params(self, node: SExpr, what: str) -> tuple[str, ...]:
        if not isinstance(node, SList):
            raise self.error(f"{what} must be a list of ?variables", node)
        out = []
        for tok in node:
            name = self.sym(tok, "a ?variable")
            if not name.startswith("?"):
                raise self.error(f"{what} must hold ?variables, got {name!r}", tok)
            if name == "-":
                raise self.error("stream parameters are untyped", tok)
            if name in out:
                raise self.error(f"duplicate parameter {name} in {what}", tok)
            out.append(name)
        return tuple(out)

    def conjunction(self, node: SExpr, allowed: set[str], what: str) -> tuple[Atom, ...]:
        """A plain conjunction of atoms (or one atom, or ()) over `allowed` variables."""
        if not isinstance(node, SList):
            raise self.error(f"{what} must be a conjunction of atoms", node)
        if not node:
            return ()
        head = node[0].lower() if isinstance(node[0], Sym) else None
        items = node[1:] if head == "and" else [node]
        atoms = []
        for item in items:
            if not isinstance(item, SList) or not item or not isinstance(item[0], Sym):
                raise self.error(f"{what} must be a conjunction of atoms", item)
            pred = item[0].lower()
            if pred in ("not", "or", "exists", "forall", "imply", "when", "and"):
                raise self.error(f"{what} must be a plain conjunction (no '{pred}')", item[0])
            args = []
            for tok in item[1:]:
                arg = self.sym(tok, "a term")
                if arg.startswith("?") and arg not in allowed:
                    raise self.error(f"{what} may only use {', '.join(sorted(allowed)) or 'no variables'}; got {arg}", tok)
                args.append(arg)
            if pred != "=":
                declared = self.predicates.get(pred) if self.predicates is not None else None
                if declared is None:
                    declared = self.undeclared.setdefault(pred, len(args))
                if declared != len(args):
                    raise self.error(f"predicate {pred!r} takes {declared} arguments", item)
                self.atom_uses.append((pred, len(args), self.file) + where(item))
            atoms.append(Atom(pred, tuple(args)))
        return tuple(atoms)

    def stream(self, node: SList, wild: bool = False) -> StreamDef:
        if len(node) < 2:
            raise self.error(f"({node[0]} NAME ...) needs a name", node)
        name = self.sym(node[1], "a stream name")
        kw = keyword_values(node, 2, (":inputs", ":domain", ":outputs", ":certified", ":fluents"), self.file)
        inputs = self.params(kw[":inputs"], ":inputs") if ":inputs" in kw else ()
        outputs = self.params(kw[":outputs"], ":outputs") if ":outputs" in kw else ()
        both = set(inputs) & set(outputs)
        if both:
            raise self.error(f"inputs and outputs overlap: {', '.join(sorted(both))}", kw.get(":outputs", node))
        domain = self.conjunction(kw[":domain"], set(inputs), ":domain") if ":domain" in kw else ()
        certified = self.conjunction(kw[":certified"], set(inputs) | set(outputs), ":certified") if ":certified" in kw else ()
        fluents: tuple[str, ...] = ()
        if ":fluents" in kw:
            fl = kw[":fluents"]
            if not isinstance(fl, SList):
                raise self.error(":fluents must be a list of predicate names", fl)
            fluents = tuple(self.sym(t, "a predicate name") for t in fl)
        if not certified:
            raise self.error(f"stream {name!r} certifies nothing", node)
        return StreamDef(name, "stream" if outputs else "test", inputs, domain, outputs, certified, fluents, wild=wild)

    def head_external(self, node: SList, kind: str) -> StreamDef:
        if len(node) not in (2, 3) or not isinstance(node[1], SList) or not node[1]:
            raise self.error(f"expected (:{kind} (NAME ?args) DOMAIN)", node)
        head = node[1]
        name = self.sym(head[0], f"a {kind} name")
        inputs = self.params(head.tail(), f"{kind} arguments")
        domain = self.conjunction(node[2], set(inputs), ":domain") if len(node) == 3 else ()
        if kind == "function":
            return StreamDef(name, "function", inputs, domain, head=FuncTerm(name, inputs))
        atom = Atom(name, inputs)
        return StreamDef(name, "predicate", inputs, domain, (), (atom,), head=atom)

    def rule(self, node: SList, index: int) -> StreamDef:
        kw = keyword_values(node, 1, (":inputs", ":domain", ":certified"), self.file)
        inputs = self.params(kw[":inputs"], ":inputs") if ":inputs" in kw else ()
        domain = self.conjunction(kw[":domain"], set(inputs), ":domain") if ":domain" in kw else ()
        certified = self.conjunction(kw[":certified"], set(inputs), ":certified") if ":certified" in kw else ()
        if not certified:
            raise self.error("rule certifies nothing", node)
        return StreamDef(f"rule-{index}", "rule", inputs, domain, (), certified)

    def optimizer(self, node: SList) -> tuple[OptimizerDef, list[StreamDef], list[tuple[str, SExpr]]]:
        """`(:optimizer NAME ENTRY...)`: its components as streams named as PDDLStream names them (NAME-VARS for
        `(:variables (?v...) :inputs :domain :graph)`, NAME-PRED for `(:constraint (PRED ?a...) :necessary)`),
        and its `(:objective FUNCTION)` names with where each is written (checked against the file's functions)."""
        if len(node) < 2:
            raise self.error("(:optimizer NAME ...) needs a name", node)
        name = self.sym(node[1], "an optimizer name")
        parts: list[StreamDef] = []
        objectives: list[tuple[str, SExpr]] = []
        for item in node[2:]:
            if not isinstance(item, SList) or not item or not isinstance(item[0], Sym):
                raise self.error("an optimizer holds (:variables ...), (:constraint ...) and (:objective ...) entries", item)
            key = item[0].lower()
            if key == ":variables":
                kw = keyword_values(item, 0, (":variables", ":inputs", ":domain", ":graph"), self.file)
                variables = self.params(kw[":variables"], ":variables")
                if not variables:
                    raise self.error(":variables needs at least one ?variable", kw[":variables"])
                inputs = self.params(kw[":inputs"], ":inputs") if ":inputs" in kw else ()
                both = set(inputs) & set(variables)
                if both:
                    raise self.error(f"inputs and variables overlap: {', '.join(sorted(both))}", kw[":variables"])
                domain = self.conjunction(kw[":domain"], set(inputs), ":domain") if ":domain" in kw else ()
                graph = self.conjunction(kw[":graph"], set(inputs) | set(variables), ":graph") if ":graph" in kw else ()
                if not graph:
                    raise self.error(f"the variables {' '.join(variables)} of optimizer {name!r} certify nothing "
                                     "(give :graph)", item)
                label = f"{name}-{'-'.join(v[1:] for v in variables)}"
                parts.append(StreamDef(label, "stream", inputs, domain, variables, graph, optimizer=name))
            elif key == ":constraint":
                kw = keyword_values(item, 0, (":constraint", ":necessary"), self.file)
                head = kw[":constraint"]
                if not isinstance(head, SList) or not head or not isinstance(head[0], Sym):
                    raise self.error(":constraint must be one atom (PREDICATE ?arg ...)", head)
                args = self.params(head.tail(), "a constraint's arguments")
                certified = self.conjunction(head, set(args), ":constraint")
                domain = self.conjunction(kw[":necessary"], set(args), ":necessary") if ":necessary" in kw else ()
                parts.append(StreamDef(f"{name}-{certified[0].pred}", "test", args, domain, (), certified,
                                       optimizer=name))
            elif key == ":objective":
                if len(item) != 2:
                    raise self.error("expected (:objective FUNCTION)", item)
                objectives.append((self.sym(item[1], "a function name"), item[1]))
            else:
                raise self.error(f"unknown optimizer entry {key!r} (expected :variables, :constraint or :objective)",
                                 item[0])
        if not parts:
            raise self.error(f"optimizer {name!r} has no :variables and no :constraint", node)
        opt = OptimizerDef(name, tuple(p.name for p in parts), tuple(o for o, _ in objectives))
        return opt, parts, objectives

    def read(self, text: str) -> StreamFile:
        exprs = read_sexprs(text, self.file)
        if len(exprs) != 1 or not isinstance(exprs[0], SList):
            raise self.error("expected exactly one (define (stream NAME) ...)", exprs[1] if len(exprs) > 1 else Sym("", 1, 1))
        body = exprs[0]
        if len(body) < 2 or not isinstance(body[0], Sym) or body[0].lower() != "define":
            raise self.error("expected (define (stream NAME) ...)", body)
        head = body[1]
        if not isinstance(head, SList) or len(head) != 2 or not isinstance(head[0], Sym) or head[0].lower() != "stream":
            raise self.error("expected (stream NAME)", head)
        name = self.sym(head[1], "a stream file name")
        streams: list[StreamDef] = []
        optimizers: list[tuple[OptimizerDef, SList]] = []
        objectives: list[tuple[str, SExpr]] = []
        for i, item in enumerate(body[2:]):
            if not isinstance(item, SList) or not item or not isinstance(item[0], Sym):
                raise self.error("expected (:stream ...), (:function ...), (:predicate ...), (:rule ...) or "
                                 "(:optimizer ...)", item)
            key = item[0].lower()
            if key == ":optimizer":
                opt, parts, named = self.optimizer(item)
                optimizers.append((opt, item))
                objectives.extend(named)
                for part in parts:
                    if any(t.name == part.name for t in streams):
                        raise self.error(f"duplicate external {part.name!r} (optimizer {opt.name!r} names its "
                                         "components NAME-VARIABLES and NAME-PREDICATE)", item)
                    streams.append(part)
                continue
            if key in (":stream", ":wild-stream"):
                s = self.stream(item, wild=key == ":wild-stream")
            elif key == ":function":
                s = self.head_external(item, "function")
            elif key == ":predicate":
                s = self.head_external(item, "predicate")
            elif key == ":rule":
                s = self.rule(item, i)
            elif key in UNSUPPORTED:
                raise self.error(f"stream-file entry {key!r} is not supported by llmtamp ({UNSUPPORTED[key]})", item[0])
            else:
                raise self.error(f"unknown stream-file entry {key!r}", item[0])
            if any(t.name == s.name for t in streams):
                raise self.error(f"duplicate external {s.name!r}", item)
            streams.append(s)
        functions = {s.name for s in streams if s.kind == "function"}
        for objective, where_ in objectives:
            if objective not in functions:
                raise self.error(f":objective {objective!r} is not a :function of this stream file", where_)
        for opt, item in optimizers:
            if any(s.name == opt.name for s in streams) or sum(o.name == opt.name for o, _ in optimizers) > 1:
                raise self.error(f"optimizer {opt.name!r} has the name of another external (the stream map's "
                                 f"{opt.name!r} is its procedure)", item)
        return StreamFile(name, tuple(streams), tuple(sorted(self.undeclared.items())), tuple(self.atom_uses),
                          tuple(o for o, _ in optimizers))


def parse_streams(text: str, domain: Domain | None = None, file: str | None = None) -> StreamFile:
    """Parse a stream file; with `domain`, arities are checked against the domain's declarations.

    Predicates the domain does not declare are allowed, as in PDDLStream (their arity must be consistent
    within the file); `StreamFile.undeclared` lists them.
    """
    return _StreamReader(file, domain).read(text)


def parse_stream_files(texts: str | Sequence[str] | None, domain: Domain | None = None) -> StreamFile:
    """One or several stream files (PDDLStream accepts a list, or None for none) read as one."""
    if texts is None:
        return StreamFile("none", ())
    if isinstance(texts, str):
        return parse_streams(texts, domain, "stream.pddl")
    if not isinstance(texts, (list, tuple)) or not all(isinstance(t, str) for t in texts):
        raise ParseError("stream_pddl must be a string, a list of strings, or None", "stream.pddl")
    files = [parse_streams(t, domain, f"stream{i}.pddl") for i, t in enumerate(texts)]
    seen: dict[str, str] = {}
    undeclared: dict[str, int] = {}
    for f in files:
        for s in f.streams:
            if s.name in seen:
                raise ParseError(f"external {s.name!r} is declared in two stream files", "stream.pddl")
            seen[s.name] = f.name
        for pred, arity in f.undeclared:
            if undeclared.setdefault(pred, arity) != arity:
                raise ParseError(f"predicate {pred!r} has {undeclared[pred]} and {arity} arguments in two stream files", "stream.pddl")
    for f in files:
        for opt in f.optimizers:
            if opt.name in seen:
                raise ParseError(f"optimizer {opt.name!r} has the name of another external", "stream.pddl")
            seen[opt.name] = f.name
    return StreamFile("+".join(f.name for f in files) or "none", tuple(s for f in files for s in f.streams),
                      tuple(sorted(undeclared.items())), tuple(u for f in files for u in f.atom_uses),
                      tuple(o for f in files for o in f.optimizers))


def check_arities(stream_file: StreamFile, domain: Domain) -> None:
    """What reading the files with `domain` would check, without reading them again: each atom's arity against
    the domain's declaration of its predicate (the first mismatch, in reading order, located)."""
    declared = {p.name: len(p.params) for p in domain.predicates}
    for pred, arity, file, line, col in stream_file.atom_uses:
        if declared.get(pred, arity) != arity:
            raise ParseError(f"predicate {pred!r} takes {declared[pred]} arguments", file, line, col)
