"""MODEL design: the LLM writes the PDDLStream abstraction (domain, streams, stream->function mapping,
init and goal) and ADAPTIVE plans in it; the domain's ground-truth simulator judges the plan afterwards.

`design(domain, model, counters, mode, seed, deadline) -> (problem, stream_info)` (and `run_design`, which also
reports rounds and failures) holds one chat (role "model"). The system prompt
explains PDDLStream and shows one worked example (the 1D pick-and-place toy of `llmtamp.examples`, not a
benchmark domain; its domain and stream files are in the prompt set, prompts/model_example_*.txt); the first user prompt gives the goal in words, the scene geometry, the symbols, named
initial values (`p0`, `q0`, ...: every continuous value of the initial state), the available functions (the
domain's own stream callables, by name, with their argument order) and the actions the simulator executes.
The answer (prompts/model_system.txt) has the sections `--Domain--:`, `--Streams--:`, `--Mapping--:`,
`--Init--:` and `--Goal--:`, or `--Cannot--:` (counted as MODEL failure `refused`; `llm.max_rounds` of them in a
row, where it is not 0, end the run as gave_up: GaveUpError). Parse errors (with
line:col), mapping errors, init/goal errors and planning failures of a short probe go back in the next prompt
until the deadline; each unusable answer is counted as a MODEL failure (`format`, `probe`, or, under
`protocol.model_conditional_effects = false` where the paper says they are unsupported, `conditional_effects`).
Under `protocol.model_action_notes = false` the simulator's actions are listed by signature only, without our
notes on what each requires.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

from llmtamp import timebase
from llmtamp.algorithms.api import PDDLStreamProblem, solve
from llmtamp.domains.base import DomainInstance
from llmtamp.errors import GaveUpError, LlmTampError, ParseError, ProviderError
from llmtamp.llm.types import ChatModel
from llmtamp.llm_planners.parsing import MissingSection, parse_action, quote, section_lines
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.llm_planners.templates import render, text as template_text
from llmtamp.pddl.model import Domain, When
from llmtamp.planners.pool import PlannerPool
from llmtamp.settings.protocol import ProtocolSettings
from llmtamp.pddl.parser import parse_domain
from llmtamp.pddl.sexpr import SList, read_sexprs
from llmtamp.pddl.walk import effect_nodes
from llmtamp.streams.adapters import StreamFn
from llmtamp.streams.definitions import StreamDef, StreamFile
from llmtamp.streams.parser import parse_streams

log = logging.getLogger(__name__)

SECTIONS = ("--Domain--:", "--Streams--:", "--Mapping--:", "--Init--:", "--Goal--:")
CANNOT = "--Cannot--:"
PROBE_S = 10.0  # at most this long (and a quarter of the time left) to try planning in a new abstraction
MAX_PROBLEMS = 12  # problems reported per feedback message
VALUE_PREFIX = {"Pose": "p", "BaseConf": "q", "Conf": "q"}

# An abstraction that cannot be solved: what `design` returns when no usable answer came before the deadline,
# so the run ends unsolved (timeout) instead of silently falling back to the engineered abstraction.
NO_ABSTRACTION = PDDLStreamProblem(
    domain_pddl="(define (domain no-abstraction) (:predicates (designed)))",
    stream_pddl="(define (stream no-abstraction))",
    stream_map={},
    init=[],
    goal=("designed",),
)


class DesignRejected(LlmTampError):
    """An answer that cannot become a PDDLStreamProblem; `problems` are the lines fed back to the model."""

    def __init__(self, problems: list[str], refused: bool = False, kind: str = "format"):
        self.problems = problems
        self.refused = refused
        self.kind = "refused" if refused else kind  # the MODEL failure counter it increments
        super().__init__("; ".join(problems))


@dataclass(frozen=True)
class Function:
    """One available Python function: the benchmark's stream, test or numeric function."""

    name: str
    kind: str  # "stream" | "test" | "function"
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    callable: Any
    text: str

    def signature(self) -> str:
        head = f"{self.name}({' '.join(self.inputs)})"
        return head + (f" -> ({' '.join(self.outputs)})" if self.outputs else "")


@dataclass
class Catalog:
    """What the model may use: functions by name, named initial values and the problem's symbols."""

    functions: dict[str, Function]
    values: dict[str, Any]  # name -> continuous value
    symbols: dict[str, str]  # symbol -> what it is
    actions: list[str]

    def term(self, token: str) -> Any:
        """A name in an answer -> the Python value it stands for (symbols stay strings)."""
        return self.values.get(token, token)


