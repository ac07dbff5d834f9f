"""POSES: an LLM evaluates the sampling streams (placements; rover imaging and communication configurations).

`build_samplers(domain, model, counters, mode, seed)` returns one StreamFn per stream in
`domain.llm_samplers`, each backed by one chat (role "sampling") for the whole run. Every engine call of a
stream instance's generator yields one locally valid value; when none is queued it sends one request naming
the inputs (the spec's own description: object or target with its position, the surface), together with the
values accepted and rejected since the previous request, and asks for a handful of candidates. Every
candidate passes the engineered sampler's local checks (`LlmSamplerSpec.check`); each failure is counted by
its reason. The generator never ends by itself (the reference stopped after one batch, see
background/llm_planners.md §9.2): it keeps asking while the engine keeps calling, and stops asking once the
run's deadline has passed. A provider that failed for good (ProviderError after the retries, TokenLimitError)
ends the run at once: the error goes up through the engine, which passes LLM failures on.

Answer format (prompts/sampler_system.txt): free reasoning, then the header line `Candidates:` and one
tuple of numbers per line, in the order of the asked fields; `none` alone under the header means "no
value exists" (counted `no_plan`). No header or an empty section is `no_samples`; an unreadable line is
`format`.
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter, deque
from collections.abc import Iterator
from dataclasses import dataclass, field

from llmtamp.domains.base import DomainInstance, LlmSamplerSpec, SamplerCheck
from llmtamp.errors import ProviderError, TokenLimitError
from llmtamp.llm.types import ChatModel
from llmtamp.llm_planners.parsing import MissingSection, parse_number_tuples, quote, section_lines
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.llm_planners.templates import render
from llmtamp.records import SAMPLING_FAILURES
from llmtamp.streams.adapters import StreamFn, from_gen_fn

log = logging.getLogger(__name__)

HEADER = "Candidates:"
CANDIDATES = 5  # asked per request: enough to survive a few local failures, short enough to answer fast
MAX_FEEDBACK = 24  # feedback lines per request (the newest are kept)
# Fields the domain's make_value fills itself when absent; the sampler does not ask for them (rovers: the
# heading faces the target, as the reference's sampler did).
SELF_FILLED = ("theta",)
WHAT = {"placement": "block placements", "sight": "rover base positions"}


def _fmt(values: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


def _label(inputs: tuple) -> str:
    return ", ".join(str(v) for v in inputs)


@dataclass
class Verdict:
    """What one answer gave: the locally valid outputs and the feedback lines for the next request."""

    outputs: list[tuple] = field(default_factory=list)
    feedback: list[str] = field(default_factory=list)
    refused: bool = False


class LlmSampler:
    """One stream kind's chat: requests, answer checking, failure counting and feedback."""

    def __init__(
        self,
        spec: LlmSamplerSpec,
        domain: DomainInstance,
        model: ChatModel,
        counters: FailureCounters,
        mode: str,
        seed: int,
        deadline: float | None = None,
        candidates: int = CANDIDATES,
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
        self.candidates = candidates
        self.fields = tuple(f for f in spec.answer_fields if f not in SELF_FILLED) or tuple(spec.answer_fields)
        self.chat = None
        self.feedback: list[str] = []
        self.requests = 0
        self.per_input: Counter[str] = Counter()

    # ---- prompts ----------------------------------------------------------------------------------------
    def system_prompt(self) -> str:
        task = self.spec.task  # the domain says which prompt its values need
        example = _fmt(tuple(0.1 * (i + 1) for i in range(len(self.fields))))
        return render(
            "sampler_system",
            what=WHAT.get(task, f"outputs of the stream {self.spec.stream}"),
            task=render(f"sampler_{task}").strip() if task else f"The values are outputs of the stream {self.spec.stream}.",
            geometry=self.domain.geometry_text(),
            header=HEADER,
            n=len(self.fields),
            fields=", ".join(self.fields),
            example=example,
            count=self.candidates,
        )

    def request_text(self, inputs: tuple) -> str:
        key = repr(inputs)
        self.per_input[key] += 1
        self.requests += 1
        earlier = self.per_input[key] - 1
        feedback = self.feedback[-MAX_FEEDBACK:]
        skipped = len(self.feedback) - len(feedback)
        if feedback:
            head = "Results since the previous request" + (f" (the {skipped} oldest left out)" if skipped else "") + ":"
            block = "\n".join([head, *("- " + line for line in feedback)]) + "\n"
        else:
            block = ""
        repeat = (
            f"This input was requested {earlier} time(s) before: the values accepted for it then failed later "
            "in planning, so propose different ones.\n"
            if earlier
            else ""
        )
        self.feedback = []
        return render(
            "sampler_request",
            feedback=block,
            number=self.requests,
            request=self.spec.describe_request(inputs),
            repeat=repeat,
            count=self.candidates,
            fields=", ".join(self.fields),
            header=HEADER,
        ).replace("\n\n\n", "\n\n").lstrip("\n")

    # ---- answers ----------------------------------------------------------------------------------------
    def _fail(self, verdict: Verdict, kind: str, line: str) -> None:
        self.counters.sampling_failure(kind if kind in SAMPLING_FAILURES else "format")
        verdict.feedback.append(line)

    def evaluate(self, inputs: tuple, text: str) -> Verdict:
        """Parse one answer and check every candidate; counts failures and records feedback lines.

        Never raises for any answer text: every problem is a counted, classified failure.
        """
        verdict = Verdict()
        label = _label(inputs)
        try:
            lines = section_lines(text, HEADER)
        except MissingSection:
            self.counters.sampling_failure("no_samples")
            verdict.feedback.append(f"for {label}: your answer had no '{HEADER}' section")
            return verdict
        if len(lines) == 1 and lines[0].strip().strip(".*` ").lower() in ("none", "no candidates", "no values"):
            self.counters.pddl_failure("no_plan")
            verdict.refused = True
            verdict.feedback.append(f"for {label}: you answered that no value exists; the planner still needs one, try other regions")
            return verdict
        values, errors = parse_number_tuples(text, HEADER, len(self.fields))
        if not values and not errors:
            self.counters.sampling_failure("no_samples")
            verdict.feedback.append(f"for {label}: your '{HEADER}' section was empty")
            return verdict
        for message in errors:
            self._fail(verdict, "format", f"for {label}: {message}")
        for nums in values:
            self._check(inputs, label, nums, verdict)
        return verdict

    def _check(self, inputs: tuple, label: str, nums: tuple[float, ...], verdict: Verdict) -> None:
        shown = _fmt(nums)
        if not all(math.isfinite(v) for v in nums):
            self._fail(verdict, "format", f"for {label}: {shown} rejected: format: numbers must be finite")
            return
        try:
            outputs = self.spec.make_value(inputs, dict(zip(self.fields, nums)))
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
        verdict.feedback.append(f"for {label}: {shown} accepted locally")

    # ---- the dialog -------------------------------------------------------------------------------------
    def out_of_time(self) -> bool:
        return self.deadline is not None and time.monotonic() >= self.deadline

    def ask(self, inputs: tuple) -> list[tuple]:
        """One request for `inputs`; the locally valid outputs of the answer (possibly none)."""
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
        return verdict.outputs

    def generate(self, *inputs) -> Iterator[tuple | None]:
        """The stream generator: one valid value per call, a new request whenever the queue is empty."""
        queue: deque[tuple] = deque()
        while True:
            if not queue and not self.out_of_time():
                queue.extend(self.ask(tuple(inputs)))
            yield queue.popleft() if queue else None

    def stream_fn(self) -> StreamFn:
        return from_gen_fn(self.generate)


def build_samplers(
    domain: DomainInstance,
    model: ChatModel,
    counters: FailureCounters,
    mode: str,
    seed: int,
    *,
    deadline: float | None = None,
    candidates: int = CANDIDATES,
    max_output_tokens: int | None = None,
) -> dict[str, StreamFn]:
    """Stream overrides replacing every stream of `domain.llm_samplers` by an LLM sampler (one chat each).

    `deadline` is a `time.monotonic()` instant after which no request is sent. Provider failures
    (ProviderError, TokenLimitError) propagate and end the run, classified by the run function.
    `max_output_tokens` bounds each answer (small local models may otherwise write until the context is full).
    """
    return {
        name: LlmSampler(spec, domain, model, counters, mode, seed, deadline, candidates,
                         max_output_tokens).stream_fn()
        for name, spec in domain.llm_samplers.items()
    }


__all__ = ["HEADER", "LlmSampler", "Verdict", "build_samplers"]
