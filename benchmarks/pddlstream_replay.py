"""Independent replay of a plan for a PDDLStream program, in the program's own semantics.

Why: a solver's plan is only as good as the facts it claims. This replay trusts nothing the solver computed
except the plan and the certificate's list of candidate facts:

* every fact a stream with outputs certifies is re-derived by calling the program's own stream function on
  the plan's values (a sampler whose draws do not repeat is accepted as a sample, and counted);
* every predicate a test certifies is decided by calling that test, for every input tuple over the plan's and
  the initial values whose domain facts hold (closed world, as PDDLStream's test semantics);
* the facts claimed of an `:optimizer`'s components (its variables' graphs and its constraints) are handed, all
  at once and over values, to the optimizer's own procedure with no output left free: they hold if it answers
  an assignment (their :domain / :necessary facts are not checked apart);
* a stream with `:fluents` is called with the fluent facts of the state where its fact is used;
* a stream evaluation inside the plan (PDDLStream's deferred streams: a StreamAction / FunctionAction among the
  actions, `StreamStep` here; llmtamp's StreamAction alike) is made when the replay reaches it, and the values it
  gives replace its output placeholders in the later steps and in the claimed facts; a stream step whose domain
  has a fluent condition (PDDLStream's exogenous streams), or whose inputs come from such a step, must find its
  domain holding in the state where the plan makes it, and its facts hold from there on;
* the plan is then simulated step by step in PDDL semantics (llmtamp.pddl.semantics, the same evaluator the
  corpus validator uses) from the initial state, action costs taken from the program's own functions.

The stream functions are called through PDDLStream's calling contract, implemented here (not llmtamp's
adapters), so an adapter bug cannot hide itself.

The work is bounded by what the plan names: facts are indexed by predicate, a join is seeded by what a claim
binds, every stream instance is called (and decided) once, and the test fixpoint is semi-naive (a round only
joins bindings that use a fact new since the round before), so a certificate of a few hundred facts is checked
in well under a second rather than re-joining every test over all values on every round.
"""

from __future__ import annotations

import itertools
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from llmtamp.pddl.model import Atom, Param
from llmtamp.pddl.parser import parse_domain
from llmtamp.pddl.semantics import Evaluator, Universe, apply_action
from llmtamp.streams.parser import parse_stream_files

SAMPLE_DRAWS = 30  # draws of a generator stream tried when re-deriving one of its facts


@dataclass(frozen=True)
class StreamStep:
    """A stream evaluated inside a plan (PDDLStream's StreamAction(name, inputs, outputs) for a deferred stream,
    FunctionAction(name, inputs) for a deferred function): `outputs` are the placeholders later steps use."""

    name: str
    inputs: tuple
    outputs: tuple = ()


@dataclass
class Replay:
    valid: bool
    message: str
    cost: float = 0.0
    checked: int = 0  # stream facts re-derived or decided by a test call
    samples: int = 0  # facts accepted as draws of a non-repeating sampler
    notes: list[str] = field(default_factory=list)


class _Names:
    """Value <-> object name, by value equality (numpy arrays and lists by content)."""

    def __init__(self, constant_map: dict[str, Any]):
        self.by_key: dict[Any, str] = {}
        self.values: dict[str, Any] = {}
        for name, value in constant_map.items():
            self.by_key[_key(value)] = name.lower()
            self.values[name.lower()] = value

    def name(self, value: Any) -> str:
        k = _key(value)
        if k not in self.by_key:
            n = f"v{len(self.by_key)}"
            self.by_key[k] = n
            self.values[n] = value
        return self.by_key[k]


def _key(value: Any) -> Any:
    if isinstance(value, str):
        return ("s", value)
    if hasattr(value, "tolist") and hasattr(value, "shape"):  # numpy array or scalar
        return ("a", repr(value.tolist()))
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(_key(v) for v in value))
    try:
        hash(value)
        return ("h", type(value).__name__, value)
    except TypeError:
        return ("id", id(value))