@dataclass
class Design:
    """An accepted answer turned into a problem."""

    problem: PDDLStreamProblem
    mapping: dict[str, str]
    stream_info: dict = field(default_factory=dict)


# ---- the catalog of the real domain ------------------------------------------------------------------------
def _descriptions() -> dict[str, str]:
    out: dict[str, str] = {}
    for line in template_text("model_functions").splitlines():
        if line.strip() and not line.startswith("#"):
            key, _, text = line.partition(":")
            out[key.strip()] = text.strip()
    return out


def catalog(domain: DomainInstance, action_notes: bool = True) -> Catalog:
    """Functions, named values, symbols and simulator actions of `domain`, in the terms of the prompt
    (`action_notes`: say what each action requires)."""
    real = domain.problem
    pddl = parse_domain(real.domain_pddl, "domain.pddl")
    streams = parse_streams(real.stream_pddl, pddl, "stream.pddl")
    notes = _descriptions()
    fns: dict[str, Function] = {}
    by_lower = {k.lower(): (k, v) for k, v in real.stream_map.items()}
    for s in streams.streams:
        if s.kind == "rule" or s.name.lower() not in by_lower:
            continue
        name, fn = by_lower[s.name.lower()]
        kind = "stream" if s.outputs else ("function" if s.kind == "function" else "test")
        text = notes.get(name) or notes.get(s.name) or f"{kind}; the benchmark's {name}"
        fns[name] = Function(name, kind, s.inputs, s.outputs, fn, text)
    facts = [(f[0], f[1][1:] if f[0] == "=" else f[1:]) for f in real.init]
    symbols: dict[str, list[str]] = {}
    for pred, args in facts:
        for a in args:
            if isinstance(a, str):
                tags = symbols.setdefault(a, [])
                if len(args) == 1 and pred not in tags:
                    tags.append(str(pred))
    values: dict[str, Any] = {}
    seen: set[int] = set()
    for _, args in facts:
        for a in args:
            if not isinstance(a, str) and id(a) not in seen:
                seen.add(id(a))
                prefix = VALUE_PREFIX.get(type(a).__name__, "v")
                n = 0
                while f"{prefix}{n}" in values or f"{prefix}{n}" in symbols:  # a value name never shadows a symbol
                    n += 1
                values[f"{prefix}{n}"] = a
    actions = []
    for a in pddl.actions:
        note = notes.get(f"action {a.name}") if action_notes else None
        actions.append(f"({a.name} {' '.join(p.name for p in a.params)})" + (f": {note}" if note else ""))
    return Catalog(fns, values, {s: ", ".join(t) for s, t in symbols.items()}, actions)


def _goal_words(domain: DomainInstance) -> str:
    text = getattr(domain.scene, "goal_text", "")
    return text or f"achieve {_sexpr(domain.problem.goal)}"


def _sexpr(t: Any) -> str:
    if isinstance(t, (tuple, list)):
        return "(" + " ".join(_sexpr(x) for x in t) + ")"
    return str(t)


# ---- prompts --------------------------------------------------------------------------------------------------
def system_prompt(conditional_effects: bool = True) -> str:
    """The MODEL system prompt; without `conditional_effects` it says they are not supported (as the paper's)."""
    example = render("model_example", domain=template_text("model_example_domain").strip(),
                     streams=template_text("model_example_streams").strip())
    note = "" if conditional_effects else "\n- Conditional effects (when ...) are not supported: write separate actions instead."
    return render("model_system", example=example, conditional=note)


def problem_prompt(domain: DomainInstance, cat: Catalog) -> str:
    values = "\n".join(f"  {n} = {domain.describe_value(v)}" for n, v in cat.values.items()) or "  (none)"
    symbols = "\n".join(f"  {s}" + (f" ({t})" if t else "") for s, t in cat.symbols.items())
    functions = "\n".join(f"  {f.signature()}: {f.text}" for f in cat.functions.values())
    return render(
        "model_problem",
        goal=_goal_words(domain),
        geometry=domain.geometry_text(),
        symbols=symbols,
        values=values,
        functions=functions,
        actions="\n".join(f"  {a}" for a in cat.actions),
    )


# ---- answers --------------------------------------------------------------------------------------------------
def _section(text: str, header: str, problems: list[str]) -> str | None:
    try:
        return "\n".join(section_lines(text, header))
    except MissingSection:
        problems.append(f"the answer has no {header} section")
        return None


