"""LLM components that replace parts of the TAMP system (PDDL planner, samplers, integrated, MODEL design).

Entry point for runs: `setup_llm_planner(planner_id, domain_instance, run_spec, artifacts_dir, deadline) -> LlmSetup`
(see setup.py for the contract).
"""

from llmtamp.llm_planners.setup import FailureCounters, LlmSetup


def setup_llm_planner(planner, domain, spec, artifacts, deadline, setup=None):
    from llmtamp.llm_planners.factory import build

    return build(planner, domain, spec, artifacts, deadline, setup)


__all__ = ["FailureCounters", "LlmSetup", "setup_llm_planner"]