def _batches(fn: Any, inputs: list, fluents: list | None) -> Iterator[tuple[list, list]]:
    """PDDLStream's calling contract: (output tuples, wild facts) per call of the instance."""
    out = fn(*inputs, fluents=fluents) if fluents is not None else fn(*inputs)
    if isinstance(out, bool):
        yield ([()] if out else []), []
        return
    if out is None:
        yield [], []
        return
    if isinstance(out, tuple):
        yield [out], []
        return
    if isinstance(out, list):
        yield [tuple(t) for t in out], []
        return
    for batch in out:
        if batch is None:
            yield [], []
        elif hasattr(batch, "values") and hasattr(batch, "facts") and not isinstance(batch, (list, tuple)):
            yield [tuple(t) for t in (batch.values or [])], list(batch.facts or [])
        else:
            yield [tuple(t) for t in batch], []


class ReplayUnsupported(Exception):
    """A plan the replay cannot check (not a verdict on the plan)."""


class _Facts:
    """Ground facts indexed by predicate, in the order they were added (a mark of the order lets a join take only
    the facts added since)."""

    def __init__(self, facts=()):
        self.all: set[tuple] = set()
        self.by_pred: dict[str, list[tuple]] = defaultdict(list)
        self.update(facts)

    def __contains__(self, fact: object) -> bool:
        return fact in self.all

    def __len__(self) -> int:
        return len(self.all)

    def __iter__(self) -> Iterator[tuple]:
        return iter(self.all)

    def add(self, fact: tuple) -> None:
        if fact not in self.all:
            self.all.add(fact)
            self.by_pred[fact[0]].append(fact)

    def update(self, facts) -> None:
        for f in facts:
            self.add(f)

    def mark(self) -> dict[str, int]:
        return {p: len(fs) for p, fs in self.by_pred.items()}


def _join(atoms, inputs: tuple, facts: _Facts, objects: set[str], seed: dict[str, str] | None = None,
          since: dict[str, int] | None = None, on_time: Callable[[], None] = lambda: None) -> list[dict[str, str]]:
    """Bindings of `inputs` extending `seed` under which every atom of `atoms` is among `facts` (inputs no atom
    mentions range over `objects`). With `since` (a `_Facts.mark`), only the bindings that use a fact added after
    it: the k-th atom matches a new fact, the atoms before it old ones (semi-naive evaluation). `on_time` is called
    between atoms (it raises past the replay's time bound)."""
    atoms = list(atoms)
    free = [i for i in inputs if not any(i in a.args for a in atoms) and i not in (seed or {})]
    start = [dict(seed or {})]
    if since is None or free:
        found = _match(atoms, facts, start, [(0, None)] * len(atoms), on_time)
    else:
        found = []
        for k in range(len(atoms)):
            cuts = [since.get(a.pred, 0) for a in atoms]
            found += _match(atoms, facts, start, [(0, c) if j < k else (c, None) if j == k else (0, None)
                                                  for j, c in enumerate(cuts)], on_time)
    for i in free:
        found = [{**b, i: o} for b in found for o in sorted(objects)]
    return found


def _match(atoms, facts: _Facts, bindings: list[dict[str, str]], ranges,
           on_time: Callable[[], None] = lambda: None) -> list[dict[str, str]]:
    """`bindings` extended atom by atom; atom j matches the facts of its predicate in the index range ranges[j]
    (an atom whose arguments are all bound, over the whole range, is a set lookup)."""
    for atom, (lo, hi) in zip(atoms, ranges):
        on_time()
        if lo == 0 and hi is None:
            bound = [b for b in bindings if all(not a.startswith("?") or a in b for a in atom.args)]
            if len(bound) == len(bindings):
                bindings = [b for b in bindings if _ground(atom, b) in facts]
                if not bindings:
                    return []
                continue
        of_pred = facts.by_pred.get(atom.pred, [])[lo:hi]
        bindings = [nb for b in bindings for f in of_pred for nb in [_unify(atom, f, b)] if nb is not None]
        if not bindings:
            return []
    return bindings


