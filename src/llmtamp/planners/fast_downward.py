"""Fast Downward as a task planner: a warm translator process plus the compiled search binary per call.

Fast Downward is GPL, so it only ever runs in separate processes.

Costs: FD reads only integer costs, as C++ ints, so costs are multiplied by a scale and rounded up. Two policies
(`cost_scale`):
- REFERENCE_COST_SCALE (1000, the default, what the engine uses): every cost times 1000, as PDDLStream (the
  reference) does. The default search's `cost_type=plusone` then adds a thousandth of a unit per action: a
  tie-breaker towards shorter plans, so the search follows the costs. The reported cost is FD's sum / 1000, as
  in the reference (each action's cost rounded up to a thousandth).
- None, exact (what `llmtamp plan` uses): a task whose costs are all integers is passed as it is (scale 1), so FD
  searches exactly the task it would read from the file, plusone included; decimal costs are multiplied by 1000.
  The reported cost is recomputed from the task's own costs, so it is exact (and immune to FD's int sums
  wrapping around).
Either way the scale is divided by ten while the largest cost would not fit FD's int range, and a cost that does
not fit even unscaled is an `error` outcome naming it.
"""

from __future__ import annotations

import dataclasses
import fcntl
import math
import os
import re
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable

from llmtamp.errors import PlanningError
from llmtamp.pddl.model import (
    Action,
    And,
    AndEffect,
    Atom,
    Domain,
    Forall,
    FuncTerm,
    Imply,
    Increase,
    NumericFact,
    Problem,
)
from llmtamp.pddl.costs import usable_cost_facts
from llmtamp.pddl.reachability import goal_relaxed_reachable
from llmtamp.pddl.semantics import free_vars
from llmtamp.pddl.walk import conjuncts, effect_leaves, map_effect
from llmtamp.pddl.writer import write_domain, write_problem
from llmtamp.planners.base import PlanResult, TaskPlanner
from llmtamp.planners.translator import TranslatorWorker, fd_bin_dir, limit_memory

FD_MAX_COST = 2**31 - 1  # the search binary reads action costs as C++ int
OPERATOR_COST_CAP = FD_MAX_COST // 1000  # an operator's cost after add_operator_costs: plans up to 1000 steps sum in an int
REFERENCE_COST_SCALE = 1000  # PDDLStream multiplies every cost by 1000
# The requirement labels FD's translator accepts (its REQUIREMENT_LABELS); it refuses files declaring any other.
# What llmtamp reads beyond these (:numeric-fluents, used only for total-cost) is dropped from the written files.
FD_REQUIREMENTS = frozenset({
    ":strips", ":adl", ":typing", ":negation", ":equality", ":negative-preconditions", ":disjunctive-preconditions",
    ":existential-preconditions", ":universal-preconditions", ":quantified-preconditions", ":conditional-effects",
    ":derived-predicates", ":action-costs",
})
# Weighted A* (w=3) over FF with preferred operators, lazy: the reference's ff-wastar3 family. FF needs
# approximate_negative axioms to stay cheap on domains full of negated derived predicates.
DEFAULT_SEARCH = (
    "let(hff, ff(axioms=approximate_negative), "
    "lazy_wastar([hff], preferred=[hff], w=3, boost=100, reopen_closed=true, cost_type=plusone, bound={bound}))"
)
# Exit codes of the search binary (FD's driver/returncodes.py). 12 is an incomplete search that gave up and 13
# "no plan within the cost bound"; both mean no plan for this call. 1-3: a plan was found before a limit hit.
_SEARCH_CODES = {11: "unsolvable", 12: "unsolvable", 13: "unsolvable", 22: "out_of_memory", 23: "timeout",
                 24: "out_of_memory"}
_PLAN_FOUND_CODES = (0, 1, 2, 3)
RELAXED_UNREACHABLE = ("the goal is not reachable even ignoring deletes (checked before Fast Downward, whose "
                       "translator would find no relaxed solution)")
