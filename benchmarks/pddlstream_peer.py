"""One solve of one PDDLStream example by PDDLStream itself (its own `solve`), in a process of its own.

benchmarks/pddlstream_examples.py `--peer` runs this once per example and repeat, interleaved with llmtamp's
solves, to time PDDLStream's ADAPTIVE side by side with llmtamp's on the same machine in the same run. It is a
separate process so that PDDLStream's module state (and the Fast Downward translator it imports) never enters
llmtamp's process, and so that a time limit can be enforced from outside.

The process imports the example from a PDDLStream checkout, builds the problem and the stream_info exactly as
the harness does for llmtamp (pddlstream_examples.CASES, with the same solve options of the example's main(),
MAIN_OPTIONS), makes one untimed warm-up solve (blocksworld, as the harness does for llmtamp), then times
`pddlstream.algorithms.meta.solve(problem, algorithm=..., stream_info=..., max_time=..., **options)` with
time.perf_counter around that one call, as the harness times `llmtamp.solve`. PDDLStream writes its temp/
folder into the working directory: the process works in a fresh temporary directory. PDDLStream's own prints go
to stderr; stdout carries exactly one JSON line (the last line printed), read back by `parse_peer_output`:

    {"peer": 1, "case": ..., "algorithm": ..., "seconds": float | null, "solved": bool, "status": str,
     "plan_length": int | null, "cost": float | null, "valid": bool | null, "replay": str}

The plan is checked by the harness's independent replay (pddlstream_replay.replay) in this process, after the
timed call, with the plan as (action name, argument values) and the solution's certificate facts.

    python benchmarks/pddlstream_peer.py --pddlstream DIR --case NAME [--algorithm adaptive] [--max-time 60]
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


def plan_steps(plan: Any) -> list[tuple[str, tuple]]:
    """PDDLStream's plan (Action / StreamAction namedtuples or (name, args) tuples) as (name, args) pairs."""
    steps = []
    for action in plan:
        name, args = (action.name, action.args) if hasattr(action, "name") else (action[0], action[1])
        steps.append((str(name), tuple(args)))
    return steps


def certificate_facts(certificate: Any) -> list:
    """The facts PDDLStream's solution claims for its plan: its certificate's preimage facts (the facts the plan
    uses; Certificate(all_facts, preimage_facts)), all its facts when it has no preimage, or a plain list."""
    if certificate is None:
        return []
    facts = getattr(certificate, "preimage_facts", None) or getattr(certificate, "all_facts", None)
    if facts is None:
        facts = certificate if isinstance(certificate, (list, tuple, set)) else []
    return list(facts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pddlstream", required=True, help="a checkout of caelan/pddlstream with its Fast Downward")
    ap.add_argument("--case", required=True, help="an example name of pddlstream_examples.CASES")
    ap.add_argument("--algorithm", default="adaptive")
    ap.add_argument("--max-time", type=float, default=60.0)
    ap.add_argument("--no-main-options", action="store_true")
    ap.add_argument("--no-warmup", action="store_true")
    ap.add_argument("--preload", default=None,
                    help="a Python file run before PDDLStream is imported (adapters for a translator that is not "
                         "PDDLStream's fork, kept outside this repository)")
    args = ap.parse_args(argv)
    checkout = Path(args.pddlstream).resolve()
    problem_text = fd_problem(checkout)
    if problem_text:
        print(result_line(case=args.case, algorithm=args.algorithm, seconds=None, solved=False,
                          status=f"no peer: {problem_text}", plan_length=None, cost=None, valid=None, replay=""))
        return 2
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import pddlstream_examples as px  # the harness's case table (problem builders, stream_info, main() options)
    from pddlstream_replay import replay

    from llmtamp.errors import LlmTampError

    sys.path.insert(0, str(checkout))  # first: benchmarks/ has an examples.py of its own

    cases = {name: (build, make_info) for name, build, make_info in px.CASES}
    if args.case not in cases:
        print(result_line(case=args.case, algorithm=args.algorithm, seconds=None, solved=False,
                          status="error: unknown case", plan_length=None, cost=None, valid=None, replay=""))
        return 2
    stdout = sys.stdout
    fields: dict[str, Any] = {"case": args.case, "algorithm": args.algorithm, "seconds": None, "solved": False,
                              "status": "", "plan_length": None, "cost": None, "valid": None, "replay": ""}
    workdir = tempfile.mkdtemp(prefix="pddlstream_peer_")
    os.chdir(workdir)  # PDDLStream writes temp/ (and statistics/) into the working directory
    try:
        with contextlib.redirect_stdout(sys.stderr):  # PDDLStream prints; stdout carries only the result
            if args.preload:
                runpy.run_path(args.preload, run_name="pddlstream_peer_preload")
            from pddlstream.algorithms.meta import solve

            if not args.no_warmup:
                solve(px._call("examples.blocksworld.run", "get_problem")(), algorithm="focused", max_time=60,
                      verbose=False)
            build, make_info = cases[args.case]
            problem = build()
            try:
                info = px._stream_info(problem, make_info, [], args.case)
            except LlmTampError:  # a stream file llmtamp refuses (e.g. :optimizer): PDDLStream gets the whole info
                info = make_info() if make_info is not None else {}
            options = {} if args.no_main_options else px.MAIN_OPTIONS.get(args.case, {})
            t0 = time.perf_counter()
            solution = solve(problem, algorithm=args.algorithm, stream_info=info, max_time=args.max_time,
                             verbose=False, **options)
            fields["seconds"] = time.perf_counter() - t0
            plan, cost, certificate = solution
            if plan is None:
                fields["status"] = "no plan" if fields["seconds"] < args.max_time else "timeout"
            else:
                steps = plan_steps(plan)
                fields.update(solved=True, status="solved", plan_length=len(steps),
                              cost=None if cost is None or not math.isfinite(float(cost)) else float(cost))
                try:
                    r = replay(problem, steps, certificate_facts(certificate))
                    fields.update(valid=r.valid, replay=r.message)
                except LlmTampError as exc:  # the replay reads the stream file with llmtamp's parser
                    fields.update(valid=None, replay=f"not checked: the replay cannot read this program ({exc})"[:300])
    except Exception as exc:  # reported as the cell's reason, with the traceback on stderr
        traceback.print_exc()
        fields["status"] = f"error: {type(exc).__name__}: {exc}"[:300]
    print(result_line(**fields), file=stdout, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