def _unify(pattern: Atom, fact: tuple, binding: dict[str, str]) -> dict[str, str] | None:
    if pattern.pred != fact[0] or len(pattern.args) != len(fact) - 1:
        return None
    b = dict(binding)
    for p, a in zip(pattern.args, fact[1:]):
        if p.startswith("?"):
            if b.setdefault(p, a) != a:
                return None
        elif p.lower() != a:
            return None
    return b


def _ground(atom: Atom, b: dict[str, str]) -> tuple:
    return (atom.pred,) + tuple(b.get(a, a.lower()) for a in atom.args)


def replay(problem: Any, plan: list, certificate: list[tuple], deadline: float | None = None) -> Replay:
    """Replay `plan` of a PDDLStream `problem` (its 6 fields): steps (action name, argument values), and
    `StreamStep`s where the solver left a stream to be evaluated during the plan. Raises ReplayUnsupported for a
    plan it cannot check, and when time.monotonic() passes `deadline` (a bound on checking, not a verdict)."""
    def on_time() -> None:
        if deadline is not None and time.monotonic() > deadline:
            raise ReplayUnsupported("the replay ran past its time bound")

    domain_pddl, constant_map, stream_pddl, stream_map, init, goal = problem
    unbound = parse_stream_files(stream_pddl)
    domain = parse_domain(domain_pddl, "domain.pddl", pddlstream=True, extra_predicates=dict(unbound.undeclared),
                          extra_functions={s.name: len(s.inputs) for s in unbound.streams if s.kind == "function"})
    streams = list(parse_stream_files(stream_pddl, domain).streams)
    fns = {str(k).lower(): v for k, v in (stream_map.items() if isinstance(stream_map, dict) else [])}
    names = _Names(dict(constant_map or {}))
    out = Replay(True, "plan is valid")

    def fact_names(f: tuple) -> tuple:
        return (str(f[0]).lower(),) + tuple(names.name(v) for v in f[1:])

    static = _Facts()
    state: set[tuple] = set()
    numeric: dict[tuple, float] = {}
    fluent_preds: set[str] = set()
    for a in domain.actions:
        fluent_preds |= _effect_preds(a.effect)
    for f in init:
        if f[0] == "=":
            numeric[fact_names(f[1])] = float(f[2])
        elif str(f[0]).lower() in fluent_preds:
            state.add(fact_names(f))
        else:
            static.add(fact_names(f))
    call = _Calls(fns, names)
    steps, rename, step_facts, in_state, why = _stream_steps(plan, streams, call, names, fluent_preds)
    if why:
        return Replay(False, why, notes=out.notes)
    made_in_state = {f for made in in_state for f in made.certified}
    claimed = [g for g in (tuple(rename.get(a, a) for a in fact_names(f)) for f in certificate
                           if f[0] != "=" and not str(f[0]).startswith(("_", "~"))) if g not in made_in_state] + step_facts

    # an :optimizer's facts are checked together, by its own procedure, with no variable left free
    components = [s for s in streams if s.optimizer is not None]
    streams = [s for s in streams if s.optimizer is None]
    for opt in sorted({s.optimizer for s in components if s.optimizer is not None}):
        preds = {a.pred for s in components if s.optimizer == opt for a in s.certified}
        facts = [f for f in claimed if f[0] in preds and f not in static]
        if not facts:
            continue
        on_time()
        if _optimizer_accepts(fns[opt], [(f[0],) + tuple(names.values[a] for a in f[1:]) for f in facts]):
            static.update(facts)
            out.checked += len(facts)
        else:
            out.notes.append(f"optimizer {opt} rejects the {len(facts)} facts claimed of it")

    test_preds = {a.pred for s in streams if s.is_test and s.kind != "rule" for a in s.certified}
    generators = [s for s in streams if s.kind == "stream" and not s.fluents]
    fluent_certified = {a.pred for s in streams if s.fluents for a in s.certified}
    tests = [s for s in streams if s.is_test and not s.fluents]

    # one fixpoint: claimed facts of generator streams re-derived by calls, rules applied, tests decided; each
    # round joins the tests only over bindings that use a fact new since the round before
    pending = [f for f in claimed if f not in static and f[0] not in test_preds | fluent_preds | fluent_certified]
    objects = set(names.values) | {o for f in list(static) + list(state) for o in f[1:]}
    claims = _Facts(claimed)
    searched: dict[tuple, dict[str, int]] = {}  # claim -> the mark of `static` at its last domain search
    decided: set[tuple] = set()
    since: dict[str, int] | None = None
    while True:
        size = len(static)
        # claims that name all of a call's inputs first, to their own fixpoint (cashpoint's (withdraw w p1 p2 m1 m2)
        # gives its (pcash p2) too, once (pcash p1) is in); a claim that leaves inputs open is then bound through
        # the claims of the same call's other facts, and only failing that searched over the domain's join, each
        # time over the bindings that use a fact new since its last search
        progress = True
        while progress:
            progress = False
            for f in list(pending):
                on_time()
                if f in static or _derive_claim(f, generators, static, objects, call, names, test_preds, out, claims):
                    pending.remove(f)
                    progress = True
        for f in list(pending):
            on_time()
            if f in static or _derive_claim(f, generators, static, objects, call, names, test_preds, out, claims,
                                            searched):
                pending.remove(f)
        objects |= {o for f in static for o in f[1:]}
        mark = static.mark()
        for s in tests:
            for b in _join(s.domain, s.inputs, static, objects, since=since, on_time=on_time):
                on_time()  # per binding: on a roadmap most are decided already, and they are millions
                combo = tuple(b[i] for i in s.inputs)
                if (s.name, combo) in decided:
                    continue
                decided.add((s.name, combo))
                if s.kind == "rule":
                    ok = True
                elif s.kind == "test":
                    ok = any(outs for outs, _ in call.first(s, combo))
                else:
                    ok = bool(fns[s.name](*[names.values[n] for n in combo]))
                out.checked += s.kind != "rule"
                if ok:
                    static.update(_ground(c, b) for c in s.certified)
        since = mark
        if len(static) == size:
            break
    for f in pending:
        out.notes.append(f"claimed fact not re-derived: ({' '.join(map(str, f))})")

    universe = Universe(domain, [Param(o) for o in sorted(objects | {o for _, args in steps for o in args})])
    actions = {a.name: a for a in domain.actions}
    fluent_streams = [s for s in streams if s.fluents]
    made: set[tuple] = set()  # facts of the stream steps made so far in the states they needed

    def make_in_state(before: int) -> str:
        for m in in_state:
            if m.before == before:
                missing = [d for d in m.domain if d not in static and d not in state and d not in made]
                if missing:
                    return (f"plan step {m.position}: the domain of stream {m.name} does not hold there "
                            f"(({' '.join(missing[0])}))")
                made.update(m.certified)
        return ""

    for i, (name, args) in enumerate(steps):
        on_time()
        action = actions.get(name)
        if action is None or len(action.params) != len(args):
            return Replay(False, f"step {i + 1}: no action {name}/{len(args)}", out.cost, out.checked, out.samples, out.notes)
        why = make_in_state(i)
        if why:
            return Replay(False, why, out.cost, out.checked, out.samples, out.notes)
        local = static.all | state | made | _fluent_facts(fluent_streams, claimed, static, state, call, names, out)
        ev = Evaluator(domain, universe, local)
        binding = dict(zip([p.name for p in action.params], args))
        if not ev.holds(action.precondition, binding):
            return Replay(False, f"step {i + 1} ({name} {' '.join(args)}): precondition false", out.cost, out.checked,
                          out.samples, out.notes)
        new_local, eff = apply_action(ev, action, args, local)
        for term in eff.cost_terms:
            value = term if isinstance(term, float) else _function_value(term, streams, fns, names, numeric)
            if value is None:
                return Replay(False, f"step {i + 1}: no value for ({' '.join(term)})", out.cost, out.checked,
                              out.samples, out.notes)
            out.cost += value
        state = {f for f in new_local if f[0] in fluent_preds}
    why = make_in_state(len(steps))
    if why:
        return Replay(False, why, out.cost, out.checked, out.samples, out.notes)
    final = static.all | state | made | _fluent_facts(fluent_streams, claimed, static, state, call, names, out)
    if not Evaluator(domain, universe, final).holds(_formula(goal, names), {}):
        return Replay(False, "goal not reached", out.cost, out.checked, out.samples, out.notes)
    return out