# Longer limits (inf included) are clamped: poll() takes its timeout as a 32-bit count of milliseconds.
MAX_TIME_LIMIT = 1e6


_SHM_MIN_FREE = 1 << 30  # a large task's SAS file can be hundreds of MB; containers often give /dev/shm 64 MB


def default_work_dir() -> Path:
    """Where per-call temp dirs go: /dev/shm (RAM) when writable with at least 1 GiB free, since creating and
    removing a directory with three small files costs ~4 ms on a journaling disk and ~0.3 ms there; otherwise the
    system temp dir."""
    shm = Path("/dev/shm")
    try:
        if os.access(shm, os.W_OK | os.X_OK):
            st = os.statvfs(shm)
            if st.f_bavail * st.f_frsize >= _SHM_MIN_FREE:
                return shm
    except OSError:
        pass
    return Path(tempfile.gettempdir())


_CALL_DIR_PREFIX = "llmtamp-fd-"
_STALE_AFTER_S = 600.0
_BUSY = ".busy"  # flock()ed by the calling process while its call runs: lockable means that process is gone


def _hold_call_dir(tmp: Path) -> int:
    """Mark a call dir as in use until the returned descriptor is closed (or its process dies)."""
    fd = os.open(tmp / _BUSY, os.O_WRONLY | os.O_CREAT, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX)
    return fd


def _abandoned(path: Path) -> bool:
    """Whether the call dir's .busy lock is free: its process died mid-call, in any pid namespace."""
    try:
        fd = os.open(path / _BUSY, os.O_RDONLY)
    except OSError:
        return False  # not made yet, or a finished call kept with keep_files
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def remove_stale_call_dirs(work_dir: Path) -> None:
    """Delete call dirs left by processes that were killed mid-call (a harness enforcing hard limits does that),
    which would otherwise pile up, in RAM when under /dev/shm. A dir counts as stale when the pid in its name is
    gone and either its .busy lock is free (the process died holding it) or it is older than ten minutes (a dir
    without the lock; the pid check alone could be fooled by a pid namespace that shares the directory)."""
    now = time.time()
    try:
        entries = list(work_dir.glob(f"{_CALL_DIR_PREFIX}*-*"))
    except OSError:
        return
    for path in entries:
        pid_text = path.name[len(_CALL_DIR_PREFIX):].split("-", 1)[0]
        if not pid_text.isdigit():
            continue
        try:
            os.kill(int(pid_text), 0)
            continue  # still running
        except ProcessLookupError:
            pass
        except (PermissionError, OverflowError):
            continue  # someone else's live process, or not a pid
        try:
            if _abandoned(path) or now - path.stat().st_mtime > _STALE_AFTER_S:
                shutil.rmtree(path, ignore_errors=True)
        except OSError:
            pass


def _cost_values(domain: Domain, problem: Problem) -> list[float]:
    """The numbers FD reads as costs: constants in increase effects and numeric init values."""
    values = [leaf.value for a in domain.actions for leaf, _, _ in effect_leaves(a.effect)
              if isinstance(leaf, Increase) and not isinstance(leaf.value, FuncTerm)]
    return values + [f.value for f in problem.init if isinstance(f, NumericFact)]


def choose_cost_scale(values: list[float], scale: int | None = None) -> int:
    """The factor that makes the costs FD integers: `scale`, or for None 1 when every cost is an integer and
    REFERENCE_COST_SCALE otherwise; divided by ten while the largest cost would not fit FD_MAX_COST. Raises
    PlanningError when even 1 does not fit."""
    if scale is None:
        scale = 1 if all(float(v).is_integer() for v in values) else REFERENCE_COST_SCALE
    biggest = max(values, default=0.0)
    while scale > 1 and _scaled(biggest, scale) > FD_MAX_COST:
        scale //= 10
    if _scaled(biggest, scale) > FD_MAX_COST:
        raise PlanningError(f"cost {biggest:.15g} exceeds Fast Downward's integer range (at most {FD_MAX_COST})")
    return scale


