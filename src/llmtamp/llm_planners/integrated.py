"""INTEGRATED: one LLM gives the plan and the continuous values the plan needs, in one answer.

The dialog is the PDDL component's (new chat per planning call, PDDL failures fed back in the same chat),
with more in the prompts: the scene geometry, a compact description of every continuous value the task
already has (`DomainInstance.describe_value`; trajectories by their endpoints and length, never point by
point), the action costs, and the '#' objects of the sampler streams (`DomainInstance.llm_samplers`) with
the numbers each needs. Every value of an accepted plan is checked with the stream's own local checks
(`LlmSamplerSpec.check`); rejected values are fed back with their reasons and counted by reason. Values that
pass wait in a `ProposalQueue` until the engine evaluates their stream instance: `proposal_streams` wraps
the engineered streams so that they yield queued proposals first (newest first), so the engine binds the plan's
'#' objects to the LLM's values; under `protocol.integrated_values = llm_then_engineered` they fall back to the
engineered sampler when no proposal is queued, under `llm_only` (the reference, which substituted the LLM's
values into the task) they never do. Under `protocol.integrated_substitution = task` (the reference) an accepted
answer's values are objects of the task at once, their facts kept whether or not the refinement reaches them, and
the queue holds only the latest answer's values; under `queue` a value becomes an object when it is bound. A '#' value the plan uses but the answer leaves out is a `no_samples`
rejection under `protocol.unlisted_values = reject`; under `engineered` (the reference, whose reader accepted a
plan without a `--Poses--:` section, or with a one-line one, which it skipped) it stays optimistic and the
engineered sampler binds it. Values used, rejected and engineered for left-out objects are counted
(`llm_integrated_values_*`).

Answer formats (`protocol.answer_format`; each is read whichever was asked for), after `--Plan--:` with one
ground action per line:
- `llmtamp`: `--Values--:` with lines `(#OBJ INPUT ...): (NUMBERS)` in the spec's fields (x y yaw; x y [theta]);
  the inputs after the object are optional but must match the value's stream inputs when given;
- `reference`: `--Poses--:` with `(#POSE OBJECT SURFACE): (x y z theta)` (z is ignored: the surface fixes it;
  three numbers read as x y theta), and `--Configurations--:` with `(#CONF ROVER #RAY TARGET): (x y)` (a third
  number is ignored; the heading faces the target).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Iterator
from typing import TYPE_CHECKING

from llmtamp.algorithms.instances import StreamInstance, StreamResult
from llmtamp.algorithms.optimistic import named_by, offers
from llmtamp.domains.base import DomainInstance, LlmSamplerSpec
from llmtamp.llm.types import ChatModel, Reply
from llmtamp.llm_planners import task_text
from llmtamp.llm_planners.grounding import Grounder
from llmtamp.llm_planners.parsing import MissingSection, parse_keyed_tuples
from llmtamp.llm_planners.pddl_planner import (
    LlmTaskPlanner,
    PlanCheck,
    check_plan_answer,
    give_up_text,
)
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.llm_planners.templates import render
from llmtamp.pddl.model import Domain, Increase, Problem
from llmtamp.pddl.walk import effect_nodes
from llmtamp.records import SAMPLING_FAILURES
from llmtamp.settings.protocol import ProtocolSettings
from llmtamp.streams.adapters import StreamFn, from_callable, from_list_gen_fn

if TYPE_CHECKING:
    from llmtamp.llm_planners.components import LlmProblem

log = logging.getLogger(__name__)

VALUES_HEADER = "--Values--:"
POSES_HEADER = "--Poses--:"
CONFIGURATIONS_HEADER = "--Configurations--:"
OPTIONAL_FIELDS = ("theta",)  # a trailing field the spec may derive itself (rovers face their target)
PLACEMENT_STREAMS = ("sample-pose",)  # streams whose values the reference format lists under --Poses--:


class ProposalQueue:
    """Checked LLM values waiting for their stream instance: (stream, input names) -> output tuples."""

    def __init__(self) -> None:
        self._items: dict[tuple[str, tuple[str, ...]], deque] = {}

    def put(self, stream: str, inputs: tuple[str, ...], outputs: tuple) -> None:
        self._items.setdefault((stream, inputs), deque()).appendleft(outputs)

    def pop(self, stream: str, inputs: tuple[str, ...]) -> tuple | None:
        queue = self._items.get((stream, inputs))
        return queue.popleft() if queue else None

    def __len__(self) -> int:
        return sum(len(q) for q in self._items.values())

    def clear(self) -> None:
        self._items.clear()


def proposal_streams(domain: DomainInstance | LlmProblem, queue: ProposalQueue, planner: IntegratedPlanner) -> dict[str, StreamFn]:
    """Stream overrides for the sampler streams: queued proposals first, then (llm_then_engineered only) the
    engineered sampler."""
    fallback_allowed = planner.protocol.integrated_values == "llm_then_engineered"
    out: dict[str, StreamFn] = {}
    engineered_map = {k.lower(): v for k, v in domain.problem.stream_map.items()}
    for stream in domain.llm_samplers:
        engineered = engineered_map[stream]
        if not isinstance(engineered, StreamFn):  # a user's plain callable, read as solve reads it
            engineered = from_callable(engineered)

        def gen(*values: object, _stream: str = stream, _engineered: StreamFn = engineered) -> Iterator[list[tuple]]:
            names = planner.names(values)
            fallback = None
            while True:
                item = queue.pop(_stream, names)
                # an instance an accepted answer left without a value is the engineered sampler's under
                # unlisted_values = engineered, whatever integrated_values says
                unlisted = (_stream, names) in planner.unlisted
                if not (fallback_allowed or unlisted):
                    planner.keep_optimistic(_stream, names)
                if item is not None:
                    planner.counters.llm_count("integrated_values_used")
                    yield [item]
                    continue
                if not (fallback_allowed or unlisted):
                    yield []  # only the LLM gives these values: wait for its next proposal
                    continue
                if fallback is None:
                    fallback = _engineered.make(*values)
                try:
                    batch = next(fallback)
                except StopIteration:
                    yield []  # engineered sampler exhausted: only new proposals can still come
                    continue
                if batch:
                    planner.counters.llm_count("integrated_values_engineered", len(batch))
                yield batch

        out[stream] = from_list_gen_fn(gen)
    return out


def cost_text(domain: Domain) -> str:
    """One line per action: what it adds to the total cost."""
    lines = []
    for a in domain.actions:
        terms = [str(e.value) for e in effect_nodes(a.effect) if isinstance(e, Increase)]
        params = " ".join(p.name for p in a.params)
        lines.append(f"({a.name} {params}): {' + '.join(terms) if terms else '0'}")
    lines.append("Functions of continuous values are computed from the geometry (e.g. a distance between two configurations is the straight-line distance between their positions).")
    return "\n".join(lines)


class IntegratedPlanner(LlmTaskPlanner):
    """TaskPlanner (role `integrated`) that also proposes the sampler streams' values; see the module docstring."""

    role = "integrated"

    def __init__(
        self,
        model: ChatModel,
        counters: FailureCounters,
        domain: DomainInstance | LlmProblem,
        *,
        mode: str = "direct",
        seed: int | None = None,
        max_rounds: int = 4,
        protocol: ProtocolSettings | None = None,
        base: str = "adaptive",
        grounder: Grounder | None = None,
        max_output_tokens: int | None = None,
    ):
        super().__init__(model, counters, mode=mode, seed=seed, max_rounds=max_rounds, protocol=protocol, base=base, grounder=grounder,
                         max_output_tokens=max_output_tokens)
        self.instance = domain
        self.specs: dict[str, LlmSamplerSpec] = dict(domain.llm_samplers)
        self.queue = ProposalQueue()
        self._pending: list[tuple[StreamInstance, tuple]] = []  # accepted values: (their instance, outputs)
        self._pending_unlisted: set[tuple[str, tuple[str, ...]]] = set()
        self.unlisted: set[tuple[str, tuple[str, ...]]] = set()  # (stream, inputs) the engineered sampler binds
        self._shared_index: dict[str, list[StreamResult]] | None = None  # shared '#' object -> its live offers

    def stream_overrides(self) -> dict[str, StreamFn]:
        return proposal_streams(self.instance, self.queue, self)

    def keep_optimistic(self, stream: str, inputs: tuple[str, ...]) -> None:
        """Under llm_only, a called sampler instance keeps its '#' value in the task, so later planning calls can
        still ask the LLM for a new value (the reference substituted the LLM's values into the task and left the
        stream's optimistic objects there); ADAPTIVE would otherwise retire it at its first call."""
        if self.state is None:
            return
        for r in self.state.facts.opt_origin.values():
            if r.instance.stream.name == stream and r.instance.inputs == inputs:
                r.instance.disabled = False

    def names(self, values: tuple) -> tuple[str, ...]:
        if self.state is None:
            return tuple(str(v).lower() for v in values)
        return tuple(self.state.table.name(v) for v in values)

    # --- prompts -------------------------------------------------------------------------------------------
    def _offered(self, name: str) -> list[StreamResult]:
        """The sampler results a '#' value of the task stands for: the one that made it, or for a shared object
        (engine.optimistic_objects = pddlstream) every live instance offering it — the reference asked a value
        per shared object and instance inputs, `(#o2 v8 v16): (...)` (its chat_3_integrated.txt)."""
        if self.state is None or not name.startswith("#"):
            return []
        if not self.state.table.is_shared(name):
            r = self.state.facts.opt_origin.get(name)
            return [r] if r is not None and r.instance.stream.name in self.specs else []
        if self._shared_index is None:
            index: dict[str, list[StreamResult]] = {}
            for r in self.state.facts.opt_results:
                if r.instance.stream.name in self.specs and offers(r):
                    for o in dict.fromkeys(r.outputs):
                        index.setdefault(o, []).append(r)
            self._shared_index = index
        return self._shared_index.get(name, [])

    def _origin(self, names: tuple[str, ...]) -> StreamResult | None:
        """The result a value line names: `#obj` alone for an object of its own, `#obj INPUTS...` for a shared one."""
        offered = self._offered(names[0])
        if len(offered) == 1 and not self._is_shared(names[0]):
            return offered[0]
        return next((r for r in offered if r.instance.inputs == names[1:]), None)

    def _is_shared(self, name: str) -> bool:
        """A '#' object shared by the instances of a stream (engine.optimistic_objects = pddlstream)."""
        return self.state is not None and self.state.table.is_shared(name)

    def _values(self, inputs: tuple[str, ...]) -> tuple:
        if self.state is None:  # only asked for the inputs of an _origin result, which needs the state
            raise RuntimeError("the integrated planner has no run state attached")
        return tuple(self.state.table.value(n) for n in inputs)

    def system_prompt(self, domain: Domain) -> str:
        reference = self.protocol.answer_format == "reference"
        kinds, formats = [], []
        for stream, spec in self.specs.items():
            if reference and stream in PLACEMENT_STREAMS:
                kinds.append(f"  * outputs of {stream}: give (x y z theta) under {POSES_HEADER}")
            elif reference:
                kinds.append(f"  * outputs of {stream}: give (x y) under {CONFIGURATIONS_HEADER}; the heading faces the target")
            else:
                kinds.append(f"  * outputs of {stream}: give ({' '.join(spec.answer_fields)})")
        if reference:
            if any(s in PLACEMENT_STREAMS for s in self.specs):
                formats.append(render("integrated_format_poses").strip())
            if any(s not in PLACEMENT_STREAMS for s in self.specs):
                formats.append(render("integrated_format_configurations").strip())
        else:
            formats.append(render("integrated_format_values").strip())
        give_up = give_up_text(self.protocol) if self.protocol.never_give_up else render("give_up_integrated").strip()
        fields = task_text.domain_fields(domain, notes=self.protocol.prompt_hints)
        return render("integrated_system", costs=cost_text(domain), value_kinds="\n".join(kinds),
                      format="\n".join(formats), give_up=give_up, **fields)

    def _real_values_text(self, problem: Problem) -> str:
        lines: list[str] = []
        for p in problem.objects:
            if p.name.startswith("#") or self.state is None:
                continue
            value = self.state.table.value(p.name)
            if isinstance(value, str):
                if value.lower() != p.name:  # the object table renamed a scene name that looks like its own
                    lines.append(f"{p.name}: the scene's {value}")
                continue
            lines.append(f"{p.name}: {self.instance.describe_value(value)}")
        return "\n".join(lines) or "(none)"

    def asked_fields(self, stream: str) -> tuple[str, ...]:
        """The numbers a value of `stream` is asked as: the reference format's (x y z theta) / (x y), or ours."""
        if self.protocol.answer_format == "reference":
            return ("x", "y", "z", "theta") if stream in PLACEMENT_STREAMS else ("x", "y")
        return self.specs[stream].answer_fields

    def _open_values_text(self, problem: Problem) -> str:
        """The open '#' values with the numbers each needs, then what a value means: our description of one
        request per stream, or (protocol.prompt_hints = false) the facts the reference's samplers were given
        (surface and object AABBs; obstacle AABBs and the range), once per stream inputs."""
        lines, examples = [], {}
        hints = self.protocol.prompt_hints
        self._shared_index = None  # the task changed since the last prompt
        offered = [(p.name, r) for p in problem.objects for r in self._offered(p.name) if p.name == r.outputs[0]]
        for name, r in offered:
            stream = r.instance.stream.name
            spec = self.specs[stream]
            lines.append(f"{name} = {stream}({' '.join(r.instance.inputs)}): ({' '.join(self.asked_fields(stream))})")
            key = stream if hints else (stream, r.instance.inputs)
            describe = spec.describe_request if hints or spec.reference_request is None else spec.reference_request
            if key not in examples:
                try:
                    examples[key] = (stream, r.instance.inputs, describe(self._values(r.instance.inputs)))
                except Exception as exc:  # noqa: BLE001 - a domain's description must not stop planning
                    log.warning("describe_request of %s failed: %s", stream, exc)
        if not lines:
            return "(none)"
        for stream, inputs, text in examples.values():
            if hints:
                lines.append(f"What a value of {stream} means, e.g.: {text}")
            else:
                lines.append(f"Facts for {stream}({' '.join(inputs)}): {text}")
        return "\n".join(lines)

    def _geometry_text(self) -> str:
        """The scene for the prompt: our geometry text (with its hints), or under protocol.prompt_hints = false
        only the fixed facts the reference's samplers had (obstacle AABBs; nothing more for placements)."""
        if self.protocol.prompt_hints:
            return self.instance.geometry_text()
        scenes = dict.fromkeys(spec.reference_scene for spec in self.specs.values() if spec.reference_scene)
        return "\n".join(scenes) or "(see the facts given with the open values)"

    def initial_prompt(self, domain: Domain, problem: Problem, ground: list[str]) -> str:
        return render(
            "integrated_problem",
            **self.shown_fields(
                previous=self.previous_failures("integrated_previous_failure"), geometry=self._geometry_text(),
                values=self._real_values_text(problem), open_values=self._open_values_text(problem),
                **task_text.problem_fields(problem, ground, self.protocol.task_rendering)),
        )

    # --- checking ----------------------------------------------------------------------------------------------
    def check(self, reply: Reply, ground: list[str], domain: Domain, problem: Problem) -> PlanCheck:
        verdict = check_plan_answer(reply.text, set(ground), domain, problem, self.relist(ground))
        if verdict.kind != "ok":
            return verdict
        needed: dict[tuple, StreamResult] = {}  # (outputs, inputs) -> the result whose value the plan needs
        for _, args in verdict.plan or []:  # an "ok" verdict always carries its plan
            for a in args:
                offered = self._offered(a)
                if self._is_shared(a):  # the instances the action stands for (optimistic.named_by)
                    offered = [offered[i] for i in named_by(args, [r.instance.inputs for r in offered])]
                for r in offered:
                    needed[(r.outputs, r.instance.inputs)] = r
        failures: list[tuple[str, str]] = []  # (reason, message)
        accepted: dict[tuple, tuple] = {}
        answered: set[tuple] = set()  # value lines given (accepted or not) per stream result
        items, format_errors, has_section = read_values(reply.text)
        engineered = self.protocol.unlisted_values == "engineered"
        if engineered and len(items) + len(format_errors) <= 1:
            # the reference's reader skips a values section of one line (and has none to read without one):
            # every '#' value of the plan is left to the engineered sampler
            if needed:
                self.counters.sampling_failure("no_samples")  # its num_no_samples_returned
            items, format_errors, has_section = [], [], False
        if not has_section and needed and not engineered:
            used = ", ".join(r.outputs[0] for r in needed.values())
            failures.append(("no_samples", f"the answer has no {self.values_header()} section, but the plan uses {used}"))
        failures += [("format", e) for e in format_errors]
        for names, nums in items:
            self._check_value(names, nums, accepted, answered, failures, needed)
        if has_section and not engineered:
            for key, r in needed.items():
                if key not in answered:
                    failures.append(("no_samples", f"no acceptable value for {key[0][0]} = {r.instance.stream.name}({' '.join(r.instance.inputs)})"))
        if failures:
            for reason, _ in failures:
                self.counters.sampling_failure(reason)
            self.counters.llm_count("integrated_values_rejected", len(failures))
            text = "\n".join(f"- {m}" for _, m in failures)
            return PlanCheck("values", verdict.plan, feedback=render("integrated_feedback_values", failures=text))
        # the plan's accepted values wait for their instances; of a shared object, every instance's (which of them
        # the plan uses only the engine's refinement tells)
        self._pending = [(r.instance, outputs) for key, (r, outputs) in accepted.items()
                         if key in needed or self._is_shared(key[0][0])]
        self._pending_unlisted = {(r.instance.stream.name, r.instance.inputs) for key, r in needed.items()
                                  if key not in accepted}  # empty unless unlisted_values = engineered
        return verdict

    def values_header(self) -> str:
        if self.protocol.answer_format == "llmtamp":
            return VALUES_HEADER
        return " / ".join(h for h, streams in ((POSES_HEADER, True), (CONFIGURATIONS_HEADER, False))
                          if any((s in PLACEMENT_STREAMS) == streams for s in self.specs))

    def _check_value(
        self, names: tuple[str, ...], nums: tuple[float, ...], accepted: dict, answered: set, failures: list,
        needed: dict,
    ) -> None:
        """Check one value line; a failing value of a shared object's instance the plan does not stand for is
        dropped without holding it against the plan (a value for each instance of '#o2' may be given)."""
        marked = names[-1] in (POSES_HEADER, CONFIGURATIONS_HEADER)
        label = f"({' '.join(names[:-1] if marked else names)}): ({' '.join(f'{x:g}' for x in nums)})"
        names, nums = _reference_layout(names, nums)
        offered = self._offered(names[0])
        if not offered:
            failures.append(("not_optimistic", f"{label}: {names[0]} is not a '#' value that needs a value from you"))
            return
        r = self._origin(names)
        if r is None and self._is_shared(names[0]):
            owners = "; ".join(f"{o.instance.stream.name}({' '.join(o.instance.inputs)})" for o in offered)
            failures.append(("not_optimistic", f"{label}: {names[0]} stands for several values; give the inputs of one of {owners}"))
            return
        r = r or offered[0]
        if len(names) > 1 and names[1:] != r.instance.inputs:
            failures.append(("not_optimistic", f"{label}: {names[0]} belongs to {r.instance.stream.name}({' '.join(r.instance.inputs)})"))
            return
        key = (r.outputs, r.instance.inputs)
        if key in answered:
            return  # a repeated value for the same object: the first one counts
        answered.add(key)
        spec = self.specs[r.instance.stream.name]
        fields = spec.answer_fields
        if len(nums) == len(fields) - 1 and fields[-1] in OPTIONAL_FIELDS:
            fields = fields[:-1]
        if len(nums) != len(fields):
            failures.append(("format", f"{label}: expected {len(spec.answer_fields)} numbers ({' '.join(spec.answer_fields)})"))
            return
        inputs = self._values(r.instance.inputs)
        try:
            outputs = spec.make_value(inputs, dict(zip(fields, nums)))
            verdict = spec.check(inputs, outputs)
        except Exception as exc:  # noqa: BLE001 - a domain hook failing on odd numbers is a format failure
            failures.append(("format", f"{label}: cannot be used ({type(exc).__name__}: {exc})"))
            return
        if verdict.ok:
            accepted[key] = (r, outputs)
            return
        if self._is_shared(names[0]) and key not in needed:
            return
        reason = verdict.reason if verdict.reason in SAMPLING_FAILURES else "format"
        failures.append((reason, f"{label}: {verdict.reason.replace('_', ' ')}: {verdict.message}"))

    def accepted(self, check: PlanCheck) -> None:
        if self.protocol.integrated_substitution == "task":
            self.queue.clear()  # the reference's plans bind their own answer's values, never an earlier answer's
            self._substitute()
        for inst, outputs in self._pending:
            self.queue.put(inst.stream.name, inst.inputs, outputs)
        self.unlisted |= self._pending_unlisted
        self._pending = []
        self._pending_unlisted = set()

    def _substitute(self) -> None:
        """Make the accepted values objects of the task now (protocol.integrated_substitution = task): their
        sampler's certified facts hold from here on, as initial facts (complexity 0, no achiever), whether or not
        the refinement reaches them, as the reference's `replace_optimistic_objects` and the Pose/Supported
        evaluations it added to the store (plan_streams.py:1880-1935, refinement.py:222-224)."""
        if self.state is None:
            return
        for inst, outputs in self._pending:
            value = StreamResult(inst, tuple(self.state.table.name(v) for v in outputs), False)
            for fact in value.certified():
                self.state.facts.add_real_fact(fact, 0, None)


