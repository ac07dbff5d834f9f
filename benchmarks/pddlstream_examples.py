"""PDDLStream's own pure-Python examples, run unchanged through llmtamp's public API with every algorithm.

For each example the harness imports the example's module from a PDDLStream checkout, calls the example's own
problem-building function (its `PDDLProblem`: domain, constant_map, stream files, stream_map, init, goal) and
builds a stream_info with PDDLStream's own StreamInfo/FunctionInfo classes. It hands both to `llmtamp.solve`
(60 s limit, median of 3) and checks every plan by an independent replay in the example's own semantics
(benchmarks/pddlstream_replay.py: stream facts re-derived by calling the example's stream functions, tests decided
by calling its tests, then PDDL simulation; timed apart from the solve and bounded by --check-time). A cell is the
median seconds, or the reason there is no plan; `!` marks a plan the replay rejects.

Two settings (`--settings harness,main` runs both, interleaved, a row each):
* `harness` (default): CASES' stream_info and the solve options of MAIN_OPTIONS (`--no-main-options` leaves them
  out), the same on both sides;
* `main`: each example's own main() at the checkout's commit (OWN_MAIN: its stream_info, planner, effort weights,
  ...). PDDLStream gets all of it; llmtamp the keywords it takes (those it does not are listed under the table),
  and the stream_info verbatim (defer_fn included, replan_actions taken as engine.replan_actions).

Keys of an example's stream_info that name no stream of its stream files (stale entries PDDLStream ignores,
e.g. continuous_tamp's 'distance') are dropped and listed under the table.

    PYTHONPATH=src python benchmarks/pddlstream_examples.py [--pddlstream DIR] [--only NAME[,NAME...]] [--repeats 3]
        [--max-time 60] [--check-time 60] [--algorithms adaptive,bilevel] [--settings harness,main]
        [--no-main-options] [--fresh] [--no-record] [--peer [--peer-pddlstream DIR2] [--peer-preload FILE]]

DIR (default: $PDDLSTREAM_DIR, else /work/peer/pddlstream-git) is a git checkout of caelan/pddlstream with its
downward submodule built (benchmarks/PDDLSTREAM_CHECKOUT.md names the commit and the build command): its
`examples` and `pddlstream` packages are imported from it, unchanged. Without it the harness says so and exits 2.
Without --fresh, llmtamp's solves run in this process on one warm `llmtamp.PlannerPool`; with it each runs in a
fresh process of benchmarks/pddlstream_peer.py (imports, one untimed warm-up solve, then the timed solve).

`--peer` (implies --fresh) also runs PDDLStream's own ADAPTIVE side by side: for every example, setting and
repeat, right after llmtamp's ADAPTIVE solve, one fresh process of benchmarks/pddlstream_peer.py solves the same
problem under the same setting with PDDLStream's `solve(..., algorithm='adaptive')` from DIR2 (default:
$PDDLSTREAM_PEER_DIR, else DIR), which needs PDDLStream's algorithms and its Fast Downward
(DIR2/downward/builds/release/bin/{downward,translate}); FILE (default: $PDDLSTREAM_PEER_PRELOAD) is an optional
Python file the peer process runs before importing PDDLStream. Both sides are timed the same way:
time.perf_counter around the one solve call, inside its process, after imports, problem building and one untimed
warm-up solve. Without a usable DIR2 the harness says why and exits 2. The table then gains PDDLStream's median
and the ratio llmtamp / PDDLStream.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import math
import os
import statistics
import subprocess
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from harness import append_results, command_line, machine, utc_stamp  # noqa: E402
from pddlstream_peer import fd_problem, parse_peer_output  # noqa: E402
from pddlstream_replay import ReplayUnsupported, replay  # noqa: E402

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


# Names numpy 2 removed that examples of the checkout use as numpy 1 had them (motion/run.py: np.product;
# discrete_belief/dist.py, also imported by table_belief: `from numpy import mat`). Restored as aliases in the
# processes that import the examples, so the checkout's files run unchanged on this interpreter's numpy.
NUMPY_ALIASES = {"product": "prod", "mat": "asmatrix"}


def restore_numpy_aliases() -> list[str]:
    """Give numpy back the NUMPY_ALIASES it lacks; the names restored."""
    import numpy

    restored = []
    for old, new in NUMPY_ALIASES.items():
        try:
            getattr(numpy, old)
        except AttributeError:
            setattr(numpy, old, getattr(numpy, new))
            restored.append(f"numpy.{old} = numpy.{new}")
    return restored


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


def _discrete(module: str, problem: str, problem_module: str | None = None):
    """`module`'s pddlstream_from_tamp of the TAMP problem `problem` (a function of `problem_module`, default the
    same module) builds."""
    def build():
        m = importlib.import_module(module)
        return m.pddlstream_from_tamp(getattr(importlib.import_module(problem_module or module), problem)())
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


def _cashpoint(optimize: bool):
    """examples/cashpoint/run.py get_problem(optimize): it builds its Gurobi optimizer for the stream map even for
    the stream.pddl variant, whose stream file never names it; without gurobipy that raises ImportError. For the
    stream.pddl variant the optimizer is replaced, while building only, by a function that says why it cannot run
    (it is never called: no stream of stream.pddl is `gurobi`). For optimizer.pddl (`:optimizer gurobi`) it is
    replaced by benchmarks/cashpoint_highs.py's create_optimizer: the example's model (integer cash variables,
    ge/withdraw constraints, withdrawcost objective) written by us for HiGHS (scipy), the same object on both
    sides; nothing else of the example changes."""
    def build():
        run = importlib.import_module("examples.cashpoint.run")
        if optimize:
            from cashpoint_highs import create_optimizer
            replacement = create_optimizer
        elif importlib.util.find_spec("gurobipy") is not None:
            return run.get_problem(optimize)
        else:
            replacement = lambda *args, **kwargs: _no_gurobi  # noqa: E731
        original = run.create_optimizer
        run.create_optimizer = replacement
        try:
            return run.get_problem(optimize)
        finally:
            run.create_optimizer = original
    return build


def _no_gurobi(*args, **kwargs):
    raise RuntimeError("cashpoint's Gurobi optimizer is not installed here (the stream.pddl variant never calls it)")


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


def _multi_cost_parts():
    """examples/advanced/multi_cost.py builds its problem and stream_info inside main(); the same calls here."""
    m = importlib.import_module("examples.advanced.multi_cost")
    from pddlstream.language.constants import And, Output, PDDLProblem
    from pddlstream.language.function import FunctionInfo, add_opt_function
    from pddlstream.language.generator import from_gen
    from pddlstream.language.stream import StreamInfo
    from pddlstream.utils import inf_generator
    stream_map = {'sample-control': from_gen(Output(i) for i in inf_generator()), 'Cost': m.cost_fn,
                  'Sum': lambda *xs: sum(m.cost_fn(x) for x in xs)}
    info = {'sample-control': StreamInfo(opt_gen_fn=None), 'Cost': FunctionInfo(opt_fn=m.cost_fn)}
    stream_map, info = add_opt_function(name='Cost', base_fn=m.harmonic, stream_map=stream_map, stream_info=info,
                                        constant=m.COST_CONSTANT, coefficient=1.)
    return PDDLProblem(m.DOMAIN_PDDL, {}, m.STREAM_PDDL, stream_map, [], And(('Goal',))), info


def _discrete_belief():
    run = importlib.import_module("examples.discrete_belief.run")
    # main(deterministic=False, observable=False, collisions=True, focused=True)
    return run.to_pddlstream(run.get_belief_problem(False, False), True)


def _discrete_belief_info():
    from examples.discrete_belief.run import get_look_cost_fn, get_opt_move_fn, get_opt_obs_fn, ge_fn, move_cost_fn
    from pddlstream.language.function import FunctionInfo
    from pddlstream.language.generator import from_fn, from_test
    from pddlstream.language.stream import StreamInfo
    return {  # examples/discrete_belief/run.py main(focused=True, factor=True)
        'GE': StreamInfo(from_test(ge_fn), eager=False),
        'prob-after-move': StreamInfo(from_fn(get_opt_move_fn(factor=True))),
        'MoveCost': FunctionInfo(move_cost_fn),
        'prob-after-look': StreamInfo(from_fn(get_opt_obs_fn(factor=True))),
        'LookCost': FunctionInfo(get_look_cost_fn(p_look_fp=0, p_look_fn=0)),
    }


def _table_belief():
    run = importlib.import_module("examples.table_belief.run")
    dist = importlib.import_module("examples.discrete_belief.dist")
    # examples/table_belief/run.py main(): get_room_belief(uniform_rooms, uniform_tables, 0.2)
    rooms, tables = dist.UniformDist(['room0', run.OTHER]), dist.UniformDist(['table0', 'table1', run.OTHER])
    return run.pddlstream_from_belief(run.get_room_belief(rooms, tables, 0.2))


def _temporal_info():
    from pddlstream.language.function import FunctionInfo
    from pddlstream.language.stream import StreamInfo
    return {'add': StreamInfo(eager=True, verbose=True),  # examples/temporal/run.py main()
            'ge': StreamInfo(eager=True, verbose=False),
            'Duration': FunctionInfo(eager=True, verbose=False),
            'Difference': FunctionInfo(eager=True, verbose=False)}


# The solve options an example's main() passes that llmtamp's solve() takes (EngineSettings fields). Left out:
# complexity_step (continuous_tamp's incremental), constraints (motion's max_cost), and motion's success_cost=0
# (PDDLStream: optimise until the time limit; llmtamp's success_cost must be > 0). initial_complexity reaches only
# ADAPTIVE and BILEVEL.
_TAMP_OPTIONS = {"unit_efforts": False, "effort_weight": 0}  # continuous_tamp's main(): its focused branch
MAIN_OPTIONS: dict[str, dict] = {
    "cashpoint": {"initial_complexity": 3},  # examples/cashpoint/run.py solve_pddlstream()
    "blocksworld": {"unit_costs": True},  # examples/blocksworld/run.py main()
    "blocksworld_derived": {"unit_costs": True},  # examples/blocksworld/run_derived.py main()
    "adl": {"unit_costs": True},  # examples/advanced/adl/run.py main()
    "exogenous": {"unit_costs": True},  # examples/advanced/exogenous/run.py main(unit_costs=True)
    **{f"continuous_tamp/{v}": _TAMP_OPTIONS for v in ("tight", "blocked", "mirror", "cook", "dual", "idtmp")},
    "counting": {"effort_weight": 1}, "wild": {"effort_weight": 1},
    "cashpoint/optimizer": {"initial_complexity": 3},  # examples/cashpoint/run.py solve_pddlstream()
    # Nothing passed: temporal's main() gives initial_complexity=INF (PDDLStream: no complexity limit from the
    # start; llmtamp's is an integer, solve() refuses inf with a ConfigError naming it) and effort_weight=None (the
    # default); multi_cost's main() gives max_time=1 and success_cost=INF (the default); discrete_belief's main()
    # gives success_cost=0 (as motion's: not > 0), max_time=30 and set_cost_scale(1e3) (PDDLStream's integer cost
    # rounding for Fast Downward); table_belief's main() gives only unit_costs=args.unit (False, the default).
}

# Each example's own main() at caelan/pddlstream 2c7d6f5 (benchmarks/PDDLSTREAM_CHECKOUT.md): the stream_info it
# builds and the solve keywords it passes, for `--settings main`. PDDLStream gets them all; llmtamp gets those that
# are EngineSettings fields with a value it takes (own_llmtamp_options), and the same stream_info. On both sides:
# max_time is the harness's --max-time (multi_cost's main() gives 1 s, discrete_belief's 30 s), and success_cost=0 (motion, discrete_belief: PDDLStream optimises
# until the time limit, so its time would be the limit) is left out; debug/verbose/visualize are output only.
def _own_ctamp_info():
    from examples.continuous_tamp.primitives import MOVE_COST
    from pddlstream.language.external import defer_shared, get_defer_all_unbound, get_defer_any_unbound
    from pddlstream.language.function import FunctionInfo
    from pddlstream.language.stream import StreamInfo
    return {  # examples/continuous_tamp/run.py main()
        's-region': StreamInfo(defer_fn=defer_shared), 's-grasp': StreamInfo(defer_fn=defer_shared),
        's-ik': StreamInfo(defer_fn=get_defer_all_unbound(inputs='?g')),
        's-motion': StreamInfo(defer_fn=get_defer_any_unbound()),
        't-cfree': StreamInfo(defer_fn=get_defer_any_unbound(), eager=False, verbose=False),
        't-region': StreamInfo(eager=True, p_success=0),
        'dist': FunctionInfo(eager=False, defer_fn=get_defer_any_unbound(), opt_fn=lambda q1, q2: MOVE_COST),
        'gurobi-cfree': StreamInfo(eager=False, negate=True),
    }


def _own_ctamp_options():
    from pddlstream.algorithms.constraints import PlanConstraints
    from pddlstream.algorithms.downward import get_cost_scale
    return {"constraints": PlanConstraints(exact=True), "planner": "max-astar", "max_planner_time": 10,
            "unit_efforts": True, "effort_weight": 1. / get_cost_scale(), "search_sample_ratio": 1}


def _own_defer_info():
    from pddlstream.language.external import defer_unique
    from pddlstream.language.stream import StreamInfo
    return {'motion': StreamInfo(defer_fn=defer_unique)}  # examples/advanced/defer/run.py main(defer=True)


def _own_exogenous_info():
    from pddlstream.language.external import never_defer
    from pddlstream.language.stream import StreamInfo
    return {'motion': StreamInfo(defer_fn=never_defer)}  # examples/advanced/exogenous/run.py main(defer=False)


def _own_motion_options():
    from pddlstream.algorithms.constraints import PlanConstraints
    return {"constraints": PlanConstraints(max_cost=1.25)}  # examples/motion/run.py main() (solve_incremental)


def _fixed(**options):
    return lambda: options


# name -> (stream_info builder or None, solve keywords builder); an example absent here: main() passes nothing
OWN_MAIN: dict[str, tuple] = {
    **{f"continuous_tamp/{v}": (_own_ctamp_info, _own_ctamp_options)
       for v in ("tight", "blocked", "mirror", "cook", "dual")},
    "continuous_tamp/idtmp": (_idtmp_info, _fixed(planner="max-astar", max_planner_time=10, unit_efforts=False,
                                                  effort_weight=0)),
    "cashpoint": (_cashpoint_info, _fixed(planner="max-astar", initial_complexity=3)),
    "cashpoint/optimizer": (_cashpoint_info, _fixed(planner="max-astar", initial_complexity=3)),
    "motion": (None, _own_motion_options),
    "blocksworld": (None, _fixed(planner="lmcut-astar")),  # solve_pddlstream()
    "blocksworld_derived": (None, _fixed(unit_costs=True)),  # solve_pddlstream(): solve_incremental
    "storage": (None, _fixed(planner="ff-wastar1")),
    "counting": (_counting_info, _fixed(planner="max-astar", effort_weight=1)),
    "wild": (_wild_info, _fixed(planner="max-astar", effort_weight=1)),
    "defer": (_own_defer_info, _fixed(replan_actions={'pick'})),
    "exogenous": (_own_exogenous_info, _fixed(planner="max-astar")),
    "multi_cost": (lambda: _multi_cost_parts()[1], _fixed(planner="max-astar")),
    "discrete_belief": (_discrete_belief_info, _fixed(planner="ff-wastar1")),
    "table_belief": (None, _fixed(planner="max-astar")),
    "temporal": (_temporal_info, _fixed(planner="dijkstra", initial_complexity=math.inf, effort_weight=None)),
}
SETTINGS = ("harness", "main")


def own_llmtamp_options(options: dict) -> tuple[dict, list[str]]:
    """The keywords of an example's main() that llmtamp's solve takes, and the names of those it does not."""
    import dataclasses

    from llmtamp.settings.engine import EngineSettings

    fields = {f.name for f in dataclasses.fields(EngineSettings)}
    kept = {k: v for k, v in options.items() if k in fields and not (isinstance(v, float) and math.isinf(v))}
    return kept, sorted(set(options) - set(kept))


def settings_for(name: str, setting: str, make_info, side: str, no_main_options: bool = False):
    """(stream_info builder, solve keywords, notes) of example `name` under `setting` for `side` ('llmtamp' or
    'pddlstream'): the harness's (CASES' info and MAIN_OPTIONS, the same on both sides) or its main()'s (OWN_MAIN)."""
    if setting == "harness":
        return make_info, ({} if no_main_options else dict(MAIN_OPTIONS.get(name, {}))), []
    own_info, own_options = OWN_MAIN.get(name, (None, _fixed()))
    options = dict(own_options())
    if side == "pddlstream":
        return own_info, options, []
    kept, left = own_llmtamp_options(options)
    return own_info, kept, ([f"{name} (main settings): llmtamp does not take {', '.join(left)}"] if left else [])