def _optimizer_accepts(procedure: Any, facts: list[tuple]) -> bool:
    """PDDLStream's optimizer contract, `procedure(outputs, facts, hint=...)` returning a generator of answers
    (its from_list_fn) or one answer: the facts hold if its first answer has an assignment (here of no outputs)."""
    answer = procedure([], facts, hint={})
    if isinstance(answer, Iterator):
        answer = next(answer, None)
    if answer is None:
        return False
    assignments = getattr(answer, "assignments", answer)
    return bool(list(assignments))


@dataclass(frozen=True)
class _InState:
    """A stream step whose domain needs the state where the plan makes it (a fluent condition, as PDDLStream's
    exogenous streams, or inputs from such a step): its domain is checked, and its facts added, before action
    `before`."""

    name: str
    position: int  # its place in the plan, from 1
    before: int
    domain: tuple[tuple, ...]
    certified: tuple[tuple, ...]


def _stream_steps(plan: list, streams, call: _Calls, names: _Names,
                  fluent_preds: set[str]) -> tuple[list, dict, list, list[_InState], str]:
    """The plan's actions with object names, each StreamStep made in plan order: (the actions, where the values
    its calls gave replace their output placeholders; the placeholder renaming; the facts those calls certify, to be
    re-derived like the certificate's claims; the steps made in their state instead (_InState); why a stream step
    cannot be made, or "")."""
    by_name = {s.name: s for s in streams}
    rename: dict[str, str] = {}
    actions: list[tuple[str, tuple]] = []
    certified: list[tuple] = []
    in_state: list[_InState] = []
    from_state: set[str] = set()  # outputs of steps made in their state
    for i, step in enumerate(map(_as_step, plan)):
        if not isinstance(step, StreamStep):
            name, args = step
            actions.append((str(name).lower(), tuple(rename.get(n, n) for n in map(names.name, args))))
            continue
        s = by_name.get(step.name.lower())
        if s is None:
            return actions, rename, certified, in_state, f"plan step {i + 1}: no stream {step.name}"
        if s.fluents:
            raise ReplayUnsupported(f"a deferred stream with :fluents ({s.name}) is not replayed")
        if s.kind == "function":  # a deferred cost: its value is taken where an action's cost uses it
            continue
        inputs = tuple(rename.get(n, n) for n in map(names.name, step.inputs))
        outs = next((t for batch, _ in call.first(s, inputs) for t in batch if len(t) == len(s.outputs)), None)
        if outs is None or len(step.outputs) != len(s.outputs):
            return actions, rename, certified, in_state, (f"plan step {i + 1}: stream {s.name} gives no output "
                                                          f"for ({' '.join(inputs)})")
        b = dict(zip(s.inputs, inputs))
        b.update(zip(s.outputs, map(names.name, outs)))
        rename.update(zip(map(names.name, step.outputs), map(names.name, outs)))
        facts = [_ground(c, b) for c in s.certified]
        if any(a.pred in fluent_preds for a in s.domain) or from_state & set(inputs):
            in_state.append(_InState(s.name, i + 1, len(actions), tuple(_ground(d, b) for d in s.domain),
                                     tuple(facts)))
            from_state.update(b[o] for o in s.outputs)
        else:
            certified += facts
    return actions, rename, certified, in_state, ""