def read_values(text: str) -> tuple[list[tuple[tuple[str, ...], tuple[float, ...]]], list[str], bool]:
    """(items, format errors, any section present) from the `--Values--:`, `--Poses--:` and
    `--Configurations--:` sections of an answer (either format is read; see the module docstring)."""
    items: list = []
    errors: list[str] = []
    present = False
    for header in (VALUES_HEADER, POSES_HEADER, CONFIGURATIONS_HEADER):
        try:
            got, bad = parse_keyed_tuples(text, header)
        except MissingSection:
            continue
        present = True
        items += [(names, nums, header) for names, nums in got]
        errors += bad
    return [(names + ((header,) if header != VALUES_HEADER else ()), nums) for names, nums, header in items], errors, present


def _reference_layout(names: tuple[str, ...], nums: tuple[float, ...]) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """Names and numbers of a reference-format line in our layout: (#OBJ INPUTS...) and the spec's fields.

    `--Poses--:` (x y z theta) drops z; `--Configurations--:` (#conf rover #ray target) becomes
    (#conf rover target), and a third number is dropped: the ray follows from the configuration and the target
    (the stream computes it), so a ray name other than the instance's own is not held against the value."""
    if names[-1] == POSES_HEADER:
        names = names[:-1]
        return names, ((nums[0], nums[1], nums[3]) if len(nums) == 4 else nums)
    if names[-1] == CONFIGURATIONS_HEADER:
        names = names[:-1]
        if len(names) == 4 and names[2].startswith("#"):
            names = (names[0], names[1], names[3])
        return names, (nums[:2] if len(nums) == 3 else nums)
    return names, nums
