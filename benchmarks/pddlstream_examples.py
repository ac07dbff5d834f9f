"""PDDLStream's own pure-Python examples, run unchanged through llmtamp's public API with every algorithm.

For each example the harness imports the example's module from a PDDLStream checkout, calls the example's own
problem-building function (its `PDDLProblem`: domain, constant_map, stream files, stream_map, init, goal) and
builds the stream_info its `main()` passes, with PDDLStream's own StreamInfo/FunctionInfo classes. It hands
both to `llmtamp.solve` (60 s limit, median of 3, one process holding one warm `llmtamp.PlannerPool`),
and checks every plan by an independent replay
in the example's own semantics (benchmarks/pddlstream_replay.py: stream facts re-derived by calling the
example's stream functions, tests decided by calling its tests, then PDDL simulation). A cell is the median
seconds, or the reason there is no plan; `!` marks a plan the replay rejects.

Keys of an example's stream_info that name no stream of its stream files (stale entries PDDLStream ignores,
e.g. continuous_tamp's 'distance') are dropped and listed under the table.

    PYTHONPATH=src python benchmarks/pddlstream_examples.py [--pddlstream DIR] [--only NAME] [--repeats 3]
        [--max-time 60] [--no-record]

DIR (default: $PDDLSTREAM_DIR, else /work/peer/pddlstream) is a checkout of caelan/pddlstream: its `examples`
and `pddlstream` packages are imported from it. Without it the harness says so and exits 2.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import statistics
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from harness import append_results, command_line, machine, utc_stamp  # noqa: E402
from pddlstream_replay import replay  # noqa: E402

from llmtamp import PlannerPool, solve  # noqa: E402
from llmtamp.algorithms.api import ALGORITHMS  # noqa: E402
from llmtamp.streams.parser import parse_stream_files  # noqa: E402

# PDDLStream's ADAPTIVE times quoted in issue 16 (measured by the filer on this machine kind; NOT side by
# side with the llmtamp numbers here). None: not quoted.
QUOTED_ADAPTIVE = {
    "continuous_tamp/tight": 0.21, "continuous_tamp/blocked": 0.59, "continuous_tamp/mirror": 0.29,
    "continuous_tamp/cook": 1.48, "continuous_tamp/dual": 1.2, "discrete_tamp/push": 1.2, "cashpoint": 0.74,
    "exogenous": 0.09,
}
SMALL_QUOTED = "0.04-0.1"  # the issue: "small examples cost ... against 0.04-0.1 s" (one range for all of them)


def _ctamp(variant: str):
    def build():
        run = importlib.import_module("examples.continuous_tamp.run")
        prims = importlib.import_module("examples.continuous_tamp.primitives")
        return run.pddlstream_from_tamp(getattr(prims, variant)())
    return build


def _ctamp_info():
    from examples.continuous_tamp.primitives import MOVE_COST
    from pddlstream.language.function import FunctionInfo
    from pddlstream.language.stream import StreamInfo
    return {  # examples/continuous_tamp/run.py main()
        't-region': StreamInfo(eager=False, p_success=0),
        't-cfree': StreamInfo(eager=False, negate=True),
        'distance': FunctionInfo(opt_fn=lambda q1, q2: MOVE_COST),
        'gurobi-cfree': StreamInfo(eager=False, negate=True),
    }


def _idtmp():
    run = importlib.import_module("examples.continuous_tamp.idtmp.run")
    prims = importlib.import_module("examples.continuous_tamp.primitives")
    return run.pddlstream_from_tamp(prims.tight())


def _idtmp_info():
    from examples.continuous_tamp.primitives import MOVE_COST
    from pddlstream.language.function import FunctionInfo
    from pddlstream.language.stream import StreamInfo
    return {'t-region': StreamInfo(eager=False, p_success=0),  # examples/continuous_tamp/idtmp/run.py main()
            'distance': FunctionInfo(opt_fn=lambda q1, q2: MOVE_COST)}


def _discrete(module: str, problem: str):
    def build():
        m = importlib.import_module(module)
        return m.pddlstream_from_tamp(getattr(m, problem)())
    return build


def _shift_info():
    from pddlstream.language.stream import StreamInfo
    return {'test-cfree': StreamInfo(negate=True)}  # examples/discrete_tamp/run.py main()


def _call(module: str, fn: str, *args):
    return lambda: getattr(importlib.import_module(module), fn)(*args)


def _motion():
    run = importlib.import_module("examples.motion.run")
    viewer = importlib.import_module("examples.motion.viewer")
    obstacles = [viewer.create_box((.5, .5), (.2, .2))]  # examples/motion/run.py main()
    regions = {'env': viewer.create_box((.5, .5), (1, 1)), 'green': viewer.create_box((.8, .8), (.4, .4))}
    problem, _samples, _roadmap = run.create_problem('green', obstacles, regions, max_distance=0.25)
    return problem


def _cashpoint_info():
    from pddlstream.language.stream import PartialInputs, StreamInfo
    return {'t-ge': StreamInfo(eager=True),  # examples/cashpoint/run.py solve_pddlstream()
            'withdraw': StreamInfo(opt_gen_fn=PartialInputs(unique=True))}


def _counting_info():
    from pddlstream.language.stream import StreamInfo
    return {'increment': StreamInfo(p_success=0.01, overhead=1),  # examples/advanced/counting/run.py main()
            'decrement': StreamInfo(p_success=1, overhead=1)}


def _defer_info():
    from pddlstream.language.external import defer_unique
    from pddlstream.language.stream import StreamInfo
    return {'motion': StreamInfo(defer_fn=defer_unique)}  # examples/advanced/defer/run.py main(defer=True)


def _exogenous_info():
    from pddlstream.language.stream import StreamInfo
    return {'motion': StreamInfo(defer=True)}  # examples/advanced/exogenous/run.py main()


def _wild_info():
    from pddlstream.language.stream import StreamInfo
    return {'increment': StreamInfo(p_success=0.01, overhead=1),  # examples/advanced/wild/run.py main()
            'decrement': StreamInfo(p_success=1, overhead=1)}


# name, problem builder, stream_info builder (None: main() passes none)
CASES = [
    *[(f"continuous_tamp/{v}", _ctamp(v), _ctamp_info) for v in ("tight", "blocked", "mirror", "cook", "dual")],
    ("continuous_tamp/idtmp", _idtmp, _idtmp_info),
    ("discrete_tamp/shift_one", _discrete("examples.discrete_tamp.run", "get_shift_one_problem"), _shift_info),
    ("discrete_tamp/shift_all", _discrete("examples.discrete_tamp.run", "get_shift_all_problem"), _shift_info),
    ("discrete_tamp/push", _discrete("examples.discrete_tamp.push.run", "get_shift_one_problem"), None),
    ("cashpoint", _call("examples.cashpoint.run", "get_problem", False), _cashpoint_info),
    ("motion", _motion, None),
    ("blocksworld", _call("examples.blocksworld.run", "get_problem"), None),
    ("blocksworld_derived", _call("examples.blocksworld.run_derived", "get_problem"), None),
    ("adl", _call("examples.advanced.adl.run", "get_problem1"), None),
    ("storage", _call("examples.advanced.storage", "get_problem1"), None),
    ("counting", _call("examples.advanced.counting.run", "get_problem1"), _counting_info),
    ("wild", _call("examples.advanced.wild.run", "get_problem"), _wild_info),
    ("fluent", _call("examples.advanced.fluent.run", "get_pddlstream_problem"), None),
    ("defer", _call("examples.advanced.defer.run", "get_pddlstream"), _defer_info),
    ("exogenous", _call("examples.advanced.exogenous.run", "pddlstream_from_belief"), _exogenous_info),
]


def _stream_info(problem, make_info, dropped: list[str], name: str) -> dict:
    if make_info is None:
        return {}
    try:
        info = make_info()
    except TypeError as exc:  # the checkout's StreamInfo does not take what the example's main() passes
        dropped.append(f"{name}: its main()'s stream_info cannot be built with this checkout ({exc}); run without")
        return {}
    declared = {s.name for s in parse_stream_files(problem[2]).streams}
    stale = sorted(k for k in info if k.lower() not in declared)
    if stale:
        dropped.append(f"{name}: stream_info keys naming no stream dropped: {', '.join(stale)}")
    return {k: v for k, v in info.items() if k.lower() in declared}


def _cell(times: list[float], reason: str, invalid: str) -> str:
    text = f"{statistics.median(times):.2f}" if not reason else reason
    return ("! " + text + f" ({invalid})") if invalid else text


def run_case(name, build, make_info, args, dropped: list[str], failures: dict,
             planners: PlannerPool) -> dict[str, tuple[str, float | None]]:
    cells: dict[str, tuple[str, float | None]] = {}
    for alg in ALGORITHMS:
        times: list[float] = []
        reason = invalid = ""
        for _ in range(args.repeats):
            try:
                problem = build()
                info = _stream_info(problem, make_info, dropped if alg == ALGORITHMS[0] and not times else [], name)
                t0 = time.perf_counter()
                s = solve(problem, algorithm=alg, max_time=args.max_time, stream_info=info, planners=planners)
                times.append(time.perf_counter() - t0)
            except Exception as exc:
                reason = f"error: {type(exc).__name__}"
                failures[(name, alg)] = f"{type(exc).__name__}: {exc}"
                if args.verbose:
                    traceback.print_exc()
                break
            if not s.solved:
                reason = s.reason
                break  # a repeat of a timeout or give-up says nothing new
            r = replay(problem, s.plan, s.certificate)
            if not r.valid:
                invalid = r.message
                failures[(name, alg)] = f"invalid plan: {r.message}; plan={s.plan}"[:600]
                break
        median = statistics.median(times) if times and not reason else None
        cells[alg] = (_cell(times, reason, invalid), None if invalid else median)
    return cells


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pddlstream", default=os.environ.get("PDDLSTREAM_DIR", "/work/peer/pddlstream"),
                    help="a checkout of caelan/pddlstream (default: $PDDLSTREAM_DIR or /work/peer/pddlstream)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-time", type=float, default=60.0)
    ap.add_argument("--only", default=None, help="run only examples whose name contains this")
    ap.add_argument("--verbose", action="store_true", help="print tracebacks of errors")
    ap.add_argument("--no-record", action="store_true", help="do not append to benchmarks/RESULTS.md")
    args = ap.parse_args()
    peer = Path(args.pddlstream)
    if not (peer / "examples").is_dir() or not (peer / "pddlstream").is_dir():
        print(f"no PDDLStream checkout at {peer} (needs its examples/ and pddlstream/ packages); "
              "give --pddlstream DIR or set PDDLSTREAM_DIR", file=sys.stderr)
        return 2
    sys.path.insert(0, str(peer))
    with PlannerPool() as planners:  # one warm planner for every solve, stopped at the end
        return _run(args, peer, planners)


def _run(args: argparse.Namespace, peer: Path, planners: PlannerPool) -> int:
    solve(_call("examples.blocksworld.run", "get_problem")(), algorithm="focused", max_time=60, planners=planners)
    header = "| example | " + " | ".join(ALGORITHMS) + " | PDDLStream ADAPTIVE (quoted) | adaptive / quoted |"
    lines = [header, "| --- |" + " ---: |" * (len(ALGORITHMS) + 2)]
    print(header, flush=True)
    dropped: list[str] = []
    failures: dict = {}
    ratios = []
    for name, build, make_info in CASES:
        if args.only and args.only not in name:
            continue
        cells = run_case(name, build, make_info, args, dropped, failures, planners)
        quoted = QUOTED_ADAPTIVE.get(name)
        ours = cells.get("adaptive", ("", None))[1]
        ratio = f"{ours / quoted:.1f}x" if quoted and ours else ""
        if quoted and ours:
            ratios.append(ours / quoted)
        q = f"{quoted:.2f}" if quoted else (SMALL_QUOTED if name in _SMALL else "")
        line = f"| {name} | " + " | ".join(cells[a][0] for a in ALGORITHMS) + f" | {q} | {ratio} |"
        lines.append(line)
        print(line, flush=True)
    if ratios:
        gm = math.exp(sum(math.log(r) for r in ratios) / len(ratios))
        lines.append(f"\nGeometric mean of adaptive / quoted over the {len(ratios)} examples with a quoted time "
                     f"that ADAPTIVE solved validly: {gm:.1f}x (against the issue's quoted numbers, not side by side).")
    notes = sorted(set(dropped)) + [f"{n} / {a}: {m}" for (n, a), m in sorted(failures.items())]
    table = "\n".join(lines) + ("\n\n" + "\n".join(f"- {n}" for n in notes) if notes else "")
    print(table.split("\n", len(lines))[-1] if notes else "", flush=True)
    if not args.no_record:
        append_results(f"\n## PDDLStream's own examples through llmtamp.solve: seconds, median of {args.repeats} "
                       f"({utc_stamp()})\n\nMachine: {machine()}  \nCommand: `{command_line()}`  \n"
                       f"PDDLStream tree: {peer} (reconstructed from stored files, see the issue-16 note); `!` = plan "
                       "rejected by the independent replay. The PDDLStream column is quoted from issue 16 (the "
                       f"filer's run), not measured side by side.\n\n{table}\n")
    return 0


_SMALL = {"blocksworld", "blocksworld_derived", "adl", "storage", "counting", "wild"}

if __name__ == "__main__":
    sys.exit(main())