def _scaled(value: float, scale: int) -> float:
    return float(math.ceil(value * scale - 1e-9))


def fd_task(domain: Domain, problem: Problem, cost_scale: int | None = None) -> tuple[Domain, Problem, int]:
    """The task as FD is given it, with the cost scale used: requirements FD refuses dropped; without a metric FD
    charges 1 per action, so costs are left out; with one they are made integers (module docstring; `cost_scale`
    fixes the factor instead)."""
    domain = dataclasses.replace(domain, requirements=tuple(r for r in domain.requirements if r in FD_REQUIREMENTS),
                                 actions=tuple(guard_foralls(a, domain.derived_names) for a in domain.actions))
    problem = dataclasses.replace(problem, requirements=tuple(r for r in problem.requirements if r in FD_REQUIREMENTS))
    if problem.metric is None:
        actions = tuple(dataclasses.replace(a, effect=map_effect(a.effect, increase=lambda e: AndEffect(())))
                        for a in domain.actions)
        init = tuple(f for f in problem.init if not isinstance(f, NumericFact))
        return dataclasses.replace(domain, actions=actions), dataclasses.replace(problem, init=init), 1
    scale = choose_cost_scale(_cost_values(domain, problem), cost_scale)

    def scale_increase(e: Increase) -> Increase:
        return e if isinstance(e.value, FuncTerm) else Increase(e.target, _scaled(e.value, scale))

    actions = tuple(dataclasses.replace(a, effect=map_effect(a.effect, increase=scale_increase)) for a in domain.actions)
    usable = usable_cost_facts(domain, problem)
    scaled: tuple[Any, ...] = tuple(
        NumericFact(f.term, _scaled(f.value, scale)) if isinstance(f, NumericFact) else f for f in problem.init
        if not isinstance(f, NumericFact) or usable(f.term)
    )
    return dataclasses.replace(domain, actions=actions), dataclasses.replace(problem, init=scaled), scale


def guard_foralls(action: Action, derived: frozenset[str]) -> Action:
    """`action` with each precondition conjunct `forall X (C -> T)` given, in C, the precondition's other base
    atoms that share its free variables. The precondition is equivalent (the action needs those atoms anyway),
    but FD's translator turns the forall into an axiom over its free variables, and without an atom binding them
    it grounds that axiom over every object tuple (continuous_tamp's place: 86 x 86 objects x every pose, 5 s of
    translation for a 355-fact task; guarded: 0.15 s). Nested conjunctions count as conjuncts too (BILEVEL's
    failure constraints wrap the precondition in another `and`)."""
    pre = And(conjuncts(action.precondition))
    if not any(isinstance(p, Forall) and isinstance(p.body, Imply) for p in pre.parts):
        return action
    parts = []
    for p in pre.parts:
        if isinstance(p, Forall) and isinstance(p.body, Imply):
            bound = {q.name for q in p.params}
            free = free_vars(p)
            guards = tuple(g for g in pre.parts if isinstance(g, Atom) and g.pred != "=" and g.pred not in derived
                           and free_vars(g) & free and not free_vars(g) & bound)
            if guards:
                p = Forall(p.params, Imply(And(guards + (p.body.cond,)), p.body.then))
        parts.append(p)
    return dataclasses.replace(action, precondition=And(tuple(parts)))


def plan_cost(domain: Domain, problem: Problem, plan: list[tuple[str, tuple[str, ...]]]) -> float | None:
    """The plan's cost under the task's own costs, or None where a cost sits under a `when` or `forall` (then
    it depends on the state and only a validator knows it)."""
    numeric = {(f.term.name,) + f.term.args: f.value for f in problem.init if isinstance(f, NumericFact)}
    actions = {a.name: a for a in domain.actions}
    total = 0.0
    for name, args in plan:
        action = actions.get(name)
        if action is None:
            return None
        binding = dict(zip((p.name for p in action.params), args))
        for leaf, conditions, params in effect_leaves(action.effect):
            if not isinstance(leaf, Increase):
                continue
            if conditions or params:
                return None
            value = leaf.value
            if isinstance(value, FuncTerm):
                key = (value.name,) + tuple(binding.get(t, t) for t in value.args)
                if key not in numeric:
                    return None
                total += numeric[key]
            else:
                total += value
    return total


