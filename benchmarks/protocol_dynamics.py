"""What the protocol switches do to a run, offline: scripted models through `runs.execute` under both profiles.

Each case pairs a scripted behaviour (the model that answers from the prompt with Fast Downward's plan, and
variants that refuse first, repair several times, or give colliding INTEGRATED values) with the `paper` and
`llmtamp` profiles, and prints the outcome, LLM calls, seconds and the counters that changed. Usage:

    python benchmarks/protocol_dynamics.py [--seeds N] [--time-limit S]

Results: benchmarks/RESULTS.md ("Protocol dynamics (issue 11)").
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "llm_planners"))

from llm_responders import FdResponder  # noqa: E402

from llmtamp.domains import make_domain  # noqa: E402
from llmtamp.identity import PlannerId  # noqa: E402
from llmtamp.llm import ScriptedModel  # noqa: E402
from llmtamp.planners.pool import PlannerPool  # noqa: E402
from llmtamp.records import RunSpec  # noqa: E402
from llmtamp.runs import execute  # noqa: E402
from llmtamp.settings import make_settings  # noqa: E402


class Refuses:
    """The first PDDL chat gets a refusal; then the inner responder answers."""

    def __init__(self, inner):
        self.inner, self.left = inner, 1

    def __call__(self, role, system, messages):
        if role == "pddl" and self.left:
            self.left -= 1
            return "The goal cannot be reached with these action instances."
        return self.inner(role, system, messages)

    def close(self):
        self.inner.close()


def _bad(answer: str) -> str:
    return answer.replace("--Plan--:", "--Plan--:\n(jump left b1)")


def _colliding(domain: str, seed: int) -> dict:
    inst = make_domain(domain, seed, "adaptive")
    return {("sample-pose", (b, "plate")): (0.0, 0.0, 0.0) for b in inst.scene.blocks}


CASES = [
    ("one refusal, then plans", "adaptive-direct-pddl", "packing-3", lambda d, s, b: Refuses(FdResponder(make_domain(d, s, b)))),
    ("one refusal, then plans", "adaptive-direct-pddl", "blocked", lambda d, s, b: Refuses(FdResponder(make_domain(d, s, b)))),
    ("one refusal, then plans", "bilevel-direct-pddl", "blocked", lambda d, s, b: Refuses(FdResponder(make_domain(d, s, b)))),
    ("6 invalid plans, then good", "adaptive-direct-pddl", "packing-3",
     lambda d, s, b: FdResponder(make_domain(d, s, b), mangles=[_bad] * 6)),
    ("FD plans", "adaptive-direct-pddl", "rovers-2", lambda d, s, b: FdResponder(make_domain(d, s, b))),
    ("FD plans", "adaptive-direct-poses", "packing-3", lambda d, s, b: FdResponder(make_domain(d, s, b))),
    ("colliding values", "adaptive-direct-integrated", "packing-3",
     lambda d, s, b: FdResponder(make_domain(d, s, b), fixed=_colliding(d, s))),
]
SHOWN = ("pddl_fail_no_plan", "pddl_fail_invalid_action", "llm_backtracking_feedback", "llm_integrated_values_used")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=30.0)
    args = ap.parse_args()
    print(f"{'case':28} {'planner':28} {'domain':10} {'profile':8} {'solved':>7} {'calls':>6} {'time s':>7}  counters (mean)")
    with PlannerPool() as planners:  # one warm Fast Downward for every run in this process
        for label, planner, domain, make in CASES:
            base = PlannerId.parse(planner).base
            for profile in ("paper", "llmtamp"):
                records = []
                for seed in range(args.seeds):
                    responder = make(domain, seed, base)
                    t = time.perf_counter()
                    try:
                        spec = RunSpec(planner=planner, domain=domain, seed=seed, time_limit_s=args.time_limit,
                                       llm_model=ScriptedModel(responder), settings=make_settings(profile))
                        rec = execute(spec, planners=planners)
                    finally:
                        responder.close()
                    records.append((rec, time.perf_counter() - t))
                solved = sum(r.outcome == "solved" for r, _ in records)
                calls = statistics.fmean(r.llm_calls for r, _ in records)
                secs = statistics.fmean(t for _, t in records)
                counters = {k: statistics.fmean(r.counters[k] for r, _ in records) for k in SHOWN}
                shown = ", ".join(f"{k.split('_', 1)[1]}={v:g}" for k, v in counters.items() if v)
                print(f"{label:28} {planner:28} {domain:10} {profile:8} {solved:>4}/{len(records):<2} {calls:6.1f} {secs:7.2f}  {shown}")


if __name__ == "__main__":
    main()
