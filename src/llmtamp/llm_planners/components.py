"""LLM components on a user's own PDDLStream problem: `llm_components(component, model, problem)`.

The benchmark domains are wired from a planner name (factory.py, with a DomainInstance); a problem of one's
own has none, so `LlmProblem` states what the components need to know of it: the streams an LLM may sample
(one `LlmSamplerSpec` each: how a request is worded, the numbers an answer gives, how they become the stream's
output, and the local checks a value must pass, as the engineered sampler's), the scene text the prompts show,
and how a continuous value is described to the model (INTEGRATED lists the task's values with it).

Components (the planner name's last part): `pddl` (an LLM in place of Fast Downward), `poses` (LLM samplers for
the streams of `LlmProblem.llm_samplers`), `pddl+poses` (both, separate chats) and `integrated` (one LLM gives
the plan and the values of those streams). MODEL design needs a domain's own pick-and-place abstraction and is
run only on the benchmark domains. The model is any ChatModel or spec (`sim:ideal`, `local:smollm2-135m`,
`openai:gpt-4o-mini`, `gemini:gemini-2.5-flash`, `scripted:answers.json`); settings are a profile's
(`make_settings`), `llmtamp` by default, whose protocol, repair rounds and answer bounds the components use.

    parts = llm_components("pddl+poses", "sim:ideal", LlmProblem(problem, {"sample-pose": spec}, geometry))
    with parts:
        solution = solve(problem, max_time=60, **parts.solve_options())
    print(parts.counters, parts.model.ledger)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.domains.base import LlmSamplerSpec, SamplerCheck
from llmtamp.errors import ConfigError, did_you_mean
from llmtamp.llm.types import ChatModel
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.planners.base import TaskPlanner
from llmtamp.settings import RunSettings, make_settings
from llmtamp.streams.adapters import StreamFn

COMPONENTS = ("pddl", "poses", "pddl+poses", "integrated")


@dataclass
class LlmProblem:
    """A PDDLStream problem as the LLM components see it (the attributes they read of a DomainInstance)."""

    problem: PDDLStreamProblem
    llm_samplers: dict[str, LlmSamplerSpec] = field(default_factory=dict)  # stream name -> how an LLM samples it
    geometry: str = ""  # the fixed scene, as text for the prompts
    describe_value: Callable[[Any], str] = repr  # compact text for one continuous value

    def geometry_text(self) -> str:
        return self.geometry


@dataclass
class LlmComponents:
    """What `llm_components` built: pass `solve_options()` to `solve`; read `counters` (failures by kind) and
    `model.ledger` (calls, tokens per role) afterwards; `close()` (or `with`) ends the chats and closes a model
    opened from a spec."""

    component: str
    model: ChatModel
    counters: FailureCounters
    planner: TaskPlanner | None = None
    stream_overrides: dict[str, StreamFn] = field(default_factory=dict)
    owns_model: bool = False

    def solve_options(self) -> dict[str, Any]:
        """`planner=` and `stream_overrides=` for `llmtamp.solve`."""
        return {"planner": self.planner, "stream_overrides": dict(self.stream_overrides)}

    def close(self) -> None:
        if self.planner is not None:
            self.planner.close()
        if self.owns_model:
            self.model.close()

    def __enter__(self) -> "LlmComponents":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        planner = type(self.planner).__name__ if self.planner is not None else "Fast Downward"
        return (f"LlmComponents({self.component!r}, model={self.model.spec!r}, planner={planner}, "
                f"samplers={sorted(self.stream_overrides)}, {self.counters!r})")


def llm_components(
    component: str,
    model: ChatModel | str,
    problem: LlmProblem,
    *,
    mode: str = "direct",
    seed: int | None = 0,
    base: str = "adaptive",
    settings: RunSettings | None = None,
    counters: FailureCounters | None = None,
    deadline: float | None = None,
) -> LlmComponents:
    """The LLM components `component` names (COMPONENTS) for `problem`, talking to `model` (a ChatModel, or a spec
    opened here and closed by `close()`). `mode`: direct or thinking. `base`: the algorithm `solve` runs (which
    refinement failures the planner hears depends on it: `protocol.refinement_feedback`). `deadline`: a
    timebase.monotonic() instant after which samplers stop asking (the solve's `max_time` ends everything else).
    A stream of `llm_samplers` the problem's stream file does not declare, or a `poses`/`integrated` component
    without samplers, is a ConfigError naming it."""
    if component not in COMPONENTS:
        raise ConfigError(f"unknown LLM component {component!r}: one of {', '.join(COMPONENTS)}"
                          + did_you_mean(component, COMPONENTS))
    if mode not in ("direct", "thinking"):
        raise ConfigError(f"mode must be direct or thinking, not {mode!r}")
    _check_samplers(component, problem)
    settings = settings or make_settings("llmtamp")
    counters = counters if counters is not None else FailureCounters()
    owns = isinstance(model, str)
    if isinstance(model, str):
        from llmtamp.model_specs import open_model

        model = open_model(model, protocol=settings.llm.token_protocol)
    llm = settings.llm
    tokens = llm.output_tokens_for(model.provider)
    out = LlmComponents(component, model, counters, owns_model=owns)
    if component in ("pddl", "pddl+poses"):
        from llmtamp.llm_planners.pddl_planner import LlmTaskPlanner

        out.planner = LlmTaskPlanner(model, counters, mode=mode, seed=seed, max_rounds=llm.max_rounds,
                                     protocol=settings.protocol, base=base, max_output_tokens=tokens)
    if component in ("poses", "pddl+poses"):
        from llmtamp.llm_planners.sampler import LlmSampler

        out.stream_overrides = {
            name: LlmSampler(spec, problem, model, counters, mode, seed or 0, deadline, settings.protocol,
                             tokens).stream_fn()
            for name, spec in problem.llm_samplers.items()
        }
    if component == "integrated":
        from llmtamp.llm_planners.integrated import IntegratedPlanner

        planner = IntegratedPlanner(model, counters, problem, mode=mode, seed=seed, max_rounds=llm.max_rounds,
                                    protocol=settings.protocol, base=base, max_output_tokens=tokens)
        out.planner, out.stream_overrides = planner, planner.stream_overrides()
    return out


def _check_samplers(component: str, problem: LlmProblem) -> None:
    from llmtamp.streams.parser import parse_stream_files

    if component in ("poses", "pddl+poses", "integrated") and not problem.llm_samplers:
        raise ConfigError(f"component {component!r} needs LlmProblem.llm_samplers: the streams an LLM samples")
    declared = [s.name for s in parse_stream_files(problem.problem.stream_pddl).streams]
    for name, spec in problem.llm_samplers.items():
        if name.lower() not in declared:
            raise ConfigError(f"llm_samplers: no stream {name!r} in the stream file" + did_you_mean(name, declared))
        if spec.stream.lower() != name.lower():
            raise ConfigError(f"llm_samplers[{name!r}] is the spec of stream {spec.stream!r}")


__all__ = ["COMPONENTS", "LlmComponents", "LlmProblem", "LlmSamplerSpec", "SamplerCheck", "llm_components"]
