"""LLM components that replace parts of the TAMP system (PDDL planner, samplers, integrated, MODEL design).

Entry point for runs: `factory.build(planner_id, domain_instance, run_spec, artifacts_dir, deadline) -> LlmContext`
(see context.py for what it holds).
"""

from llmtamp.llm_planners.context import FailureCounters, LlmContext

__all__ = ["FailureCounters", "LlmContext"]
