"""POSES: an LLM evaluates the sampling streams (placements; rover imaging and communication configurations).

`build_samplers(domain, model, counters, mode, seed)` returns one StreamFn per stream in
`domain.llm_samplers`, each backed by one chat (role "sampling") for the whole run. Every engine call of a
stream instance's generator yields one locally valid value; when none is queued it sends one request naming
the inputs (the spec's own description: object or target with its position, the surface; under
`protocol.prompt_hints = false` only the reference's facts: the surfaces and the body's extents, or the base
limits, target point and range), together with the values accepted and rejected since the previous request,
and asks for `protocol.placements_per_request` (imaging_/communication_per_request on Rovers) candidates. Every
candidate passes the engineered sampler's local checks (`LlmSamplerSpec.check`); each failure is counted by
its reason. The successes reported back are the previous answer's candidates that passed (`protocol.
sampler_successes = candidates`) or, as the reference, the running list of every value the engine has taken
from this chat so far, for every input (`consumed`: where earlier objects were actually put). The generator keeps asking while the engine keeps calling, and stops asking once the run's deadline has
passed (under `protocol.sight_requests = N` a Rovers instance ends after N requests: the reference's ended
after one, background/llm_planners.md §9.2; `protocol.sight_facts = reference` sends its request text with the
`{target_point}` placeholder unfilled and the obstacles unnamed); an instance the domain proves has no value (`LlmSamplerSpec.exhausted`: on Rovers a
target out of the rover's reach, the engineered sampler's own test) ends at once, without a request. A provider that failed for good (ProviderError after the retries, TokenLimitError)
ends the run at once: the error goes up through the engine, which passes LLM failures on.

Answer formats (`protocol.answer_format`; an answer in either format is read, whichever was asked for):

- `llmtamp`: free reasoning, then the header line `Candidates:` and one tuple of numbers per line in the order
  of the asked fields: `(x, y, yaw)` for placements, `(x, y)` for rover positions (the heading faces the target);
- `reference`: placements under `Placements:` as `(surface_index, yaw, x, y)`, the index into the request's
  numbered surface list (always 0: one surface per request); rover positions under `Positions:` as `(x y)`.

An answer with several sections under the header (drafts) is read from its last one
(`protocol.sampler_drafts = last`) or from all of them, in order (`all`, the reference).

`none` alone under the header means "no value exists" (counted as sampling failure `refused`). No header
or an empty section is `no_samples`; an unreadable line is `format`.
"""

from __future__ import annotations

import logging
import math
from collections import Counter, deque
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from llmtamp import timebase
from llmtamp.domains.base import DomainInstance, LlmSamplerSpec, SamplerCheck
from llmtamp.errors import ProviderError, TokenLimitError
from llmtamp.llm.types import Chat, ChatModel
from llmtamp.llm_planners.parsing import MissingSection, parse_number_tuples, quote, section_lines
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.llm_planners.templates import render
from llmtamp.records import SAMPLING_FAILURES
from llmtamp.settings.protocol import ProtocolSettings
from llmtamp.streams.adapters import StreamFn, from_gen_fn
from llmtamp.streams.deadline import minding_deadline

if TYPE_CHECKING:
    from llmtamp.llm_planners.components import LlmProblem

log = logging.getLogger(__name__)

HEADER = "Candidates:"
REFERENCE_HEADERS = {"placement": "Placements:", "sight": "Positions:"}
REFERENCE_FIELDS = {"placement": ("surface_index", "yaw", "x", "y"), "sight": ("x", "y")}
MAX_FEEDBACK = 24  # feedback lines per request (the newest are kept)
# Fields the domain's make_value fills itself when absent; the sampler does not ask for them (rovers: the
# heading faces the target, as the reference's sampler did).
SELF_FILLED = ("theta",)
WHAT = {"placement": "block placements", "sight": "rover base positions"}