def _as_step(step: Any) -> Any:
    """A plan step as the replay reads it: an object with a name and inputs (PDDLStream's StreamAction and
    FunctionAction, llmtamp's StreamAction) as a StreamStep, anything else as (action name, argument values)."""
    if isinstance(step, StreamStep) or not (hasattr(step, "name") and hasattr(step, "inputs")):
        return step
    return StreamStep(str(step.name), tuple(step.inputs), tuple(getattr(step, "outputs", ())))


def _derive_claim(f, generators, static: _Facts, objects, call, names, test_preds, out: Replay, claims: _Facts,
                  searched: dict | None = None) -> bool:
    """Add to `static` the facts of a generator call whose domain holds and that gives the claimed fact `f`. Without
    `searched`: only calls whose inputs `f` names. With it: also calls whose inputs the claims of the call's other
    certified facts name, then calls found by joining the stream's domain over `static` (only bindings that use a
    fact new since `searched[f]`, the mark of the last search for `f`). Facts of a test's predicate count when the
    call gave them; a draw accepted as a sample certifies none."""
    for s in generators:
        for c in s.certified:
            b0 = _unify(c, f, {})
            if b0 is None:
                continue
            unbound = [i for i in s.inputs if i not in b0]
            if unbound and searched is None:
                continue
            candidates: Iterator[dict[str, str]] = iter([b0])
            if unbound:
                others = [a for a in s.certified if a is not c]
                named = (b for b in _join(others, (), claims, objects, seed=b0) if all(i in b for i in s.inputs))
                candidates = itertools.chain(named, _lazy(_join, s.domain, s.inputs, static, objects, seed=b0,
                                                                   since=(searched or {}).get(f)))
            for b in candidates:
                b = {**b0, **b}
                if not all(_ground(d, b) in static for d in s.domain):
                    continue
                derived, sampled = _rederive(s, b, tuple(b[i] for i in s.inputs), call, names, f)
                if derived is None:
                    continue
                static.update(g for g in derived if not (sampled and g[0] in test_preds))
                out.checked += not sampled
                out.samples += sampled
                return True
    if searched is not None:
        searched[f] = static.mark()
    return False


