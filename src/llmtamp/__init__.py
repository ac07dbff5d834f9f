"""llmtamp: task and motion planning with PDDLStream, where LLMs can replace planner components.

The names below are the public API (`__all__`); each is imported on first use, so `import llmtamp` stays cheap
and the PDDL layer does not import the engine.

Solving: `PDDLStreamProblem`, `solve`, `Solution`, `PlannerPool` (warm Fast Downward for repeated solves), and the
stream adapters `from_gen_fn`, `from_fn`, `from_test`, `StreamInfo`.

LLM components on one's own problem: `open_model` (any model spec: `sim:`, `local:`, `openai:`, `gemini:`,
`scripted:`), `check_model`, `ScriptedModel` (answers from a list or a function, for tests), `llm_components` with `LlmProblem` and `LlmSamplerSpec`/`SamplerCheck` (an LLM
task planner, LLM samplers for chosen streams, or INTEGRATED), or the parts themselves: `LlmTaskPlanner`,
`LlmSampler`, `IntegratedPlanner`; their counts in `FailureCounters` and `TokenLedger`. A worked example:
`python -m llmtamp.examples.llm_components`.

Benchmark runs, as `llmtamp solve` and sweeps do them: `RunSpec`, `execute`, `RunRecord`, `make_settings`.
"""

from __future__ import annotations

import importlib
from typing import Any

from llmtamp.version import __version__

# public name -> the module that defines it
_EXPORTS = {
    "PDDLStreamProblem": "llmtamp.algorithms.api",
    "solve": "llmtamp.algorithms.api",
    "Solution": "llmtamp.algorithms.api",
    "PlannerPool": "llmtamp.planners.pool",
    "from_gen_fn": "llmtamp.streams.adapters",
    "from_fn": "llmtamp.streams.adapters",
    "from_test": "llmtamp.streams.adapters",
    "StreamInfo": "llmtamp.streams.info",
    "open_model": "llmtamp.model_specs",
    "check_model": "llmtamp.model_specs",
    "ScriptedModel": "llmtamp.llm.scripted",
    "TokenLedger": "llmtamp.llm.accounting",
    "FailureCounters": "llmtamp.llm_planners.context",
    "llm_components": "llmtamp.llm_planners.components",
    "LlmProblem": "llmtamp.llm_planners.components",
    "LlmComponents": "llmtamp.llm_planners.components",
    "LlmSamplerSpec": "llmtamp.domains.base",
    "SamplerCheck": "llmtamp.domains.base",
    "LlmTaskPlanner": "llmtamp.llm_planners.pddl_planner",
    "LlmSampler": "llmtamp.llm_planners.sampler",
    "IntegratedPlanner": "llmtamp.llm_planners.integrated",
    "RunSpec": "llmtamp.records",
    "RunRecord": "llmtamp.records",
    "execute": "llmtamp.runs",
    "make_settings": "llmtamp.settings",
}

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'llmtamp' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # imported once
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
