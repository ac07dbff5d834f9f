"""Named profiles: dotted setting keys -> values applied before a run's own overrides.

`llmtamp` (the library and CLI default) is our improved protocol, i.e. every default. `paper` reproduces the
paper's protocol (the reference code `jorge-a-mendez/llm-pddlstream` where the paper is silent); each value is
explained, with its source, in docs/PROTOCOL.md.
"""

from __future__ import annotations

from typing import Any

DEFAULT_PROFILE = "llmtamp"

PAPER: dict[str, Any] = {
    "llm.max_rounds": 0,  # repair in the same chat until the deadline (plan_streams.py: while not is_timeout_fn())
    "engine.balance": "wall_clock",  # allocated sample time = ratio * search time - sample time (focused.py)
    "engine.search_sample_ratio": 2.0,  # tamp/run.py, turtlebot_rovers/run.py
    "engine.stream_order": "ratio",  # reorder_stream_plan's ratio rule, ties in plan order (algorithms/reorder.py)
    "engine.reenable_disabled": False,  # BILEVEL gives up once its retired instances leave nothing to plan with
    "engine.unit_efforts": True,  # solve(..., unit_efforts=True, effort_weight=1): tamp/run.py, turtlebot_rovers/run.py
    "engine.effort_weight": 1.0,
    "protocol.llm_failure": "raise_limit",  # the LLM solver returns FAILED, never INFEASIBLE (plan_streams.py)
    "protocol.never_give_up": True,
    "protocol.prompt_hints": False,
    "protocol.relist_actions": True,
    "protocol.answer_format": "reference",
    "protocol.integrated_values": "llm_only",
    "protocol.refinement_feedback": "bilevel",
    "protocol.culprit_hint": False,
    "protocol.placements_per_request": 50,
    "protocol.imaging_per_request": 3,
    "protocol.communication_per_request": 25,
    "protocol.quota_error": "token_limit",
    "protocol.model_invalid": "invalid_abstraction",
    "protocol.model_conditional_effects": False,
    "protocol.model_action_notes": False,
}

PROFILES: dict[str, dict[str, Any]] = {
    "paper": PAPER,
    "llmtamp": {},
}