def request_size(protocol: ProtocolSettings, spec: LlmSamplerSpec) -> int:
    """How many candidates one request asks for: the protocol field the spec names (the reference: 50
    placements, 3 imaging and 25 communication configurations)."""
    return int(getattr(protocol, spec.request_size))


@dataclass(frozen=True)
class Layout:
    """One answer format: its header and the numbers of a line, and how they become the spec's answer fields."""

    header: str
    fields: tuple[str, ...]

    def answer(self, nums: tuple[float, ...]) -> dict[str, float] | str:
        """The spec's answer fields, or a format-error message."""
        values = dict(zip(self.fields, nums))
        index = values.pop("surface_index", None)
        if index is not None and index != 0:
            return f"surface index {index:g} is not a listed surface (the only one is 0)"
        return values


def _fmt(values: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


def _label(inputs: tuple) -> str:
    return ", ".join(str(v) for v in inputs)


@dataclass
class Verdict:
    """What one answer gave: the locally valid outputs and the feedback lines for the next request."""

    outputs: list[tuple] = field(default_factory=list)
    shown: list[str] = field(default_factory=list)  # each output as the model wrote it, with its input
    feedback: list[str] = field(default_factory=list)
    refused: bool = False


class LlmSampler:
    """One stream kind's chat: requests, answer checking, failure counting and feedback."""

    def __init__(
        self,
        spec: LlmSamplerSpec,
        domain: DomainInstance | LlmProblem,  # what the prompts show of the scene (geometry_text)
        model: ChatModel,
        counters: FailureCounters,
        mode: str,
        seed: int,
        deadline: float | None = None,
        protocol: ProtocolSettings | None = None,
        max_output_tokens: int | None = None,
    ):
        self.max_output_tokens = max_output_tokens
        self.spec = spec
        self.domain = domain
        self.model = model
        self.counters = counters
        self.mode = mode
        self.seed = seed
        self.deadline = deadline
        self.protocol = protocol or ProtocolSettings()
        self.candidates = request_size(self.protocol, spec)
        self.task = spec.task or None
        ours = Layout(HEADER, tuple(f for f in spec.answer_fields if f not in SELF_FILLED) or tuple(spec.answer_fields))
        layouts = [ours]
        if self.task is not None:
            layouts.append(Layout(REFERENCE_HEADERS[self.task], REFERENCE_FIELDS[self.task]))
        if self.protocol.answer_format == "reference":
            layouts.reverse()
        self.layouts = layouts  # the one asked for first; the other is still read
        self.layout = layouts[0]
        self.fields = self.layout.fields
        self.reference_prompts = not self.protocol.prompt_hints and spec.reference_request is not None
        sight = self.task == "sight"
        self.verbatim = sight and self.protocol.sight_facts == "reference" and spec.verbatim_request is not None
        self.max_requests = self.protocol.sight_requests if sight else 0  # per instance; 0: no limit
        self.chat: Chat | None = None  # started on the first request
        self.feedback: list[str] = []
        self.consumed: list[str] = []  # values the engine took so far (sampler_successes = consumed)
        self.report_candidates = self.protocol.sampler_successes == "candidates"
        self.requests = 0
        self.per_input: Counter[str] = Counter()

    # ---- prompts ----------------------------------------------------------------------------------------
    def system_prompt(self) -> str:
        example = _fmt(tuple(0.0 if f == "surface_index" else 0.1 * (i + 1) for i, f in enumerate(self.fields)))
        common = dict(header=self.layout.header, n=len(self.fields), fields=", ".join(self.fields), example=example,
                      count=self.candidates)
        if self.reference_prompts:
            scene = self.spec.verbatim_scene if self.verbatim else self.spec.reference_scene
            return render(f"sampler_system_reference_{self.task}", scene=scene, **common)
        task = self.task  # the domain says which prompt its values need
        return render(
            "sampler_system",
            what=WHAT.get(task or "", f"outputs of the stream {self.spec.stream}"),
            task=render(f"sampler_{task}").strip() if task else f"The values are outputs of the stream {self.spec.stream}.",
            geometry=self.domain.geometry_text(),
            **common,
        )

    def request_text(self, inputs: tuple) -> str:
        key = repr(inputs)
        self.per_input[key] += 1
        self.requests += 1
        earlier = self.per_input[key] - 1
        feedback = self.feedback[-MAX_FEEDBACK:]
        skipped = len(self.feedback) - len(feedback)
        block = ""
        if self.consumed:
            block = "\n".join(["Values the planner has used so far (input: value):",
                               *("- " + line for line in self.consumed)]) + "\n"
        if feedback:
            head = ("Results since the previous request" if self.report_candidates else "Rejected in the previous answer")
            head += (f" (the {skipped} oldest left out)" if skipped else "") + ":"
            block += "\n".join([head, *("- " + line for line in feedback)]) + "\n"
        repeat = (
            f"This input was requested {earlier} time(s) before: the values accepted for it then failed later "
            "in planning, so propose different ones.\n"
            if earlier and not self.reference_prompts  # the reference's system prompt says it once, in general
            else ""
        )
        self.feedback = []
        reference = self.spec.reference_request  # not None whenever reference_prompts is set
        describe = reference if self.reference_prompts and reference is not None else self.spec.describe_request
        if self.verbatim and self.spec.verbatim_request is not None:
            describe = self.spec.verbatim_request
        return render(
            "sampler_request",
            feedback=block,
            number=self.requests,
            request=describe(inputs),
            repeat=repeat,
            count=self.candidates,
            fields=", ".join(self.fields),
            header=self.layout.header,
        ).replace("\n\n\n", "\n\n").lstrip("\n")

    # ---- answers ----------------------------------------------------------------------------------------
    def _fail(self, verdict: Verdict, kind: str, line: str) -> None:
        self.counters.sampling_failure(kind if kind in SAMPLING_FAILURES else "format")
        verdict.feedback.append(line)

    def evaluate(self, inputs: tuple, text: str) -> Verdict:
        """Parse one answer (in the format asked for, else the other one) and check every candidate; counts
        failures and records feedback lines. Never raises for any answer text: every problem is a counted,
        classified failure."""
        verdict = Verdict()
        label = _label(inputs)
        header = self.layout.header
        every = self.protocol.sampler_drafts == "all"
        for layout in self.layouts:
            try:
                lines = section_lines(text, layout.header, every)
                break
            except MissingSection:
                continue
        else:
            self.counters.sampling_failure("no_samples")
            verdict.feedback.append(f"for {label}: your answer had no '{header}' section")
            return verdict
        if len(lines) == 1 and lines[0].strip().strip(".*` ").lower() in ("none", "no candidates", "no values"):
            self.counters.sampling_failure("refused")
            verdict.refused = True
            verdict.feedback.append(f"for {label}: you answered that no value exists; the planner still needs one, try other regions")
            return verdict
        values, errors = parse_number_tuples(text, layout.header, len(layout.fields), every)
        if not values and not errors:
            self.counters.sampling_failure("no_samples")
            verdict.feedback.append(f"for {label}: your '{header}' section was empty")
            return verdict
        for message in errors:
            self._fail(verdict, "format", f"for {label}: {message}")
        for nums in values:
            answer = layout.answer(nums)
            if isinstance(answer, str):
                self._fail(verdict, "format", f"for {label}: {_fmt(nums)} rejected: format: {answer}")
            else:
                self._check(inputs, label, nums, answer, verdict)
        return verdict

    def _check(self, inputs: tuple, label: str, nums: tuple[float, ...], answer: dict[str, float], verdict: Verdict) -> None:
        shown = _fmt(nums)
        if not all(math.isfinite(v) for v in nums):
            self._fail(verdict, "format", f"for {label}: {shown} rejected: format: numbers must be finite")
            return
        try:
            outputs = self.spec.make_value(inputs, answer)
            result = self.spec.check(inputs, outputs)
        except Exception as exc:  # a domain helper choking on odd numbers is a format failure of this value
            log.debug("value %s for %s could not be evaluated: %s", shown, label, exc)
            self._fail(verdict, "format", f"for {label}: {shown} rejected: format: not a usable value")
            return
        if not isinstance(result, SamplerCheck) or not result.ok:
            reason = getattr(result, "reason", "") or "format"
            message = getattr(result, "message", "") or reason.replace("_", " ")
            self._fail(verdict, reason, f"for {label}: {shown} rejected: {reason.replace('_', ' ')}: {quote(message)}")
            return
        verdict.outputs.append(tuple(outputs))
        verdict.shown.append(f"{label}: {shown}")
        if self.report_candidates:
            verdict.feedback.append(f"for {label}: {shown} accepted locally")

    # ---- the dialog -------------------------------------------------------------------------------------
    def out_of_time(self) -> bool:
        return self.deadline is not None and timebase.monotonic() >= self.deadline

    def ask(self, inputs: tuple) -> list[tuple[tuple, str]]:
        """One request for `inputs`; the locally valid outputs of the answer (possibly none), each with its
        text for the consumed-values list."""
        if self.chat is None:
            self.chat = self.model.start_chat(self.system_prompt(), mode=self.mode, seed=self.seed, role="sampling",
                                              max_output_tokens=self.max_output_tokens)
        text = self.request_text(inputs)
        try:
            reply = self.chat.send(text)
        except (ProviderError, TokenLimitError) as exc:
            log.warning("sampler %s: the provider failed, the run ends: %s", self.spec.stream, exc)
            raise
        verdict = self.evaluate(inputs, reply.text)
        self.feedback.extend(verdict.feedback)
        return list(zip(verdict.outputs, verdict.shown))

    def generate(self, *inputs: object) -> Iterator[tuple | None]:
        """The stream generator: one valid value per call, a new request whenever the queue is empty; nothing
        at all (no request) for an instance the spec proves has no value (`LlmSamplerSpec.exhausted`)."""
        if not self.max_requests and self.spec.exhausted is not None and self.spec.exhausted(tuple(inputs)):
            return  # (a bounded sampler asks its requests anyway, as the reference's one batch did)
        queue: deque[tuple[tuple, str]] = deque()
        asked = 0
        while True:
            if not queue and not self.out_of_time():
                if self.max_requests and asked >= self.max_requests:
                    return  # protocol.sight_requests: the instance is exhausted for good (the reference: 1)
                asked += 1
                queue.extend(self.ask(tuple(inputs)))
            if not queue:
                yield None
                continue
            value, shown = queue.popleft()
            if not self.report_candidates:
                self.consumed.append(shown)
            yield value

    def stream_fn(self) -> StreamFn:
        """The stream; it keeps the run's deadline itself (the model's), so the solve's alarm leaves it alone."""
        wrapped = from_gen_fn(self.generate)
        return replace(wrapped, make=minding_deadline(wrapped.make))


def build_samplers(
    domain: DomainInstance,
    model: ChatModel,
    counters: FailureCounters,
    mode: str,
    seed: int,
    *,
    deadline: float | None = None,
    protocol: ProtocolSettings | None = None,
    max_output_tokens: int | None = None,
) -> dict[str, StreamFn]:
    """Stream overrides replacing every stream of `domain.llm_samplers` by an LLM sampler (one chat each).

    `deadline` is a `timebase.monotonic()` instant after which no request is sent. Provider failures
    (ProviderError, TokenLimitError) propagate and end the run, classified by the run function.
    `max_output_tokens` bounds each answer (small local models may otherwise write until the context is full).
    """
    return {
        name: LlmSampler(spec, domain, model, counters, mode, seed, deadline, protocol,
                         max_output_tokens).stream_fn()
        for name, spec in domain.llm_samplers.items()
    }


__all__ = ["HEADER", "REFERENCE_HEADERS", "LlmSampler", "Verdict", "build_samplers", "request_size"]