# examples whose build replaces a part of the example (on both sides), said under the table
SWAPPED = {
    "cashpoint/optimizer": "the example's Gurobi procedure (examples/cashpoint/optimizer.py, gurobipy) is swapped for "
                           "benchmarks/cashpoint_highs.py, the same model written by us for HiGHS (scipy.optimize.milp), "
                           "given to both sides",
}

# name, problem builder, stream_info builder (None: main() passes none)
CASES = [
    *[(f"continuous_tamp/{v}", _ctamp(v), _ctamp_info) for v in ("tight", "blocked", "mirror", "cook", "dual")],
    ("continuous_tamp/idtmp", _idtmp, _idtmp_info),
    ("discrete_tamp/shift_one", _discrete("examples.discrete_tamp.run", "get_shift_one_problem"), _shift_info),
    ("discrete_tamp/shift_all", _discrete("examples.discrete_tamp.run", "get_shift_all_problem",
                                                      "examples.discrete_tamp.primitives"), _shift_info),
    ("discrete_tamp/push", _discrete("examples.discrete_tamp.push.run", "get_shift_one_problem"), None),
    ("cashpoint", _cashpoint(False), _cashpoint_info),
    # examples/cashpoint/run.py solve_pddlstream(): get_problem(optimize=True), its optimizer.pddl (:optimizer gurobi)
    # with the Gurobi procedure swapped for our HiGHS one (benchmarks/cashpoint_highs.py, on both sides); the replay
    # checks the optimizer's claimed facts by calling that procedure on them
    ("cashpoint/optimizer", _cashpoint(True), _cashpoint_info),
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
    ("multi_cost", lambda: _multi_cost_parts()[0], lambda: _multi_cost_parts()[1]),
    ("discrete_belief", _discrete_belief, _discrete_belief_info),
    ("table_belief", _table_belief, None),
    ("temporal", _call("examples.temporal.run", "create_problem"), _temporal_info),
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


class _Series:
    """The repeats of one cell: seconds of the solves, the reason there is no plan, the replay's rejection, and
    the seconds each replay took (timed apart from the solve)."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.checks: list[float] = []
        self.reason = ""
        self.invalid = ""

    @property
    def done(self) -> bool:  # a repeat of a timeout, give-up or rejected plan says nothing new
        return bool(self.reason or self.invalid)

    def cell(self) -> tuple[str, float | None]:
        median = statistics.median(self.times) if self.times and not self.reason else None
        return _cell(self.times, self.reason, self.invalid), None if self.invalid else median


def run_case(name, build, make_info, args, dropped: list[str], failures: dict,
             planners: PlannerPool) -> dict[tuple[str, str], _Series]:
    """Series of one example, keyed (settings, algorithm) and, with --peer, (settings, "peer") for PDDLStream's own
    ADAPTIVE. Repeat by repeat, every algorithm under every setting, PDDLStream's solve right after llmtamp's
    ADAPTIVE one: interleaved, so that a change of the machine's load reaches both sides alike."""
    series = {(st, col): _Series() for st in args.settings
              for col in args.algorithms + (["peer"] if args.peer else [])}
    for _ in range(args.repeats):
        for alg in args.algorithms:
            for setting in args.settings:
                ours = series[(setting, alg)]
                if not ours.done:
                    _ours(name, build, make_info, alg, setting, args, dropped, failures, planners, ours)
                theirs = series.get((setting, "peer"))
                if theirs is not None and alg == "adaptive" and not theirs.done:
                    _fresh("pddlstream", name, alg, setting, args, dropped, failures, theirs)
        if all(x.done for x in series.values()):
            break
    return series


def _cell(times: list[float], reason: str, invalid: str) -> str:
    text = f"{statistics.median(times):.2f}" if not reason else reason
    return ("! " + text + f" ({invalid})") if invalid else text


def _ours(name, build, make_info, alg, setting, args, dropped: list[str], failures: dict, planners: PlannerPool,
          out: _Series) -> None:
    """One llmtamp solve: in a fresh process (--fresh, implied by --peer) or in this one on its warm pool."""
    if args.fresh:
        _fresh("llmtamp", name, alg, setting, args, dropped, failures, out)
        return
    key = (f"{name} [{setting}]" if len(args.settings) > 1 else name, alg)
    try:
        make_info, options, notes = settings_for(name, setting, make_info, "llmtamp", args.no_main_options)
        dropped += notes
        problem = build()
        info = _stream_info(problem, make_info, dropped, name)
        t0 = time.perf_counter()
        s = solve(problem, algorithm=alg, max_time=args.max_time, stream_info=info, planners=planners, **options)
        out.times.append(time.perf_counter() - t0)
    except Exception as exc:
        failures[key] = f"{type(exc).__name__}: {exc}"
        if args.verbose:
            traceback.print_exc()
        out.reason = f"error: {type(exc).__name__}"
        return
    if not s.solved:
        out.reason = s.reason
        return
    t0 = time.perf_counter()
    try:
        r = replay(problem, s.plan, s.certificate, deadline=time.monotonic() + args.check_time)
    except ReplayUnsupported as exc:
        failures[key] = f"plan not checked: {exc}"
        return
    finally:
        out.checks.append(time.perf_counter() - t0)
    if not r.valid:
        failures[key] = f"invalid plan: {r.message}; plan={s.plan}"[:600]
        out.invalid = r.message


def peer_command(name: str, args: argparse.Namespace, side: str = "pddlstream", algorithm: str = "adaptive",
                 setting: str = "harness") -> list[str]:
    """The command line of one solve in a fresh process (benchmarks/pddlstream_peer.py) for example `name`."""
    tree = args.peer_pddlstream if side == "pddlstream" else args.pddlstream
    cmd = [sys.executable, str(ROOT / "benchmarks" / "pddlstream_peer.py"), "--pddlstream", str(tree),
           "--case", name, "--side", side, "--algorithm", algorithm, "--settings", setting,
           "--max-time", str(args.max_time), "--check-time", str(args.check_time)]
    if args.no_main_options:
        cmd.append("--no-main-options")
    if args.peer_preload and side == "pddlstream":
        cmd += ["--preload", str(args.peer_preload)]
    return cmd


def _fresh(side: str, name: str, alg: str, setting: str, args: argparse.Namespace, dropped: list[str],
           failures: dict, out: _Series) -> None:
    """One solve by `side` in its own process (benchmarks/pddlstream_peer.py), recorded in `out`."""
    who = "PDDLStream" if side == "pddlstream" else alg
    key = (f"{name} [{setting}]" if len(args.settings) > 1 else name, who)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT / "src"),
                                                                     os.environ.get("PYTHONPATH", "")]))}
    try:
        proc = subprocess.run(peer_command(name, args, side, alg, setting), capture_output=True, text=True, env=env,
                              timeout=args.max_time + args.check_time + PEER_SLACK_S)
    except subprocess.TimeoutExpired:
        out.reason = "timeout (killed)"
        return
    result = parse_peer_output(proc.stdout)
    if result is None:
        failures[key] = f"process exited {proc.returncode}: {proc.stderr.strip()[-400:]}"
        out.reason = "error: process"
        return
    dropped += [str(n) for n in result.get("notes") or []]
    if result.get("check_seconds") is not None:
        out.checks.append(float(result["check_seconds"]))
    if result.get("status") != "solved":
        status = str(result.get("status") or "no plan")
        if status.startswith("error"):
            failures[key] = status + (f"; {proc.stderr.strip()[-300:]}" if args.verbose else "")
            out.reason = ": ".join(status.split(": ")[:2])  # "error: ExceptionName" in the cell, the rest below
        else:
            out.reason = status
        return
    out.times.append(float(result["seconds"]))
    if result.get("valid") is False:
        failures[key] = f"invalid plan: {result.get('replay')}"
        out.invalid = str(result.get("replay"))
    elif result.get("valid") is None:
        failures[key] = f"plan {result.get('replay')}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pddlstream", default=os.environ.get("PDDLSTREAM_DIR", "/work/peer/pddlstream-git"),
                    help="a checkout of caelan/pddlstream (default: $PDDLSTREAM_DIR or /work/peer/pddlstream-git)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-time", type=float, default=60.0)
    ap.add_argument("--check-time", type=float, default=60.0,
                    help="seconds one replay of a plan may take (timed apart from the solve; past it: not checked)")
    ap.add_argument("--only", default=None,
                    help="run only examples whose name contains this (comma-separated: any of these)")
    ap.add_argument("--algorithms", default=",".join(ALGORITHMS),
                    help=f"comma-separated algorithms to run (default: {','.join(ALGORITHMS)})")
    ap.add_argument("--settings", default="harness",
                    help="comma-separated: harness (CASES' stream_info and MAIN_OPTIONS, the same on both sides), "
                         "main (each example's own main() at the checkout's commit, OWN_MAIN); several: "
                         "interleaved, a row each")
    ap.add_argument("--verbose", action="store_true", help="print tracebacks of errors")
    ap.add_argument("--no-main-options", action="store_true",
                    help="harness settings: leave out the solve options of MAIN_OPTIONS (initial_complexity, "
                         "unit_costs, unit_efforts, effort_weight)")
    ap.add_argument("--no-record", action="store_true", help="do not append to benchmarks/RESULTS.md")
    ap.add_argument("--fresh", action="store_true",
                    help="every llmtamp solve in a fresh process of its own, as PDDLStream's (implied by --peer)")
    ap.add_argument("--peer", action="store_true",
                    help="also time PDDLStream's own ADAPTIVE side by side (one process per solve)")
    ap.add_argument("--peer-pddlstream", default=os.environ.get("PDDLSTREAM_PEER_DIR"),
                    help="the PDDLStream tree with its algorithms and Fast Downward for --peer "
                         "(default: $PDDLSTREAM_PEER_DIR, else --pddlstream)")
    ap.add_argument("--peer-preload", default=os.environ.get("PDDLSTREAM_PEER_PRELOAD"),
                    help="a Python file the peer process runs before importing PDDLStream "
                         "(default: $PDDLSTREAM_PEER_PRELOAD)")
    args = ap.parse_args(argv)
    args.algorithms = [a.strip().lower() for a in args.algorithms.split(",") if a.strip()]
    unknown = [a for a in args.algorithms if a not in ALGORITHMS]
    if unknown or not args.algorithms:
        ap.error(f"--algorithms: unknown {', '.join(unknown) or '(none given)'}; choose from {', '.join(ALGORITHMS)}")
    args.settings = [x.strip().lower() for x in args.settings.split(",") if x.strip()]
    if not args.settings or any(x not in SETTINGS for x in args.settings):
        ap.error(f"--settings: choose from {', '.join(SETTINGS)} (comma-separated)")
    args.fresh = args.fresh or args.peer
    peer = Path(args.pddlstream)
    if not (peer / "examples").is_dir() or not (peer / "pddlstream").is_dir():
        print(f"no PDDLStream checkout at {peer} (needs its examples/ and pddlstream/ packages); "
              "give --pddlstream DIR or set PDDLSTREAM_DIR", file=sys.stderr)
        return 2
    if args.peer:
        args.peer_pddlstream = Path(args.peer_pddlstream or peer)
        why = fd_problem(args.peer_pddlstream)
        if "adaptive" not in args.algorithms:
            why = "--peer compares ADAPTIVE: include adaptive in --algorithms"
        elif why is None and args.peer_preload and not Path(args.peer_preload).is_file():
            why = f"no preload file {args.peer_preload}"
        if why:
            print(f"--peer: cannot run PDDLStream side by side: {why}", file=sys.stderr)
            return 2
    sys.path.insert(0, str(peer))
    args.numpy_aliases = restore_numpy_aliases()
    with PlannerPool() as planners:  # one warm planner for every solve, stopped at the end
        return _run(args, peer, planners)


