"""LLM components that replace parts of the TAMP system (PDDL planner, samplers, integrated, MODEL design).

Entry point for runs: `factory.open_context(spec, artifacts, deadline) -> LlmContext`, then
`factory.wire(ctx, planner_id, domain_instance, spec, deadline)` (see context.py for what it holds).
"""

from llmtamp.llm_planners.context import FailureCounters, LlmContext

__all__ = ["FailureCounters", "LlmContext"]
