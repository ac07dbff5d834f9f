"""Protocol settings: every place where our LLM protocol may differ from the paper's, as one typed switch.

Each field is one behaviour of the LLM planners that changes a quantity the paper reports (success rates, the
failure mix, DIRECT vs THINKING, INTEGRATED and Blocked-PDDL behaviour). The defaults are the `llmtamp` profile
(our improved choices); the `paper` profile (profiles.py) sets every switch to the paper's behaviour, or the
reference code's where the paper is silent. Three more switches of the paper protocol live where their concept
does: `llm.max_rounds` (0: repair until the deadline), `engine.balance` and `engine.search_sample_ratio`.
docs/PROTOCOL.md has one row per switch: the paper/reference behaviour and its source, ours, both profile values
and why. Values are converted and validated by the settings package (errors name `protocol.<field>`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from llmtamp.errors import ProviderError, TokenLimitError
from llmtamp.settings.convert import require


class AnswerFormat(StrEnum):
    """Headers and fields the LLM is asked to answer in (both are always read)."""

    REFERENCE = "reference"  # Placements: (surf_idx, theta, x, y) / Positions: (x y) / --Poses--: / --Configurations--:
    LLMTAMP = "llmtamp"  # Candidates: (x, y, yaw) / --Values--: (#obj inputs): (numbers)


class LlmFailure(StrEnum):
    """What a planning call that ends without a valid LLM plan means to the algorithm."""

    RAISE_LIMIT = "raise_limit"  # nothing: the complexity limit rises and the LLM is asked again
    # the reference: the limit rises, but once no stream instance is left to add and nothing is queued the run
    # ends (PDDLStream's iterative_plan_streams turns FAILED into INFEASIBLE when instantiation is exhausted)
    EXHAUSTED = "exhausted"
    INFEASIBLE = "infeasible"  # a proof, as Fast Downward's: the run may give up when nothing else is pending


class IntegratedValues(StrEnum):
    """Who may bind a '#' value INTEGRATED's plan uses."""

    LLM_ONLY = "llm_only"  # only the LLM's checked values (the reference substituted them into the task)
    LLM_THEN_ENGINEERED = "llm_then_engineered"  # the LLM's values first, then the engineered sampler


class IntegratedSubstitution(StrEnum):
    """When an accepted INTEGRATED answer's values become objects of the task, and which plans they bind."""

    # the reference: at acceptance every checked value is substituted into the task, its sampler's certified
    # facts hold from then on (kept when the plan fails to refine), and only this answer's plan binds them
    TASK = "task"
    # ours: checked values wait in a queue and become objects when the engine evaluates their stream instance;
    # one the refinement did not reach binds that instance in a later plan
    QUEUE = "queue"


class UnlistedValues(StrEnum):
    """What an INTEGRATED plan's '#' values that the answer gives no value for mean."""

    ENGINEERED = "engineered"  # they stay optimistic and the engineered sampler binds them (the reference)
    REJECT = "reject"  # the answer is rejected (no_samples feedback): every value the plan uses must be given


class SamplerSuccesses(StrEnum):
    """Which successes a POSES request reports back."""

    CONSUMED = "consumed"  # every value the engine has used so far, for every input (the reference)
    CANDIDATES = "candidates"  # the previous request's candidates that passed the local checks


class SightFacts(StrEnum):
    """What a Rovers POSES request tells the model."""

    REFERENCE = "reference"  # as the reference's code sent it: `{target_point}` unfilled, obstacles unnamed
    NAMED = "named"  # the target point, where the rover starts and the obstacles' names


class SamplerDrafts(StrEnum):
    """Which `Placements:`/`Candidates:` sections of one POSES answer are read."""

    ALL = "all"  # every section, in order (the reference's reader)
    LAST = "last"  # the last one: earlier ones are drafts the model revised


class TaskRendering(StrEnum):
    """How PDDL and INTEGRATED prompts write the task's objects, facts, goal and ground actions."""

    ATOMS = "atoms"  # the reference's: `v8: object`, `Atom pred(v8, v9)`, a `Conjunction` goal, `((pick ...))`
    PDDL = "pddl"  # ours: PDDL literals `(pred v8 v9)`, the goal as literals