def _located(exc: ParseError, source: str) -> str:
    """A parse error with the offending line quoted (line numbers count the section's non-blank lines)."""
    line = source.splitlines()[exc.line - 1] if exc.line and 0 < exc.line <= len(source.splitlines()) else ""
    return exc.located() + (f" (at: {quote(line)})" if line else "")


def _check_mapping(lines: str, streams: StreamFile, cat: Catalog, problems: list[str]) -> dict[str, str]:
    mapping: dict[str, str] = {}
    declared = {s.name: s for s in streams.streams if s.kind != "rule"}
    names = {n.lower(): n for n in cat.functions}
    for line in lines.splitlines():
        left, sep, right = line.replace("=>", "->").partition("->")
        left, right = left.strip().strip("`*").lower(), right.strip().strip("`*").rstrip(";,.")
        if not sep or not left or not right:
            problems.append(f"mapping line {quote(line)!r} is not YOUR_NAME -> FUNCTION_NAME")
            continue
        if left not in declared:
            problems.append(f"mapping names {left!r}, which your stream.pddl does not declare")
            continue
        fn_name = names.get(right.lower())
        if fn_name is None:
            problems.append(f"mapping {left} -> {right!r}: no such function (choose from {', '.join(cat.functions)})")
            continue
        problem = _mismatch(declared[left], cat.functions[fn_name])
        if problem:
            problems.append(f"mapping {left} -> {fn_name}: {problem}")
            continue
        mapping[left] = fn_name
    for name in declared:
        if name not in mapping and not any(p.startswith(f"mapping {name} ") for p in problems):
            problems.append(f"{declared[name].kind} {name} has no mapping line")
    return mapping


def _mismatch(s: StreamDef, fn: Function) -> str:
    kind = "stream" if s.outputs else ("function" if s.kind == "function" else "test")
    if kind != fn.kind:
        return f"your {s.name} is a {kind}, the function is a {fn.kind}"
    if len(s.inputs) != len(fn.inputs):
        return f"{len(s.inputs)} inputs, but the function takes {len(fn.inputs)} {fn.signature()}"
    if len(s.outputs) != len(fn.outputs):
        return f"{len(s.outputs)} outputs, but the function gives {len(fn.outputs)} {fn.signature()}"
    return ""


def _bind(fn: Function, s: StreamDef) -> Any:
    if s.kind == "predicate":
        return fn.callable.fn if isinstance(fn.callable, StreamFn) else fn.callable
    return fn.callable


def _init(lines: str, cat: Catalog, problems: list[str]) -> list[tuple]:
    init = []
    for line in lines.splitlines():
        atom = parse_action(line)
        if atom is None:
            problems.append(f"init line {quote(line)!r} is not one ground atom like (Pred a b)")
            continue
        name, args = atom
        if any(a.startswith("?") for a in args):
            problems.append(f"init atom {quote(line)!r} has a variable")
            continue
        init.append((name, *(cat.term(a) for a in args)))
    return init


def _formula(node: Any, cat: Catalog) -> Any:
    if not isinstance(node, SList):
        return cat.term(str(node).lower())
    if not node:
        raise ValueError("empty ()")
    head = str(node[0]).lower() if not isinstance(node[0], SList) else None
    if head is None:
        raise ValueError("a formula must start with a predicate or a connective")
    if head in ("exists", "forall"):
        if len(node) != 3 or not isinstance(node[1], SList):
            raise ValueError(f"({head} (?vars) formula) takes a variable list and one formula")
        params = [str(v).lower() for v in node[1] if not isinstance(v, SList) and str(v) != "-"]
        return (head, params, _formula(node[2], cat))
    if head in ("and", "or", "not", "imply"):
        return (head, *(_formula(p, cat) for p in node[1:]))
    if any(isinstance(a, SList) for a in node[1:]):
        raise ValueError(f"atom ({head} ...) has a nested list as an argument")
    return (head, *(_formula(a, cat) for a in node[1:]))


def _goal(lines: str, cat: Catalog, problems: list[str]) -> tuple | None:
    try:
        nodes = read_sexprs(lines, "goal")
    except ParseError as exc:
        problems.append(_located(exc, lines))
        return None
    parts = []
    for node in nodes:
        try:
            parts.append(_formula(node, cat))
        except ValueError as exc:
            problems.append(f"goal {quote(str(node))}: {exc}")
    if not parts:
        problems.append("the goal section has no formula")
        return None
    return parts[0] if len(parts) == 1 else ("and", *parts)


