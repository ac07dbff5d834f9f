"""One solve of one PDDLStream example, by PDDLStream itself (its own `solve`) or by llmtamp, in a process of its own.

benchmarks/pddlstream_examples.py `--peer` runs this once per example, side, settings and repeat, interleaved, to
time PDDLStream's ADAPTIVE side by side with llmtamp's on the same machine in the same run. Every solve gets a
fresh process: PDDLStream's module state (and the Fast Downward translator it imports) never enters llmtamp's
process, neither side profits from the other's caches, and a time limit can be enforced from outside.

The process imports the example from a PDDLStream checkout, builds the problem and the stream_info as the
harness says for `--settings` (`harness`: pddlstream_examples.CASES with MAIN_OPTIONS, the same on both sides;
`main`: the example's own main() at the checkout's commit, OWN_MAIN: PDDLStream gets all of it, llmtamp what it
takes), makes one untimed warm-up solve (blocksworld), then times the one solve call with time.perf_counter:
`pddlstream.algorithms.meta.solve(problem, algorithm=..., stream_info=..., max_time=..., **options)` or
`llmtamp.solve(...)` on a warm PlannerPool. PDDLStream writes its temp/ folder into the working directory: the
process works in a fresh temporary directory. PDDLStream's own prints go to stderr; stdout carries exactly one
JSON line (the last line printed), read back by `parse_peer_output`:

    {"peer": 1, "case": ..., "side": ..., "algorithm": ..., "settings": ..., "seconds": float | null,
     "solved": bool, "status": str, "plan_length": int | null, "deferred": int, "cost": float | null,
     "valid": bool | null, "replay": str, "check_seconds": float, "notes": [str]}

The plan is checked by the harness's independent replay (pddlstream_replay.replay) in this process, after the
timed call, with the plan's actions as (action name, argument values), PDDLStream's deferred stream evaluations
(StreamAction / FunctionAction) as the replay's StreamSteps, and the solution's certificate facts. The check is
timed apart (check_seconds) and bounded by --check-time (past it: valid null, "not checked").

    python benchmarks/pddlstream_peer.py --pddlstream DIR --case NAME [--side pddlstream|llmtamp]
        [--algorithm adaptive] [--settings harness|main] [--max-time 60] [--check-time 60]
        [--no-main-options] [--no-warmup] [--preload FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import runpy
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pddlstream_replay import StreamStep  # noqa: E402

MARK = "peer"  # key that marks the result line


def fd_problem(checkout: Path) -> str | None:
    """Why PDDLStream's Fast Downward cannot be found under `checkout` (its downward.py looks for
    <checkout>/downward/builds/release*/bin/{downward,translate} or, in older trees, <checkout>/FastDownward/...),
    or None when it can."""
    meta = checkout / "pddlstream" / "algorithms" / "meta.py"
    if not meta.is_file():
        return f"no {meta} (the checkout lacks PDDLStream's algorithms package)"
    for folder in ("downward", "FastDownward"):
        for build in ("release", "release64", "release32"):
            bin_dir = checkout / folder / "builds" / build / "bin"
            if (bin_dir / "downward").is_file() and (bin_dir / "translate" / "translate.py").is_file():
                return None
    return (f"no Fast Downward build under {checkout}/downward (or FastDownward): PDDLStream needs "
            "builds/release/bin/downward and builds/release/bin/translate/translate.py there")


def result_line(**fields: Any) -> str:
    return json.dumps({MARK: 1, **fields}, default=str)


def parse_peer_output(stdout: str) -> dict | None:
    """The result of a peer process from its stdout: the last line that is a JSON object marked as the peer's
    result, or None when there is none (the process died before printing it)."""
    for line in reversed(stdout.strip().splitlines()):
        line = line.strip()
        if not line.startswith("{"):
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(obj, dict) and obj.get(MARK) == 1:
            return obj
    return None


def plan_steps(plan: Any) -> list:
    """PDDLStream's plan as the replay's steps. PDDLStream's solve returns Action(name, args) and
    DurativeAction(name, args, start, duration) for actions, and, where a stream was deferred (defer_fn, exogenous
    streams), StreamAction(name, inputs, outputs) / FunctionAction(name, inputs) among them, whose outputs are the
    names of optimistic objects the later actions use: those become StreamSteps, evaluated by the replay in place."""
    steps: list = []
    for action in plan:
        if hasattr(action, "outputs") and hasattr(action, "inputs"):
            steps.append(StreamStep(str(action.name), tuple(action.inputs), tuple(action.outputs)))
        elif hasattr(action, "inputs"):
            steps.append(StreamStep(str(action.name), tuple(action.inputs)))
        elif hasattr(action, "args"):
            steps.append((str(action.name), tuple(action.args)))
        else:
            steps.append((str(action[0]), tuple(action[1])))
    return steps


def certificate_facts(certificate: Any, placeholder_types: tuple = ()) -> list:
    """The facts PDDLStream's solution claims for its plan: its certificate's preimage facts (the facts the plan
    uses; Certificate(all_facts, preimage_facts)), all its facts when it has no preimage, or a plain list. Facts
    about an optimistic value (`placeholder_types`: PDDLStream's UniqueOptValue/SharedOptValue, which its
    preimage keeps for a deferred stream's outputs) are left out: the replay makes the deferred call itself and
    takes the facts that call certifies."""
    if certificate is None:
        return []
    facts = getattr(certificate, "preimage_facts", None) or getattr(certificate, "all_facts", None)
    if facts is None:
        facts = certificate if isinstance(certificate, (list, tuple, set)) else []
    return [f for f in facts if not (placeholder_types and _mentions(f, placeholder_types))]


def _mentions(fact: Any, types: tuple) -> bool:
    return any(isinstance(a, types) or (isinstance(a, tuple) and not hasattr(a, "_fields") and _mentions(a, types))
               for a in (fact[1:] if isinstance(fact, tuple) else ()))


def _placeholder_types() -> tuple:
    """PDDLStream's optimistic value classes, from the checkout this process imported (none in a tree without
    them)."""
    try:
        import pddlstream.language.object as objects
    except ImportError:
        return ()
    return tuple(getattr(objects, n) for n in ("UniqueOptValue", "SharedOptValue", "SharedDebugValue")
                 if hasattr(objects, n))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pddlstream", required=True, help="a checkout of caelan/pddlstream with its Fast Downward")
    ap.add_argument("--case", required=True, help="an example name of pddlstream_examples.CASES")
    ap.add_argument("--side", choices=("pddlstream", "llmtamp"), default="pddlstream",
                    help="whose solve: PDDLStream's own (default) or llmtamp's")
    ap.add_argument("--algorithm", default="adaptive")
    ap.add_argument("--settings", choices=("harness", "main"), default="harness",
                    help="the harness's stream_info and options, or the example's own main()'s (OWN_MAIN)")
    ap.add_argument("--max-time", type=float, default=60.0)
    ap.add_argument("--no-main-options", action="store_true")
    ap.add_argument("--check-time", type=float, default=60.0,
                    help="seconds the replay of the plan may take (timed apart from the solve)")
    ap.add_argument("--no-warmup", action="store_true")
    ap.add_argument("--preload", default=None,
                    help="a Python file run before PDDLStream is imported (adapters for a translator that is not "
                         "PDDLStream's fork, kept outside this repository)")
    args = ap.parse_args(argv)
    checkout = Path(args.pddlstream).resolve()
    base = {"case": args.case, "side": args.side, "algorithm": args.algorithm, "settings": args.settings}
    problem_text = fd_problem(checkout) if args.side == "pddlstream" else None
    if problem_text:
        print(result_line(**base, seconds=None, solved=False, status=f"no peer: {problem_text}", plan_length=None,
                          cost=None, valid=None, replay=""))
        return 2
    import pddlstream_examples as px  # the harness's case table (problem builders, stream_info, main() options)

    sys.path.insert(0, str(checkout))  # first: benchmarks/ has an examples.py of its own
    px.restore_numpy_aliases()

    cases = {name: (build, make_info) for name, build, make_info in px.CASES}
    if args.case not in cases:
        print(result_line(**base, seconds=None, solved=False, status="error: unknown case", plan_length=None,
                          cost=None, valid=None, replay=""))
        return 2
    stdout = sys.stdout
    fields: dict[str, Any] = {**base, "seconds": None, "solved": False, "status": "", "plan_length": None,
                              "cost": None, "valid": None, "replay": "", "notes": []}
    workdir = tempfile.mkdtemp(prefix="pddlstream_peer_")
    os.chdir(workdir)  # PDDLStream writes temp/ (and statistics/) into the working directory
    try:
        with contextlib.redirect_stdout(sys.stderr):  # PDDLStream prints; stdout carries only the result
            if args.preload:
                runpy.run_path(args.preload, run_name="pddlstream_peer_preload")
            run = _solve_pddlstream if args.side == "pddlstream" else _solve_llmtamp
            run(px, cases[args.case], args, fields)
    except Exception as exc:  # reported as the cell's reason, with the traceback on stderr
        traceback.print_exc()
        fields["status"] = f"error: {type(exc).__name__}: {exc}"[:300]
    print(result_line(**fields), file=stdout, flush=True)
    return 0


def _solve_pddlstream(px, case: tuple, args: argparse.Namespace, fields: dict) -> None:
    """PDDLStream's `solve` of the case, timed, and its plan replayed."""
    from pddlstream.algorithms.meta import solve

    from llmtamp.errors import LlmTampError

    if not args.no_warmup:
        solve(px._call("examples.blocksworld.run", "get_problem")(), algorithm="focused", max_time=60, verbose=False)
    build, make_info = case
    make_info, options, _ = px.settings_for(args.case, args.settings, make_info, "pddlstream", args.no_main_options)
    problem = build()
    try:
        info = px._stream_info(problem, make_info, fields["notes"], args.case)
    except LlmTampError:  # a stream file llmtamp refuses (e.g. :optimizer): PDDLStream gets the whole info
        info = make_info() if make_info is not None else {}
    t0 = time.perf_counter()
    plan, cost, certificate = solve(problem, algorithm=args.algorithm, stream_info=info, max_time=args.max_time,
                                    verbose=False, **options)
    fields["seconds"] = time.perf_counter() - t0
    if plan is None:
        fields["status"] = "no plan" if fields["seconds"] < args.max_time else "timeout"
        return
    steps = plan_steps(plan)
    fields.update(solved=True, status="solved", plan_length=sum(not isinstance(step, StreamStep) for step in steps),
                  deferred=sum(isinstance(step, StreamStep) for step in steps),
                  cost=None if cost is None or not math.isfinite(float(cost)) else float(cost))
    _check(problem, steps, certificate_facts(certificate, _placeholder_types()), args, fields)


