"""Reader for `(define (stream NAME) ...)` files, with the PDDLStream rules checked and located."""

from __future__ import annotations

from llmtamp.errors import ParseError
from llmtamp.pddl.model import Atom, Domain, FuncTerm
from llmtamp.pddl.sexpr import SList, Sym, keyword_values, read_sexprs, where
from llmtamp.streams.definitions import StreamDef, StreamFile


class _StreamReader:
    def __init__(self, file: str | None, domain: Domain | None):
        self.file = file
        self.domain = domain
        self.predicates = {p.name: len(p.params) for p in domain.predicates} if domain else None

    def error(self, msg: str, node) -> ParseError:
        line, col = where(node)
        return ParseError(msg, self.file, line, col)

    def sym(self, node, what: str) -> str:
        if not isinstance(node, Sym):
            raise self.error(f"expected {what}, got a list", node)
        return node.lower()

    def params(self, node, what: str) -> tuple[str, ...]:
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

    def conjunction(self, node, allowed: set[str], what: str) -> tuple[Atom, ...]:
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
            if self.predicates is not None and pred != "=":
                if pred not in self.predicates:
                    raise self.error(f"predicate {pred!r} is not declared in the domain", item[0])
                if self.predicates[pred] != len(args):
                    raise self.error(f"predicate {pred!r} takes {self.predicates[pred]} arguments", item)
            atoms.append(Atom(pred, tuple(args)))
        return tuple(atoms)

    def stream(self, node: SList) -> StreamDef:
        if len(node) < 2:
            raise self.error("(:stream NAME ...) needs a name", node)
        name = self.sym(node[1], "a stream name")
        kw = keyword_values(node, 2, (":inputs", ":domain", ":outputs", ":certified", ":fluents"), self.file)
        inputs = self.params(kw[":inputs"], ":inputs") if ":inputs" in kw else ()
        outputs = self.params(kw[":outputs"], ":outputs") if ":outputs" in kw else ()
        both = set(inputs) & set(outputs)
        if both:
            raise self.error(f"inputs and outputs overlap: {', '.join(sorted(both))}", kw.get(":outputs", node))
        domain = self.conjunction(kw[":domain"], set(inputs), ":domain") if ":domain" in kw else ()
        certified = self.conjunction(kw[":certified"], set(inputs) | set(outputs), ":certified") if ":certified" in kw else ()
        fluents = ()
        if ":fluents" in kw:
            fl = kw[":fluents"]
            if not isinstance(fl, SList):
                raise self.error(":fluents must be a list of predicate names", fl)
            fluents = tuple(self.sym(t, "a predicate name") for t in fl)
        if not certified:
            raise self.error(f"stream {name!r} certifies nothing", node)
        return StreamDef(name, "stream" if outputs else "test", inputs, domain, outputs, certified, fluents)

    def head_external(self, node: SList, kind: str) -> StreamDef:
        if len(node) not in (2, 3) or not isinstance(node[1], SList) or not node[1]:
            raise self.error(f"expected (:{kind} (NAME ?args) DOMAIN)", node)
        head = node[1]
        name = self.sym(head[0], f"a {kind} name")
        inputs = self.params(SList(head[1:], *where(head)), f"{kind} arguments")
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
        for i, item in enumerate(body[2:]):
            if not isinstance(item, SList) or not item or not isinstance(item[0], Sym):
                raise self.error("expected (:stream ...), (:function ...), (:predicate ...) or (:rule ...)", item)
            key = item[0].lower()
            if key == ":stream":
                s = self.stream(item)
            elif key == ":function":
                s = self.head_external(item, "function")
            elif key == ":predicate":
                s = self.head_external(item, "predicate")
            elif key == ":rule":
                s = self.rule(item, i)
            else:
                raise self.error(f"unknown stream-file entry {key!r}", item[0])
            if any(t.name == s.name for t in streams):
                raise self.error(f"duplicate external {s.name!r}", item)
            streams.append(s)
        return StreamFile(name, tuple(streams))


def parse_streams(text: str, domain: Domain | None = None, file: str | None = None) -> StreamFile:
    """Parse a stream file; with `domain`, predicates are checked against the domain's declarations."""
    return _StreamReader(file, domain).read(text)