def _lazy(make, *args, **kwargs) -> Iterator:
    """The items of make(*args, **kwargs), made only when the first is asked for."""
    yield from make(*args, **kwargs)


class _Calls:
    """Calls of the program's stream functions: each instance is called once and its draws kept in order (later
    draws come from the same call), and whether it repeats is found once."""

    def __init__(self, fns: dict, names: _Names):
        self.fns, self.names = fns, names
        self.kept: dict[tuple, tuple[list, Iterator]] = {}
        self._repeats: dict[tuple, bool] = {}

    def _call(self, s, inputs: tuple, fluents: list | None) -> Iterator[tuple[list, list]]:
        values = [self.names.values[n] for n in inputs]
        fl = None if fluents is None else [(f[0],) + tuple(self.names.values[a] for a in f[1:]) for f in fluents]
        return _batches(self.fns[s.name], values, fl)

    def first(self, s, inputs: tuple, fluents: list | None = None, draws: int = 1) -> list[tuple[list, list]]:
        key = (s.name, inputs, None if fluents is None else tuple(sorted(fluents)))
        if key not in self.kept:
            self.kept[key] = ([], self._call(s, inputs, fluents))
        got, it = self.kept[key]
        if len(got) < draws:
            got.extend(itertools.islice(it, draws - len(got)))
        return got[:draws]

    def repeats(self, s, inputs: tuple) -> bool:
        """Whether a fresh call of the instance gives what the first did (a sampler does not)."""
        key = (s.name, inputs)
        if key not in self._repeats:
            fresh = list(itertools.islice(self._call(s, inputs, None), 1))
            self._repeats[key] = _batch_keys(fresh) == _batch_keys(self.first(s, inputs))
        return self._repeats[key]