def _solve_llmtamp(px, case: tuple, args: argparse.Namespace, fields: dict) -> None:
    """llmtamp's `solve` of the case (a warm PlannerPool, as the harness holds), timed, and its plan replayed."""
    from llmtamp import PlannerPool, solve

    build, make_info = case
    make_info, options, notes = px.settings_for(args.case, args.settings, make_info, "llmtamp", args.no_main_options)
    fields["notes"] += notes
    with PlannerPool() as planners:
        if not args.no_warmup:
            solve(px._call("examples.blocksworld.run", "get_problem")(), algorithm="focused", max_time=60,
                  planners=planners)
        problem = build()
        info = px._stream_info(problem, make_info, fields["notes"], args.case)
        t0 = time.perf_counter()
        s = solve(problem, algorithm=args.algorithm, max_time=args.max_time, stream_info=info, planners=planners,
                  **options)
        fields["seconds"] = time.perf_counter() - t0
    if not s.solved:
        fields["status"] = s.reason or "no plan"
        return
    fields.update(solved=True, status="solved", plan_length=len(s.actions), deferred=len(s.plan) - len(s.actions),
                  cost=float(s.cost) if math.isfinite(s.cost) else None)
    _check(problem, s.plan, s.certificate, args, fields)


def _check(problem, steps: list, facts: list, args: argparse.Namespace, fields: dict) -> None:
    """The replay's verdict on a plan, timed apart from the solve and bounded by --check-time."""
    from pddlstream_replay import ReplayUnsupported, replay

    from llmtamp.errors import LlmTampError

    t0 = time.perf_counter()
    try:
        r = replay(problem, steps, facts, deadline=time.monotonic() + args.check_time)
        fields.update(valid=r.valid, replay=r.message)
    except LlmTampError as exc:  # the replay reads the stream file with llmtamp's parser
        fields.update(valid=None, replay=f"not checked: the replay cannot read this program ({exc})"[:300])
    except ReplayUnsupported as exc:
        fields.update(valid=None, replay=f"not checked: {exc}"[:300])
    fields["check_seconds"] = time.perf_counter() - t0


if __name__ == "__main__":
    sys.exit(main())
