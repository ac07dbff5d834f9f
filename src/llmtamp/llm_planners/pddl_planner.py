"""The PDDL component: an LLM in place of Fast Downward inside ADAPTIVE and BILEVEL.

Each planning call opens a new chat (system prompt: the compiled domain and the rules; first message: objects,
initial state, goal literals and the translator's ground actions, plus the refinement failures the algorithm
reported since the last call, if the protocol passes them on; under `protocol.repeat_refinement_failure`, as
the reference's `error_str_backtracking`, the latest failure instead opens every later chat until a new one
replaces it). When the translator finds no reachable action
instance the call ends without asking the model (a relaxed-reachability proof, as the reference's
`instantiate_task` returning None). Every answer is checked (invalid action, then `validate_plan` on the
optimistic task) and the failure is fed back in the same chat, for up to `llm.max_rounds` answers (0: until the
deadline, as the reference); an answer without a `--Plan--:` section ends the call. A call that ends
without a valid plan is `unsolvable` (a proof, like Fast Downward's) under `protocol.llm_failure = infeasible`,
or `failed` (the algorithm raises its complexity limit and asks again) under `raise_limit`. Failures are counted
in the run's FailureCounters.

Answer format (both profiles): free reasoning, then the header line `--Plan--:` and one ground action per line,
`(name arg ...)`; doubled parentheses, list markers and markdown are tolerated (parsing.py).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from llmtamp import timebase
from llmtamp.llm.types import ChatModel, Reply
from llmtamp.llm_planners import task_text
from llmtamp.llm_planners.grounding import Grounder
from llmtamp.llm_planners.names import Aliases
from llmtamp.llm_planners.parsing import (
    MissingSection,
    parse_action,
    parse_plan_section,
    quote,
)
from llmtamp.llm_planners.context import FailureCounters
from llmtamp.llm_planners.templates import render
from llmtamp.pddl.model import Domain, Problem
from llmtamp.pddl.validate import validate_plan
from llmtamp.planners.base import PlanResult, TaskPlanner
from llmtamp.settings.protocol import ProtocolSettings

if TYPE_CHECKING:
    from llmtamp.algorithms.run_state import RunState

log = logging.getLogger(__name__)

MAX_CARRIED_FAILURES = 5  # refinement failures carried into one prompt (newest kept)
CULPRIT_HINT = "Try a different plan (e.g. other objects, grasps or placements, or first moving objects that are in the way)."


@dataclass
class PlanCheck:
    """One answer judged against the task: `kind` is "ok" or a PDDL failure kind of the run record."""

    kind: str
    plan: list[tuple[str, tuple[str, ...]]] | None = None
    cost: float | None = None
    feedback: str = ""


def check_plan_answer(text: str, ground: set[str], domain: Domain, problem: Problem, relist: list[str] | None = None) -> PlanCheck:
    """Read the `--Plan--:` section of `text` and check it: every line a listed ground action, then every
    precondition in order, then the goal literals. `relist`: the valid instances, repeated in the
    invalid-action feedback (the reference's wording) when given."""
    try:
        lines = parse_plan_section(text)
    except MissingSection:
        return PlanCheck("no_plan")
    plan: list[tuple[str, tuple[str, ...]]] = []
    invalid: list[str] = []
    for line in lines:
        action = parse_action(line)
        if action is None or task_text.action_text(*action) not in ground:
            invalid.append(quote(line))
        else:
            plan.append(action)
    if invalid:
        return PlanCheck("invalid_action", feedback=invalid_feedback("\n".join(invalid), relist))
    result = validate_plan(domain, problem, plan)
    if result.valid:
        return PlanCheck("ok", plan, result.cost)
    if result.reason == "goal":
        return PlanCheck("goal", plan, feedback=render("pddl_feedback_goal", literals="\n".join(result.unsatisfied)))
    if result.reason == "precondition":
        step = result.failed_step or 0
        return PlanCheck(
            "precondition", plan,
            feedback=render(
                "pddl_feedback_precondition", step=step + 1, action=task_text.action_text(*plan[step]),
                literals="\n".join(result.unsatisfied),
            ),
        )
    # bad arguments or an undefined cost: the instance is not one the task allows
    return PlanCheck("invalid_action", plan, feedback=invalid_feedback(result.message, relist))


def invalid_feedback(lines: str, relist: list[str] | None) -> str:
    again = render("pddl_feedback_relist", actions="\n".join(relist)) if relist else ""
    return render("pddl_feedback_invalid", lines=lines, relist=again)


class LlmTaskPlanner(TaskPlanner):
    """TaskPlanner backed by a chat model (role `pddl`); see the module docstring for the dialog."""

    role = "pddl"

    def __init__(
        self,
        model: ChatModel,
        counters: FailureCounters,
        *,
        mode: str = "direct",
        seed: int | None = None,
        max_rounds: int = 4,
        protocol: ProtocolSettings | None = None,
        base: str = "adaptive",
        grounder: Grounder | None = None,
        max_output_tokens: int | None = None,
    ):
        self.model = model
        self.max_output_tokens = max_output_tokens
        self.counters = counters
        self.mode = mode
        self.seed = seed
        self.max_rounds = max_rounds  # 0: repair until the deadline (llm.max_rounds)
        self.protocol = protocol or ProtocolSettings()
        self.base = base
        self.grounder = grounder or Grounder()
        self.state: RunState | None = None
        self.pending_failures: list[str] = []
        self.last_plan: list[tuple[str, tuple[str, ...]]] | None = None
        self.aliases = Aliases() if self.protocol.object_names == "opaque" else None

    # --- engine hooks ------------------------------------------------------------------------------------
    def attach(self, state: RunState) -> None:
        self.state = state

    def feedback(self, text: str) -> None:
        """A refinement failure reported by the algorithm: told to the model at the next planning call, if
        `protocol.refinement_feedback` passes it on for this base (with the plan that failed and, under
        `protocol.culprit_hint`, the advice to move what is in the way)."""
        wanted = self.protocol.refinement_feedback
        if wanted == "none" or (wanted == "bilevel" and self.base != "bilevel"):
            return
        if self.last_plan:
            text += "\nThe plan that failed:\n" + "\n".join(task_text.action_text(*a) for a in self.last_plan)
        if self.protocol.culprit_hint:
            text += "\n" + CULPRIT_HINT
        if self.protocol.repeat_refinement_failure:
            self.pending_failures = [text]  # the latest failure replaces the one before (and stays)
        else:
            self.pending_failures = (self.pending_failures + [text])[-MAX_CARRIED_FAILURES:]

    def close(self) -> None:
        self.grounder.close()

    # --- prompts -----------------------------------------------------------------------------------------
    def system_prompt(self, domain: Domain) -> str:
        return render("pddl_system", give_up=give_up_text(self.protocol),
                      **task_text.domain_fields(domain, notes=self.protocol.prompt_hints))

    def previous_failures(self, more: str = "") -> str:
        """The refinement failures this chat opens with (counted once per chat); `more`: a template the
        component adds under protocol.repeat_refinement_failure (INTEGRATED: new '#' values may be given)."""
        if not self.pending_failures:
            return ""
        self.counters.llm_count("backtracking_feedback")
        text = render("pddl_previous_failure", failures="\n".join(f"- {t}" for t in self.pending_failures))
        if more and self.protocol.repeat_refinement_failure:
            text += render(more)
        return text

    def initial_prompt(self, domain: Domain, problem: Problem, ground: list[str]) -> str:
        return render("pddl_problem", **self.shown_fields(previous=self.previous_failures(),
                                                         **task_text.problem_fields(problem, ground, self.protocol.task_rendering)))

    def shown_fields(self, **fields: str) -> dict[str, str]:
        """Template fields of task data, with scene names replaced by their aliases under object_names = opaque."""
        if self.aliases is None:
            return fields
        return {k: self.aliases.shown(v) for k, v in fields.items()}

    def relist(self, ground: list[str]) -> list[str] | None:
        """The instances the invalid-action feedback repeats (relist_actions), written as the first prompt
        wrote them."""
        if not self.protocol.relist_actions:
            return None
        return task_text.problem_fields_actions(ground, self.protocol.task_rendering)

    def check(self, reply: Reply, ground: list[str], domain: Domain, problem: Problem) -> PlanCheck:
        return check_plan_answer(reply.text, set(ground), domain, problem, self.relist(ground))

    def accepted(self, check: PlanCheck) -> None:
        """Hook for components that act on an accepted answer (INTEGRATED queues its values)."""

    # --- TaskPlanner -------------------------------------------------------------------------------------
    def solve(self, domain: Domain, problem: Problem, time_limit: float, max_cost: float = math.inf) -> PlanResult:
        start = timebase.perf_counter()

        def left() -> float:
            return time_limit - (timebase.perf_counter() - start)

        status, ground = self.grounder.ground(domain, problem, max(left(), 0.01))
        if status == "timeout" or left() <= 0:
            return PlanResult("timeout", time_s=timebase.perf_counter() - start)
        if status != "ok":
            return PlanResult(status if status == "out_of_memory" else "error", time_s=timebase.perf_counter() - start,
                              message="; ".join(ground))
        if not ground:  # the translator proved no action reachable: nothing to ask the model
            trivial = validate_plan(domain, problem, [])
            if trivial.valid:
                return PlanResult("solved", [], trivial.cost, timebase.perf_counter() - start)
            return PlanResult("unsolvable", time_s=timebase.perf_counter() - start, message="no reachable action instance")
        chat = self.model.start_chat(
            self.system_prompt(domain), mode=self.mode, seed=self.seed, role=self.role,
            max_output_tokens=self.max_output_tokens,
        )
        if self.aliases is not None:
            self.aliases.add(p.name for p in problem.objects)
        text = self.initial_prompt(domain, problem, ground)
        if not self.protocol.repeat_refinement_failure:
            self.pending_failures = []  # told once; under repeat_refinement_failure every later chat opens with it
        answers = 0
        while True:
            if left() <= 0:
                return PlanResult("timeout", time_s=timebase.perf_counter() - start)
            reply = chat.send(text)
            answers += 1
            if self.aliases is not None:  # the answer in the scene's names (the engine never sees an alias)
                reply = replace(reply, text=self.aliases.read(reply.text))
            check = self.check(reply, ground, domain, problem)
            log.debug("%s answer %d of a planning call: %s", self.role, answers, check.kind)
            if check.kind == "ok":
                if check.cost is not None and check.cost >= max_cost:
                    return self.no_plan(start, "plan not under the cost bound")
                self.accepted(check)
                self.last_plan = check.plan
                return PlanResult("solved", check.plan, check.cost, timebase.perf_counter() - start)
            if check.kind in self.counters.pddl:
                self.counters.pddl_failure(check.kind)  # value failures were counted by reason while checking
            if check.kind == "no_plan":
                return self.no_plan(start, "the model gave no plan")
            if self.max_rounds and answers >= self.max_rounds:
                return self.no_plan(start, f"no valid plan in {answers} answers")
            text = check.feedback if self.aliases is None else self.aliases.shown_in_parens(check.feedback)

    def no_plan(self, start: float, message: str) -> PlanResult:
        """The end of a call without a plan: a proof under `llm_failure = infeasible`, else a plain failure
        (under `exhausted` one that ends the run once the optimistic space is exhausted)."""
        outcome = "unsolvable" if self.protocol.llm_failure == "infeasible" else "failed"
        return PlanResult(outcome, time_s=timebase.perf_counter() - start, message=message,
                          final_when_exhausted=self.protocol.llm_failure == "exhausted")


def give_up_text(protocol: ProtocolSettings) -> str:
    """The system prompt's last paragraph: when not to answer a plan (and, under never_give_up, to keep trying)."""
    return render("give_up_reference" if protocol.never_give_up else "give_up_llmtamp").strip()