def _batch_keys(batches: list[tuple[list, list]]) -> list:
    return [(tuple(_key(t) for t in outs), tuple(_key(w) for w in wild)) for outs, wild in batches]


def _rederive(s, b: dict[str, str], inputs: tuple, call: _Calls, names: _Names, fact: tuple,
              fluents: list | None = None) -> tuple[set | None, bool]:
    """Certified facts of a call of `s` on `inputs` that gives `fact`, and whether they were accepted as a draw of
    a non-repeating sampler; None when no call gives it."""
    repeats = fluents is not None or call.repeats(s, inputs)
    batches = call.first(s, inputs, fluents, 1 if repeats else SAMPLE_DRAWS)
    for outs, wild in batches:
        wild_names = {(str(w[0]).lower(),) + tuple(names.name(v) for v in w[1:]) for w in wild}
        if fact in wild_names:
            return wild_names, False
        for tup in outs:
            if len(tup) != len(s.outputs):
                continue
            ob = dict(b)
            ob.update((o, names.name(v)) for o, v in zip(s.outputs, tup))
            got = {_ground(c, ob) for c in s.certified}
            if fact in got:
                return got | wild_names, False
    if not repeats and all(o in b for o in s.outputs):
        return {_ground(c, b) for c in s.certified}, True
    return None, False


def _function_value(term: tuple, streams, fns: dict, names: _Names, numeric: dict) -> float | None:
    if term in numeric:
        return numeric[term]
    fn = fns.get(term[0])
    if fn is None or not any(s.kind == "function" and s.name == term[0] for s in streams):
        return None
    return float(fn(*[names.values[a] for a in term[1:]]))


def _fluent_facts(fluent_streams, claimed, static: _Facts, state, call: _Calls, names: _Names,
                  out: Replay) -> set[tuple]:
    """Facts of `:fluents` streams in this state: tests decided and generator facts re-derived, each called with
    the state's facts of its fluent predicates."""
    facts: set[tuple] = set()
    objects = {o for f in list(static) + list(state) for o in f[1:]}
    for s in fluent_streams:
        fluents = sorted(f for f in state if f[0] in {p.lower() for p in s.fluents})
        if s.is_test:
            for b in _join(s.domain, s.inputs, static, objects):
                out.checked += 1
                if any(o for o, _ in call.first(s, tuple(b[i] for i in s.inputs), fluents)):
                    facts |= {_ground(c, b) for c in s.certified}
            continue
        for f in claimed:
            for c in s.certified:
                b = _unify(c, f, {})
                if b is None or not all(i in b for i in s.inputs):
                    continue
                got, _ = _rederive(s, b, tuple(b[i] for i in s.inputs), call, names, f, fluents)
                if got:
                    facts |= got
                    out.checked += 1
    return facts


def _formula(g: Any, names: _Names):
    from llmtamp.pddl.model import And, Exists, Forall, Imply, Not, Or

    head = str(g[0]).lower()
    if head in ("and", "or"):
        return (And if head == "and" else Or)(tuple(_formula(p, names) for p in g[1:]))
    if head == "not":
        return Not(_formula(g[1], names))
    if head == "imply":
        return Imply(_formula(g[1], names), _formula(g[2], names))
    if head in ("exists", "forall"):
        params = tuple(Param(str(v).lower()) for v in g[1])
        return (Exists if head == "exists" else Forall)(params, _formula(g[2], names))
    args = tuple(a.lower() if isinstance(a, str) and a.startswith("?") else names.name(a) for a in g[1:])
    return Atom(head, args)


def _effect_preds(effect: Any) -> set[str]:
    from llmtamp.pddl.semantics import effect_leaves

    preds = set()
    for leaf, _conditions, _params in effect_leaves(effect):
        atom = getattr(leaf, "atom", None)
        if atom is not None:
            preds.add(atom.pred)
    return preds