def parse_design(text: str, cat: Catalog, stream_info: dict | None = None, conditional_effects: bool = True) -> Design:
    """An answer -> a Design; raises DesignRejected with every problem found (never anything else).
    `conditional_effects = False` rejects a domain with `when` effects (the paper: not supported)."""
    if not isinstance(text, str) or not text.strip():
        raise DesignRejected(["the answer is empty"])
    try:
        return _parse_design(text, cat, stream_info, conditional_effects)
    except DesignRejected:
        raise
    except RecursionError:
        raise DesignRejected(["the answer is nested too deeply to read"]) from None
    except Exception as exc:  # a reader tripping over odd text is still a classified, fed-back failure
        log.warning("unexpected %s while reading an abstraction: %s", type(exc).__name__, exc)
        raise DesignRejected([f"could not read the answer: {type(exc).__name__}: {exc}"]) from None


def _parse_design(text: str, cat: Catalog, stream_info: dict | None, conditional_effects: bool = True) -> Design:
    if _has(text, CANNOT) and not any(_has(text, h) for h in SECTIONS):
        reason = quote(" ".join(section_lines(text, CANNOT))) or "no reason given"
        raise DesignRejected([f"you answered that it cannot be modelled ({reason})"], refused=True)
    problems: list[str] = []
    parts: dict[str, str] = {}
    for h in SECTIONS:
        body = _section(text, h, problems)  # None (and a problem) for a missing section
        if body is not None:
            parts[h] = body
    if problems:
        raise DesignRejected(problems)
    domain_text, stream_text = parts["--Domain--:"], parts["--Streams--:"]
    try:
        pddl: Domain = parse_domain(domain_text, "domain.pddl")
        streams = parse_streams(stream_text, pddl, "stream.pddl")
    except ParseError as exc:
        source = stream_text if exc.file == "stream.pddl" else domain_text
        raise DesignRejected([_located(exc, source)]) from None
    except LlmTampError as exc:
        raise DesignRejected([f"{type(exc).__name__}: {exc}"]) from None
    conditional = [a.name for a in pddl.actions if any(isinstance(e, When) for e in effect_nodes(a.effect))]
    if conditional and not conditional_effects:
        raise DesignRejected([f"action {name}: conditional effects (when ...) are not supported; write the cases as "
                              "separate actions" for name in conditional], kind="conditional_effects")
    mapping = _check_mapping(parts["--Mapping--:"], streams, cat, problems)
    init = _init(parts["--Init--:"], cat, problems)
    goal = _goal(parts["--Goal--:"], cat, problems)
    if problems or goal is None:  # _goal gives None only with a problem added
        raise DesignRejected(problems)
    declared = {s.name: s for s in streams.streams}
    stream_map = {name: _bind(cat.functions[fn], declared[name]) for name, fn in mapping.items()}
    info = {k.lower(): v for k, v in (stream_info or {}).items()}
    mapped_info = {name: info[fn.lower()] for name, fn in mapping.items() if fn.lower() in info}
    problem = PDDLStreamProblem(domain_text, stream_text, stream_map, init, goal)
    return Design(problem, mapping, mapped_info)


def _has(text: str, header: str) -> bool:
    try:
        section_lines(text, header)
        return True
    except MissingSection:
        return False


# ---- the dialog -----------------------------------------------------------------------------------------------
def probe(design_: Design, max_time: float, planners: PlannerPool | None = None) -> str:
    """Plan briefly in the abstraction (Fast Downward borrowed from `planners`, the run's pool): '' when it found a
    plan or ran out of probe time, else the failure."""
    if max_time <= 0:
        return ""
    try:
        solution = solve(design_.problem, algorithm="adaptive", max_time=max_time, stream_info=design_.stream_info,
                         planners=planners)
    except LlmTampError as exc:
        return f"the planner rejected your abstraction: {type(exc).__name__}: {exc}"
    except RecursionError:
        return "the planner rejected your abstraction: formulas nested too deeply"
    except Exception as exc:  # any engine failure on an odd abstraction is a design failure, fed back
        log.warning("probe failed on an LLM abstraction: %s: %s", type(exc).__name__, exc)
        return f"the planner failed on your abstraction: {type(exc).__name__}: {exc}"
    if solution.plan is None and solution.reason != "timeout":
        return (
            "the planner proved your abstraction has no plan: from your initial state, no sequence of your actions "
            "with your streams reaches your goal (check the preconditions, the stream domains and the init atoms)"
        )
    return ""


