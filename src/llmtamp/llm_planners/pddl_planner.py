"""The PDDL component: an LLM in place of Fast Downward inside ADAPTIVE and BILEVEL.

Each planning call opens a new chat (system prompt: the compiled domain and the rules; first message: objects,
initial state, goal literals and the translator's ground actions, plus any refinement failures the algorithm
reported since the last call). When the translator finds no reachable action instance the call ends
without asking the model (the reference asked, and the model could only say "no plan"). Every answer is checked (invalid action, then `validate_plan` on the optimistic
task) and the failure is fed back in the same chat, up to `max_rounds` answers per call; an answer without a
plan ends the call as `unsolvable`. Failures are counted in the run's FailureCounters.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

from llmtamp.llm.types import ChatModel, Reply
from llmtamp.llm_planners import task_text
from llmtamp.llm_planners.grounding import Grounder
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

log = logging.getLogger(__name__)

MAX_CARRIED_FAILURES = 5  # refinement failures carried into one prompt (newest kept)


@dataclass
class PlanCheck:
    """One answer judged against the task: `kind` is "ok" or a PDDL failure kind of the run record."""

    kind: str
    plan: list[tuple[str, tuple[str, ...]]] | None = None
    cost: float | None = None
    feedback: str = ""


def check_plan_answer(text: str, ground: set[str], domain: Domain, problem: Problem) -> PlanCheck:
    """Read the `--Plan--:` section of `text` and check it: every line a listed ground action, then every
    precondition in order, then the goal literals."""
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
        return PlanCheck("invalid_action", feedback=render("pddl_feedback_invalid", lines="\n".join(invalid)))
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
    return PlanCheck("invalid_action", plan, feedback=render("pddl_feedback_invalid", lines=result.message))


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
        grounder: Grounder | None = None,
        max_output_tokens: int | None = None,
    ):
        self.model = model
        self.max_output_tokens = max_output_tokens
        self.counters = counters
        self.mode = mode
        self.seed = seed
        self.max_rounds = max_rounds
        self.grounder = grounder or Grounder()
        self.state = None
        self.pending_failures: list[str] = []

    # --- engine hooks ------------------------------------------------------------------------------------
    def attach(self, state) -> None:
        self.state = state

    def feedback(self, text: str) -> None:
        """A refinement failure reported by the algorithm: told to the model at the next planning call."""
        self.pending_failures = (self.pending_failures + [text])[-MAX_CARRIED_FAILURES:]

    def close(self) -> None:
        self.grounder.close()

    # --- prompts -----------------------------------------------------------------------------------------
    def system_prompt(self, domain: Domain) -> str:
        return render("pddl_system", **task_text.domain_fields(domain))

    def previous_failures(self) -> str:
        if not self.pending_failures:
            return ""
        return render("pddl_previous_failure", failures="\n".join(f"- {t}" for t in self.pending_failures))

    def initial_prompt(self, domain: Domain, problem: Problem, ground: list[str]) -> str:
        return render("pddl_problem", previous=self.previous_failures(), **task_text.problem_fields(problem, ground))

    def check(self, reply: Reply, ground: set[str], domain: Domain, problem: Problem) -> PlanCheck:
        return check_plan_answer(reply.text, ground, domain, problem)

    def accepted(self, check: PlanCheck) -> None:
        """Hook for components that act on an accepted answer (INTEGRATED queues its values)."""

    # --- TaskPlanner -------------------------------------------------------------------------------------
    def solve(self, domain: Domain, problem: Problem, time_limit: float, max_cost: float = math.inf) -> PlanResult:
        start = time.perf_counter()

        def left() -> float:
            return time_limit - (time.perf_counter() - start)

        status, ground = self.grounder.ground(domain, problem, max(left(), 0.01))
        if status == "timeout" or left() <= 0:
            return PlanResult("timeout", time_s=time.perf_counter() - start)
        if status != "ok":
            return PlanResult(status if status == "out_of_memory" else "error", time_s=time.perf_counter() - start,
                              message="; ".join(ground))
        if not ground:  # the translator proved no action reachable: nothing to ask the model
            trivial = validate_plan(domain, problem, [])
            if trivial.valid:
                return PlanResult("solved", [], trivial.cost, time.perf_counter() - start)
            return PlanResult("unsolvable", time_s=time.perf_counter() - start, message="no reachable action instance")
        chat = self.model.start_chat(
            self.system_prompt(domain), mode=self.mode, seed=self.seed, role=self.role,
            max_output_tokens=self.max_output_tokens,
        )
        text = self.initial_prompt(domain, problem, ground)
        self.pending_failures = []
        ground_set = set(ground)
        for answer in range(1, self.max_rounds + 1):
            if left() <= 0:
                return PlanResult("timeout", time_s=time.perf_counter() - start)
            reply = chat.send(text)
            check = self.check(reply, ground_set, domain, problem)
            log.debug("%s answer %d of a planning call: %s", self.role, answer, check.kind)
            if check.kind == "ok":
                if check.cost is not None and check.cost >= max_cost:
                    return PlanResult("unsolvable", time_s=time.perf_counter() - start, message="plan not under the cost bound")
                self.accepted(check)
                return PlanResult("solved", check.plan, check.cost, time.perf_counter() - start)
            if check.kind in self.counters.pddl:
                self.counters.pddl_failure(check.kind)  # value failures were counted by reason while checking
            if check.kind == "no_plan":
                return PlanResult("unsolvable", time_s=time.perf_counter() - start, message="the model gave no plan")
            text = check.feedback
        return PlanResult("unsolvable", time_s=time.perf_counter() - start,
                          message=f"no valid plan in {self.max_rounds} answers")
