"""What the protocol switches do to a run, offline: scripted models through `runs.execute` under both profiles.

Each case pairs a scripted behaviour (the model that answers from the prompt with Fast Downward's plan, and
variants that refuse first, repair several times, or give colliding INTEGRATED values) with the `paper` and
`llmtamp` profiles, and prints the outcome, LLM calls, seconds and the counters that changed. Usage:

    python benchmarks/protocol_dynamics.py [--seeds N] [--time-limit S]
    python benchmarks/protocol_dynamics.py --switches [--seeds N] [--time-limit S]

`--switches` prints one table per issue-22 switch instead: the `paper` profile against `paper` with that one
switch at its `llmtamp` value, on the simulated LLM (`sim:`, a server process answering from the prompts):
runs solved, mean LLM calls, mean characters of the component's first prompt, mean input tokens per call.

Results: benchmarks/RESULTS.md ("Protocol dynamics (issue 11)", "Reference switches (issue 22)").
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


# (switch, its llmtamp value, planner, domain, sim model, role whose first prompt is measured)
SWITCHES = [
    ("protocol.unlisted_values", "reject", "adaptive-direct-integrated", "packing-3", "sim:p_omit_values=1", "integrated"),
    ("protocol.unlisted_values", "reject", "adaptive-direct-integrated", "blocked", "sim:p_omit_values=1", "integrated"),
    ("protocol.sampler_successes", "candidates", "adaptive-direct-poses", "packing-3", "sim:ideal", "sampling"),
    ("protocol.repeat_refinement_failure", False, "bilevel-direct-pddl", "blocked", "sim:ideal", "pddl"),
    ("protocol.repeat_refinement_failure", False, "bilevel-direct-pddl", "blocked", "sim:p_refuse=0.5", "pddl"),
    ("protocol.sight_facts", "named", "adaptive-direct-poses", "rovers-2", "sim:ideal", "sampling"),
    ("protocol.sight_requests", 0, "adaptive-direct-poses", "rovers-2", "sim:ideal", "sampling"),
    ("protocol.prompt_hints", True, "adaptive-direct-integrated", "packing-3", "sim:ideal", "integrated"),
    ("protocol.task_rendering", "pddl", "adaptive-direct-pddl", "packing-3", "sim:ideal", "pddl"),
    ("engine.complexity_pass", False, "adaptive-direct-poses", "packing-3", "sim:gemini-2.5-flash", "sampling"),
    ("engine.complexity_pass", False, "adaptive-direct-poses", "rovers-2", "sim:gemini-2.5-flash", "sampling"),
    ("engine.complexity_pass", False, "adaptive-direct-pddl", "blocked", "sim:gemini-2.5-flash", "pddl"),
    ("engine.results_per_visit", 1, "adaptive-direct-poses", "packing-3", "sim:gemini-2.5-flash", "sampling"),
    ("engine.give_up", "empty_queue", "adaptive-direct-poses", "rovers-2", "sim:gemini-2.5-flash", "sampling"),
    ("engine.give_up", "empty_queue", "adaptive-direct-pddl", "blocked", "sim:p_refuse=0.5", "pddl"),
]


def _first_prompt_chars(artifacts: Path, role: str) -> int:
    import json

    for path in sorted((artifacts / "transcripts").glob("chat_*.json")):
        chat = json.loads(path.read_text())
        if chat["role"] == role and chat["turns"]:
            return len(chat["system"]) + len(chat["turns"][0]["user"])
    return 0


def switches(seeds: int, time_limit: float, only: str | None) -> None:
    import tempfile

    from llmtamp.sim.launch import SimServer

    with SimServer() as server, PlannerPool() as planners, tempfile.TemporaryDirectory() as tmp:
        for key, ours, planner, domain, model, role in SWITCHES:
            if only and key != only:
                continue
            print(f"\n{key}: {planner} on {domain}, {model}, seeds 0-{seeds - 1}, {time_limit:g} s")
            print(f"  {'setting':44} {'solved':>7} {'gave up':>7} {'run s':>6} {'calls':>6} {'1st prompt chars':>17} "
                  f"{'input tok/call':>15}")
            for label, overrides in (("paper", {}), (f"paper, {key}={ours}", {key: ours})):
                solved, gave_up, run_s, calls, chars, per_call = 0, 0, [], [], [], []
                for seed in range(seeds):
                    artifacts = Path(tmp) / f"{key}-{ours}-{domain}-{label}-{seed}"
                    rec = execute(RunSpec(planner=planner, domain=domain, seed=seed, time_limit_s=time_limit,
                                          model=model, sim_url=server.url, artifacts_dir=str(artifacts),
                                          settings=make_settings("paper", {"llm.clock": "virtual", **overrides})),
                                  planners=planners)
                    solved += rec.outcome == "solved"
                    gave_up += rec.outcome == "gave_up"
                    run_s.append(rec.run_time_s or 0.0)
                    calls.append(rec.llm_calls)
                    chars.append(_first_prompt_chars(artifacts, role))
                    tokens = sum(v for k, v in rec.counters.items() if k.startswith("tokens_") and k.endswith("_input"))
                    per_call.append(tokens / rec.llm_calls if rec.llm_calls else 0.0)
                print(f"  {label:44} {solved:>4}/{seeds:<2} {gave_up:>7} {statistics.fmean(run_s):6.1f} {statistics.fmean(calls):6.1f} "
                      f"{statistics.fmean(chars):17.0f} {statistics.fmean(per_call):15.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--switches", action="store_true",
                    help="one table per issue-22 switch, on the simulated LLM (its latency on the virtual clock)")
    ap.add_argument("--only", metavar="KEY", help="with --switches: only this switch, e.g. engine.complexity_pass")
    args = ap.parse_args()
    if args.switches:
        switches(args.seeds, args.time_limit, args.only)
        return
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
