"""The ground action instances an LLM may use: the relaxed-reachable operators of Fast Downward's translator.

Only the translator runs (no search), through the same warm translator process Fast Downward planning uses;
the LLM is shown exactly the instances FD itself would consider.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from llmtamp.errors import PlanningError
from llmtamp.pddl.model import Domain, Problem
from llmtamp.pddl.writer import write_domain, write_problem
from llmtamp.planners.fast_downward import default_work_dir, fd_task, ground_operators
from llmtamp.planners.translator import TranslatorWorker


class Grounder:
    """`ground(domain, problem, timeout)` -> ('ok', ['(pick a o1 #p0)', ...]) or (status, []) on failure."""

    def __init__(self, memory_limit_mb: int | None = 4096):
        self._worker = TranslatorWorker(memory_limit_mb)

    def ground(self, domain: Domain, problem: Problem, timeout: float) -> tuple[str, list[str]]:
        try:
            domain, problem, _ = fd_task(domain, problem)
        except PlanningError as exc:
            return "error", [str(exc)]
        tmp = Path(tempfile.mkdtemp(prefix="llmtamp-ground-", dir=default_work_dir()))
        try:
            (tmp / "domain.pddl").write_text(write_domain(domain))
            (tmp / "problem.pddl").write_text(write_problem(problem))
            status, message = self._worker.translate(tmp / "domain.pddl", tmp / "problem.pddl", tmp / "output.sas", timeout)
            if status not in ("ok", "unsolvable"):  # unsolvable: proved by the translator, its SAS task is written
                return status, [message] if message else []
            ops = ground_operators((tmp / "output.sas").read_text())
            return "ok", sorted({"(" + " ".join(op.split()) + ")" for op in ops})
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def close(self) -> None:
        self._worker.close()