def _run(args: argparse.Namespace, peer: Path, planners: PlannerPool) -> int:
    if not args.fresh:
        solve(_call("examples.blocksworld.run", "get_problem")(), algorithm="focused", max_time=60, planners=planners)
    several = len(args.settings) > 1
    extra = (["PDDLStream ADAPTIVE (side by side)", "adaptive / PDDLStream"] if args.peer
             else ["PDDLStream ADAPTIVE (quoted)", "adaptive / quoted"])
    header = ("| example | " + ("settings | " if several else "") + " | ".join(args.algorithms + extra)
              + " | replay s (max) |")
    lines = [header, "| --- |" + (" --- |" if several else "") + " ---: |" * (len(args.algorithms) + len(extra) + 1)]
    print(header, flush=True)
    dropped: list[str] = []
    failures: dict = {}
    ratios: dict[str, list[float]] = {st: [] for st in args.settings}
    for name, build, make_info in CASES:
        if not _selected(name, args.only):
            continue
        series = run_case(name, build, make_info, args, dropped, failures, planners)
        for setting in args.settings:
            cells = {col: x.cell() for (st, col), x in series.items() if st == setting}
            quoted = QUOTED_ADAPTIVE.get(name)
            ours = cells.get("adaptive", ("", None))[1]
            if args.peer:
                theirs = cells["peer"][1]
                ratio = f"{ours / theirs:.2f}x" if theirs and ours else ""
                tail = [cells["peer"][0], ratio]
            else:
                theirs = quoted if setting == "harness" else None
                ratio = f"{ours / theirs:.1f}x" if theirs and ours else ""
                tail = [f"{quoted:.2f}" if quoted else (SMALL_QUOTED if name in _SMALL else ""), ratio]
            if theirs and ours:
                ratios[setting].append(ours / theirs)
            checks = [c for (st, _), x in series.items() if st == setting for c in x.checks]
            check = f"{max(checks):.2f}" if checks else ""
            line = (f"| {name} | " + (f"{setting} | " if several else "")
                    + " | ".join([cells[a][0] for a in args.algorithms] + tail + [check]) + " |")
            lines.append(line)
            print(line, flush=True)
    for setting, rs in ratios.items():
        if not rs:
            continue
        gm = math.exp(sum(math.log(r) for r in rs) / len(rs))
        label = f" under the {setting} settings" if several else ""
        if args.peer:
            lines.append(f"\nGeometric mean of adaptive / PDDLStream{label} over the {len(rs)} examples both solved "
                         f"validly: {gm:.2f}x (PDDLStream's ADAPTIVE measured side by side, in this run).")
        else:
            lines.append(f"\nGeometric mean of adaptive / quoted over the {len(rs)} examples with a quoted time "
                         f"that ADAPTIVE solved validly: {gm:.1f}x (against the issue's quoted numbers, not side by "
                         "side).")
    passed = [] if args.no_main_options or "harness" not in args.settings else [
        f"{n} (harness settings): solve options: " + ", ".join(f"{k}={v}" for k, v in o.items())
        for n, o in MAIN_OPTIONS.items() if _selected(n, args.only)]
    aliases = [f"numpy aliases restored for the examples (numpy 2 removed them): {', '.join(args.numpy_aliases)}"
               ] if args.numpy_aliases else []
    swapped = [f"{n}: {why}" for n, why in SWAPPED.items() if _selected(n, args.only)]
    notes = aliases + swapped + passed + sorted(set(dropped)) + [f"{n} / {a}: {m}" for (n, a), m in sorted(failures.items())]
    table = "\n".join(lines) + ("\n\n" + "\n".join(f"- {n}" for n in notes) if notes else "")
    print(table.split("\n", len(lines))[-1] if notes else "", flush=True)
    if not args.no_record:
        where = ("each solve in a fresh process (benchmarks/pddlstream_peer.py), after its imports, problem building "
                 "and one untimed warm-up solve" if args.fresh else
                 "llmtamp's solves in this one process on one warm PlannerPool, after one untimed warm-up solve")
        if args.peer:
            how = (f"The PDDLStream column is PDDLStream's own `solve(algorithm='adaptive')` from "
                   f"{args.peer_pddlstream}, run side by side in this run, interleaved repeat by repeat with "
                   f"llmtamp's solves; {where}; both timed by time.perf_counter around the one solve call. "
                   "PDDLStream's plans are checked by the same replay.")
        else:
            how = (f"Timing: {where}. The PDDLStream column is quoted from issue 16 (the filer's run), not measured "
                   "side by side.")
        append_results(f"\n## PDDLStream's own examples through llmtamp.solve: seconds, median of {args.repeats} "
                       f"({utc_stamp()})\n\nMachine: {machine()}  \nCommand: `{command_line()}`  \n"
                       f"PDDLStream tree: {peer} ({_tree_label(peer)}); settings: {', '.join(args.settings)}; "
                       f"`!` = plan rejected by the independent replay; replay s = the longest replay of the row "
                       f"(bounded by --check-time {args.check_time:g} s, not part of the solve times). {how}\n\n"
                       f"{table}\n")
    return 0


def _tree_label(tree: Path) -> str:
    """The commit of a git checkout (and whether its tracked files are changed), or why there is none."""
    try:
        head = subprocess.run(["git", "-C", str(tree), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=30).stdout.strip()
        changed = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
                                 capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        head, changed = "", ""
    if not head:
        return "not a git checkout"
    return f"git checkout at {head}" + (", with changed tracked files" if changed else ", unchanged")


def _selected(name: str, only: str | None) -> bool:
    """Whether --only selects example `name`: no --only, or `name` contains one of its comma-separated parts."""
    return not only or any(part.strip() and part.strip() in name for part in only.split(","))


PEER_SLACK_S = 60.0  # a peer process's start-up, imports and warm-up solve, on top of --max-time

_SMALL = {"blocksworld", "blocksworld_derived", "adl", "storage", "counting", "wild"}

if __name__ == "__main__":
    sys.exit(main())