class FastDownwardPlanner(TaskPlanner):
    """`solve(domain, problem, time_limit)`; each call gets its own temp dir, so processes never share files.

    One instance keeps one warm translator process; instances are cheap, and threads in one process should each
    use their own instance (a lock guards accidental sharing).
    """

    def __init__(
        self,
        search: str = DEFAULT_SEARCH,
        memory_limit_mb: int | None = 4096,
        keep_files: bool = False,
        work_dir: str | Path | None = None,
        cost_scale: int | None = REFERENCE_COST_SCALE,
        translator: TranslatorWorker | None = None,
        relaxed_precheck: bool = True,
    ):
        """`cost_scale`: the factor costs are multiplied by, or None for exact (module docstring). `translator`:
        an already started translator process to use (and close) instead of a new one. `relaxed_precheck`: test
        the goal's delete-relaxed reachability in-process first (pddl/reachability.py) and report `unsolvable`
        without Fast Downward when it fails; the test is weaker than the translator's, so outcomes are the same
        either way, only ~10-40 ms a call sooner."""
        if cost_scale is not None and cost_scale < 1:
            raise PlanningError(f"cost_scale must be a positive integer, got {cost_scale}")
        if not search.strip():
            raise PlanningError("the Fast Downward search string is empty (leave it out for the default search)")
        self.search = search
        self.cost_scale = cost_scale
        self.relaxed_precheck = relaxed_precheck
        self.memory_limit_mb = memory_limit_mb
        self.keep_files = keep_files
        self.work_dir = Path(work_dir) if work_dir is not None else default_work_dir()
        remove_stale_call_dirs(self.work_dir)
        self._worker = translator or TranslatorWorker(memory_limit_mb)
        self._lock = threading.Lock()
        self._bin = fd_bin_dir() / "downward"

    def start(self) -> None:
        """Start the warm translator now instead of at the first call, e.g. while the caller still reads files."""
        self._worker.start()

    def close(self) -> None:
        self._worker.close()

    @property
    def translator_pid(self) -> int | None:
        """Process id of the warm translator (None before the first call), for resource accounting."""
        proc = self._worker.proc
        return proc.pid if proc is not None and proc.poll() is None else None

    def __del__(self) -> None:  # best effort: do not leave translator processes behind
        try:
            self.close()
        except Exception:
            pass

    takes_action_costs = True  # solve() accepts action_costs (the engine's stream efforts, algorithms/effort.py)

    def solve(
        self,
        domain: Domain,
        problem: Problem,
        time_limit: float = 60.0,
        max_cost: float = math.inf,
        want_ground_actions: bool = False,
        action_costs: Callable[[str, tuple[str, ...]], float] | None = None,
    ) -> PlanResult:
        """Plan within `time_limit` seconds (translation included); only plans cheaper than `max_cost` count
        (exclusive, like FD's bound). Planning failures are outcomes, never exceptions. `action_costs(name,
        args)`: an extra cost for each ground action, searched with but left out of the reported cost
        (`add_operator_costs`)."""
        with self._lock:
            return self._solve(domain, problem, time_limit, max_cost, want_ground_actions, action_costs)

    def _solve(self, domain: Domain, problem: Problem, time_limit: float, max_cost: float, want_ground_actions: bool,
               action_costs: Callable[[str, tuple[str, ...]], float] | None = None) -> PlanResult:
        start = time.perf_counter()
        time_limit = min(time_limit, MAX_TIME_LIMIT)
        try:
            fd_domain, fd_problem, scale = fd_task(domain, problem, self.cost_scale)
        except PlanningError as exc:
            return PlanResult("error", message=str(exc))
        if self.relaxed_precheck and goal_relaxed_reachable(fd_domain, fd_problem) is False:
            checked_s = time.perf_counter() - start  # counted as translation: it stands in for the translator's proof
            return PlanResult("unsolvable", time_s=checked_s, translate_s=checked_s, message=RELAXED_UNREACHABLE)
        scaled_bound = max_cost * scale
        bound = "infinity" if scaled_bound > FD_MAX_COST else str(max(int(math.ceil(scaled_bound)), 0))
        # plain replacement, not str.format: a search string may contain other braces
        config = self.search.replace("{bound}", bound)
        tmp = Path(tempfile.mkdtemp(prefix=f"{_CALL_DIR_PREFIX}{os.getpid()}-", dir=self.work_dir))
        search = None
        busy = _hold_call_dir(tmp)
        try:
            (tmp / "domain.pddl").write_text(write_domain(fd_domain))
            (tmp / "problem.pddl").write_text(write_problem(fd_problem))
            failed = self._worker.send(tmp / "domain.pddl", tmp / "problem.pddl", tmp / "output.sas")
            if failed is None:
                # start the search binary while the worker translates (~0.6 ms off each call's critical path): its
                # start-up overlaps the translation; it waits for the task on stdin
                try:
                    search = self._start_search(config, tmp)
                except BaseException:
                    self._worker.close()  # its reply would be read as the next call's
                    raise
            status, msg = self._worker.receive(time_limit) if failed is None else failed
            translate_s = time.perf_counter() - start
            if status != "ok":
                return PlanResult(status, time_s=translate_s, message=msg, translate_s=translate_s)
            sas = (tmp / "output.sas").read_text()
            added: dict[tuple[str, tuple[str, ...]], int] = {}
            if action_costs is not None:
                sas, added = add_operator_costs(sas, action_costs, scale if problem.metric is not None
                                                else self.cost_scale or REFERENCE_COST_SCALE)
            ground = ground_operators(sas) if want_ground_actions else []
            remaining = time_limit - translate_s
            if remaining <= 0:
                return PlanResult("timeout", time_s=translate_s, translate_s=translate_s, ground_actions=ground)
            s0 = time.perf_counter()
            assert search is not None  # the worker took the task, so the search was started
            code, log = _finish_search(search, sas, remaining + 0.5)
            search = None
            search_s = time.perf_counter() - s0
            total = time.perf_counter() - start
            if code is None:
                return PlanResult("timeout", time_s=total, translate_s=translate_s, search_s=search_s, ground_actions=ground)
            plan_file = _last_plan_file(tmp)
            if code in _PLAN_FOUND_CODES and plan_file is not None:
                plan, fd_cost = _read_plan(plan_file.read_text())
                fd_cost -= sum(added.get((name.lower(), args), 0) for name, args in plan)
                cost = float(len(plan)) if problem.metric is None else fd_cost / scale
                if self.cost_scale is None and problem.metric is not None:
                    exact = plan_cost(domain, problem, plan)
                    cost = cost if exact is None else exact  # None: a conditional cost, FD's sum it is
                return PlanResult("solved", plan, cost, total, "", translate_s, search_s, ground)
            outcome = _SEARCH_CODES.get(code)
            if outcome is None:
                if code == -9:  # killed by the kernel at the address-space limit
                    outcome = "out_of_memory"
                else:
                    return PlanResult("error", time_s=total, message=f"search exited {code}: {log}",
                                      translate_s=translate_s, search_s=search_s, ground_actions=ground)
            return PlanResult(outcome, time_s=total, translate_s=translate_s, search_s=search_s, ground_actions=ground)
        finally:
            if search is not None:  # translation failed: the waiting search process is not needed
                search.kill()
                search.communicate()
            if not self.keep_files:
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                (tmp / _BUSY).unlink(missing_ok=True)
            os.close(busy)

    def _start_search(self, config: str, tmp: Path) -> subprocess.Popen:
        proc = subprocess.Popen(
            [str(self._bin), "--search", config, "--internal-plan-file", str(tmp / "sas_plan")],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=tmp,
        )
        limit_memory(proc, self.memory_limit_mb)  # before the task arrives on stdin
        return proc