class ObjectNames(StrEnum):
    """How PDDL and INTEGRATED prompts name the scene's objects."""

    OPAQUE = "opaque"  # v<k>, as PDDLStream named every object in the reference's prompts
    READABLE = "readable"  # the scene's own names (b1, plate, left)


class RefinementFeedback(StrEnum):
    """Which bases tell the LLM planner why its plan could not be refined."""

    NONE = "none"
    BILEVEL = "bilevel"  # the reference: only BILEVEL's global failure, in the next chat's first prompt
    ALL = "all"  # ADAPTIVE too


class QuotaError(StrEnum):
    """Outcome of a provider quota (rate-limit) error that outlasted the retries."""

    TOKEN_LIMIT = "token_limit"  # as the paper counted them
    ERROR = "error"


class ModelInvalid(StrEnum):
    """Outcome of a MODEL run whose LLM never wrote a usable abstraction."""

    INVALID_ABSTRACTION = "invalid_abstraction"
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class ProtocolSettings:
    """The LLM protocol of one run (defaults: the `llmtamp` profile); see docs/PROTOCOL.md per field."""

    llm_failure: LlmFailure = LlmFailure.INFEASIBLE  # a planning call without a valid plan
    never_give_up: bool = False  # PDDL/INTEGRATED system prompts tell the model to keep trying (reference wording)
    prompt_hints: bool = True  # our extra prompt text: failed-test/blocking-fact notes, sampler geometry hints
    object_names: ObjectNames = ObjectNames.READABLE  # PDDL/INTEGRATED prompts: scene names or v<k> aliases
    task_rendering: TaskRendering = TaskRendering.PDDL  # facts as PDDL literals or the reference's Atom lines
    relist_actions: bool = False  # invalid-action feedback repeats the list of valid instances (reference)
    answer_format: AnswerFormat = AnswerFormat.LLMTAMP
    integrated_values: IntegratedValues = IntegratedValues.LLM_THEN_ENGINEERED
    unlisted_values: UnlistedValues = UnlistedValues.REJECT  # INTEGRATED values the answer leaves out
    integrated_substitution: IntegratedSubstitution = IntegratedSubstitution.QUEUE  # when values join the task
    refinement_feedback: RefinementFeedback = RefinementFeedback.ALL
    repeat_refinement_failure: bool = False  # the latest refinement failure opens every later chat (reference)
    culprit_hint: bool = True  # refinement feedback adds "first move the objects that are in the way"
    sampler_successes: SamplerSuccesses = SamplerSuccesses.CANDIDATES  # POSES feedback: which values passed
    sampler_drafts: SamplerDrafts = SamplerDrafts.LAST  # POSES answers with several candidate sections
    sight_facts: SightFacts = SightFacts.NAMED  # Rovers POSES requests: the reference's bugs or our facts
    sight_requests: int = 0  # requests per Rovers POSES instance; 0: while the engine asks (reference: 1)
    placements_per_request: int = 5  # Blocked/Packing placements per sampler request (reference: 50)
    imaging_per_request: int = 5  # Rovers imaging configurations per request (reference: 3)
    communication_per_request: int = 5  # Rovers communication configurations per request (reference: 25)
    quota_error: QuotaError = QuotaError.ERROR
    model_invalid: ModelInvalid = ModelInvalid.TIMEOUT
    model_conditional_effects: bool = True  # MODEL may write `when` effects (the paper: unsupported)
    model_action_notes: bool = True  # the MODEL prompt says what each simulator action requires

    def __post_init__(self) -> None:
        for name in ("placements_per_request", "imaging_per_request", "communication_per_request"):
            require(getattr(self, name) >= 1, f"protocol.{name}", "must be >= 1")
        require(self.sight_requests >= 0, "protocol.sight_requests", "must be >= 0 (0: no limit)")

    def is_token_limit(self, exc: BaseException) -> bool:
        """An emulated token limit, or (quota_error = token_limit) a provider quota error after the retries."""
        if isinstance(exc, TokenLimitError):
            return True
        return isinstance(exc, ProviderError) and exc.kind == "rate_limit" and self.quota_error == QuotaError.TOKEN_LIMIT


__all__ = ["AnswerFormat", "IntegratedValues", "LlmFailure", "ModelInvalid", "ObjectNames", "ProtocolSettings", "QuotaError",
           "RefinementFeedback", "SamplerDrafts", "SamplerSuccesses", "SightFacts", "TaskRendering", "UnlistedValues"]