@dataclass
class DesignResult:
    """The outcome of a design dialog: the problem to plan in and what happened on the way."""

    problem: PDDLStreamProblem
    stream_info: dict = field(default_factory=dict)
    accepted: bool = False
    rounds: int = 0
    failures: list[list[str]] = field(default_factory=list)
    mapping: dict[str, str] = field(default_factory=dict)
    names: dict[str, str] = field(default_factory=dict)


def run_design(
    domain: DomainInstance,
    model: ChatModel,
    counters: FailureCounters,
    mode: str,
    seed: int,
    deadline: float,
    probe_s: float = PROBE_S,
    max_output_tokens: int | None = None,
    protocol: ProtocolSettings | None = None,
    planners: PlannerPool | None = None,
    max_refusals: int = 0,
) -> DesignResult:
    """Ask for an abstraction until one parses, maps and survives a short planning probe, or `deadline`
    (a `timebase.monotonic()` instant) passes; without an accepted answer the problem is NO_ABSTRACTION.
    `max_refusals` (the run's llm.max_rounds; 0: no bound) refusals (`--Cannot--:`) in a row end the design
    with GaveUpError: the model declined the task, and asking it again until the deadline would only burn the
    run's time. ProviderError and TokenLimitError propagate (the run is then an error or token_limit). A request in
    flight is not interrupted at the deadline; `max_output_tokens` bounds each answer where that matters
    (a small local model may otherwise write until its context is full). The probes borrow Fast Downward from
    `planners` (the run's pool; without one each probe starts and stops its own).
    """
    protocol = protocol or ProtocolSettings()
    cat = catalog(domain, protocol.model_action_notes)
    # in-process models stop generating at the deadline
    model.deadline = deadline if model.deadline is None else min(model.deadline, deadline)
    chat = model.start_chat(system_prompt(protocol.model_conditional_effects), mode=mode, seed=seed, role="model",
                            max_output_tokens=max_output_tokens)
    text = problem_prompt(domain, cat)
    result = DesignResult(NO_ABSTRACTION, names={n: domain.describe_value(v) for n, v in cat.values.items()})
    refusals = 0  # in a row
    while timebase.monotonic() < deadline:
        try:
            reply = chat.send(text)
        except ProviderError as exc:
            if exc.kind == "timeout" and timebase.monotonic() >= deadline:
                break  # the answer was cut off by the deadline: no abstraction in time
            raise
        result.rounds += 1
        try:
            d = parse_design(reply.text, cat, domain.stream_info, protocol.model_conditional_effects)
        except DesignRejected as exc:
            counters.model_failure(exc.kind)
            refusals = refusals + 1 if exc.refused else 0
            if max_refusals and refusals >= max_refusals:
                raise GaveUpError(f"MODEL: the model declined to write an abstraction {refusals} times in a row "
                                  f"(llm.max_rounds = {max_refusals}); last answer: {exc.problems[0]}") from None
            problems = exc.problems if not exc.refused else exc.problems + ["the given functions are enough: try again"]
            result.failures.append(problems)
            text = render("model_feedback", problems="\n".join(f"- {p}" for p in problems[:MAX_PROBLEMS]))
            continue
        refusals = 0
        left = deadline - timebase.monotonic()
        failure = probe(d, min(probe_s, left / 4) if math.isfinite(left) else probe_s, planners)
        if failure:
            counters.model_failure("probe")
            result.failures.append([failure])
            text = render("model_feedback", problems=f"- {failure}")
            continue
        result.problem, result.stream_info, result.mapping, result.accepted = d.problem, d.stream_info, d.mapping, True
        break
    log.info("MODEL design: accepted=%s after %d round(s)", result.accepted, result.rounds)
    return result


def design(
    domain: DomainInstance,
    model: ChatModel,
    counters: FailureCounters,
    mode: str,
    seed: int,
    deadline: float,
    protocol: ProtocolSettings | None = None,
    planners: PlannerPool | None = None,
    max_refusals: int = 0,
) -> tuple[PDDLStreamProblem, dict]:
    """(problem, stream_info) for the run: the LLM's abstraction (NO_ABSTRACTION when none was accepted) and
    the priors of the functions it maps to. The probes borrow Fast Downward from `planners` (the run's pool);
    `max_refusals` as in run_design."""
    result = run_design(domain, model, counters, mode, seed, deadline, protocol=protocol, planners=planners,
                        max_refusals=max_refusals)
    return result.problem, result.stream_info


__all__ = ["CANNOT", "NO_ABSTRACTION", "SECTIONS", "Catalog", "Design", "DesignRejected", "DesignResult", "catalog",
           "design", "parse_design", "problem_prompt", "run_design", "system_prompt"]
