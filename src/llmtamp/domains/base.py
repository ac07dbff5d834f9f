"""What every benchmark domain instance offers to the solver, the harness, the LLM planners and the pictures."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from llmtamp.algorithms.api import PDDLStreamProblem
from llmtamp.streams.info import StreamInfo


@dataclass
class SimResult:
    """Ground-truth replay of a plan: valid, or the first violated constraint."""

    valid: bool
    step: int | None = None  # index of the first failing action
    reason: str = ""  # e.g. "collision", "not_reachable", "goal"
    message: str = ""  # human readable; fed back to LLMs


@dataclass
class SamplerCheck:
    """Outcome of the local checks on one candidate value (engineered or LLM-proposed)."""

    ok: bool
    reason: str = ""  # one of records.SAMPLING_FAILURES when not ok
    message: str = ""


@dataclass
class LlmSamplerSpec:
    """A stream the POSES component may replace: how to describe it and check a candidate locally.

    `make_value(inputs, answer)` turns parsed numbers into the stream's output tuple; `check(inputs, outputs)`
    applies the same local constraints as the engineered sampler. `task` names the sampler prompt the values
    need (llm_planners/prompts/sampler_<task>.txt: "placement", "sight"; "" for a generic stream prompt).
    """

    stream: str
    describe_request: Callable[[tuple], str]
    answer_fields: tuple[str, ...]  # e.g. ("x", "y", "yaw")
    make_value: Callable[[tuple, dict[str, float]], tuple]
    check: Callable[[tuple, tuple], SamplerCheck]
    task: str = ""
    # The reference's information only (protocol.prompt_hints = false): the request as the reference's sampler
    # worded its facts (surfaces and the body's extents; base limits, target point and range), and the scene
    # part of its system prompt (the fixed obstacles' AABBs on Rovers, nothing for placements).
    reference_request: Callable[[tuple], str] | None = None
    reference_scene: str = ""
    # The reference's request and scene text with its bugs (protocol.sight_facts = reference): Rovers' literal
    # `{target_point}` placeholder and its unnamed obstacle boxes. None: the domain's sampler had none.
    verbatim_request: Callable[[tuple], str] | None = None
    verbatim_scene: str = ""
    request_size: str = "placements_per_request"  # the ProtocolSettings field: candidates asked per request
    # True for inputs that provably have no value (the engineered sampler exhausts them at once): the LLM
    # sampler's generator then ends without a request. None: every instance is asked.
    exhausted: Callable[[tuple], bool] | None = None


@dataclass
class DomainInstance:
    """One generated problem: `(family, k, seed)` fixes the layout and every sampler."""

    name: str
    family: str
    k: int
    seed: int
    problem: PDDLStreamProblem
    stream_info: dict[str, StreamInfo]
    scene: Any
    simulate: Callable[[list[tuple[str, tuple]]], SimResult]
    render: Callable[..., Path]  # render(path, plan=None) -> PNG path
    render_gif: Callable[..., Path]  # render_gif(path, plan) -> GIF path
    geometry_text: Callable[[], str]  # fixed scene geometry for LLM prompts
    llm_samplers: dict[str, LlmSamplerSpec] = field(default_factory=dict)
    describe_value: Callable[[Any], str] = repr  # compact text for a continuous value (poses, grasps, confs, trajs)
    streams: Any = None  # the object whose methods are the Python streams (scripted plans, tests, measurements)