def _finish_search(proc: subprocess.Popen, sas: str, timeout: float) -> tuple[int | None, str]:
    """Feed the task to a started search process: its exit code (None on timeout) and the tail of its output."""
    try:
        out, _ = proc.communicate(sas, timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return None, ""
    return proc.returncode, _log_tail(out)


_LOG_PREFIX = re.compile(r"^\[t=[^\]]*\]\s?")


def _log_tail(out: str, lines: int = 25) -> str:
    """The last lines of FD's output without its `[t=..., ... KB]` prefixes: the part that says what went wrong."""
    kept = [_LOG_PREFIX.sub("", line).rstrip() for line in out.splitlines()]
    return "\n".join([line for line in kept if line][-lines:])


def _last_plan_file(tmp: Path) -> Path | None:
    """`sas_plan`, or the best (last) of `sas_plan.1`, `sas_plan.2`, ... written by anytime searches."""
    if (tmp / "sas_plan").exists():
        return tmp / "sas_plan"
    numbered = [p for p in tmp.glob("sas_plan.*") if p.suffix[1:].isdigit()]
    return max(numbered, key=lambda p: int(p.suffix[1:]), default=None)


_COST_RE = re.compile(r";\s*cost\s*=\s*(\d+)")


def _read_plan(text: str) -> tuple[list[tuple[str, tuple[str, ...]]], float]:
    plan, cost = [], None
    for line in text.splitlines():
        line = line.strip()
        if line.startswith(";"):
            m = _COST_RE.search(line)
            if m:
                cost = float(m.group(1))
            continue
        if line:
            parts = line.strip("()").split()
            plan.append((parts[0], tuple(parts[1:])))
    return plan, float(len(plan) if cost is None else cost)


def add_operator_costs(sas: str, extra: Callable[[str, tuple[str, ...]], float],
                       scale: int) -> tuple[str, dict[tuple[str, tuple[str, ...]], int]]:
    """The SAS task with each operator's cost raised by `extra(name, args)` (task cost units, times `scale`,
    rounded up) and the metric switched on; returns it with each raised operator's addition. Without a metric
    FD wrote every cost as 1, which then counts one unit (`scale`). An addition is capped so that an operator
    costs at most OPERATOR_COST_CAP (FD sums plan costs in ints)."""
    lines = sas.split("\n")
    added: dict[tuple[str, tuple[str, ...]], int] = {}
    metric = True
    i = 0
    while i < len(lines):
        line = lines[i]
        if line == "begin_metric" and i + 1 < len(lines):
            metric = lines[i + 1].strip() == "1"
            lines[i + 1] = "1"
            i += 2
            continue
        if line == "begin_operator" and i + 1 < len(lines):
            end = lines.index("end_operator", i)
            parts = lines[i + 1].split()
            name, args = parts[0].lower(), tuple(parts[1:])
            base = int(lines[end - 1]) if metric else scale
            more = extra(name, args)
            add = min(int(math.ceil(more * scale - 1e-9)), OPERATOR_COST_CAP - base) if more > 0 else 0
            add = max(add, 0)
            lines[end - 1] = str(base + add)
            if add:
                added[(name, args)] = add
            i = end + 1
            continue
        i += 1
    return "\n".join(lines), added


def ground_operators(sas: str) -> list[str]:
    """Names of the ground operators FD kept (relaxed reachable), e.g. 'pick a o1 p3 g0 q2 t1'."""
    out = []
    lines = sas.split("\n")
    for i, line in enumerate(lines):
        if line == "begin_operator" and i + 1 < len(lines):
            out.append(lines[i + 1].strip())
    return out
