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
    # after the timed sampling, every binding within the complexity limit is processed until it passes it, and no
    # idle sampling (skeleton.py:445 process_complexity, :382-397)
    "engine.complexity_pass": True,
    # an exhausted optimistic space ends the run once the queue draws no new value (skeleton.py process ->
    # process_until_new returning INFEASIBLE, focused.py's break)
    "engine.give_up": "nothing_new",
    "engine.results_per_visit": 0,  # a visit binds every result drawn since the last (skeleton.py update_bindings)
    "engine.reenable_disabled": False,  # BILEVEL gives up once its retired instances leave nothing to plan with
    "engine.unit_efforts": True,  # solve(..., unit_efforts=True, effort_weight=1): tamp/run.py, turtlebot_rovers/run.py
    "engine.effort_weight": 1.0,
    # StreamInfo's default opt_gen_fn PartialInputs(unique=False): one shared '#o<k>' per stream output, refined
    # per plan (language/stream.py: PartialInputs, StreamInstance.next_optimistic; algorithms/refinement.py)
    "engine.optimistic_objects": "pddlstream",
    # the LLM solver returns FAILED (plan_streams.py:1837), INFEASIBLE once instantiation is exhausted (refinement.py:223)
    "protocol.llm_failure": "exhausted",
    "protocol.never_give_up": True,
    "protocol.prompt_hints": False,
    "protocol.relist_actions": True,
    "protocol.object_names": "opaque",  # PDDLStream's v<k> names (the reference's prompts)
    "protocol.task_rendering": "atoms",  # Atom pred(v8, v9) facts, a Conjunction goal (get_llm_prompts_from_pddl)
    "protocol.answer_format": "reference",
    "protocol.integrated_values": "llm_only",
    "protocol.unlisted_values": "engineered",  # a '#' pose the answer leaves out stays optimistic (plan_streams.py)
    "protocol.refinement_feedback": "bilevel",
    "protocol.repeat_refinement_failure": True,  # error_str_backtracking stays until replaced (focused.py)
    "protocol.culprit_hint": False,
    "protocol.sampler_successes": "consumed",  # the running list of placements used (chat_0_sampling.txt)
    "protocol.sampler_drafts": "all",  # every Placements: block of an answer is read
    "protocol.sight_facts": "reference",  # '{target_point}' unfilled, obstacles by index (turtlebot_rovers/streams.py)
    "protocol.sight_requests": 1,  # the rover sampler's generator ended after one batch (turtlebot_rovers/streams.py)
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
