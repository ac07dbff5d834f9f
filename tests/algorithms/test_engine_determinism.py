"""Same seed => same plan and counters (times aside), across processes with different hash seeds.

Each run happens in a fresh interpreter with its own PYTHONHASHSEED, so any dependence on set or dict-of-set
iteration order (object names, instance order, stream-plan order) shows up as a difference.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"

SCRIPT = r"""
import json
from llmtamp import solve
from llmtamp.examples import blocksworld, pick_place_1d

runs = {}
for alg in ("adaptive", "bilevel", "focused", "incremental"):
    # adaptive's search/sample balance is counted in deterministic work units, so even its default
    # time-sharing must repeat exactly
    opts = {}
    for name, problem, info in (("1d-3", pick_place_1d.make_problem(3, seed=7), pick_place_1d.STREAM_INFO),
                                ("bw-3", blocksworld.make_problem(3), None),
                                ("infeasible", blocksworld.make_infeasible(3), None)):
        s = solve(problem, algorithm=alg, max_time=60, seed=7, stream_info=info, **opts)
        stats = {k: v for k, v in s.stats.items() if not k.endswith("_s")}
        runs[f"{alg}/{name}"] = {"reason": s.reason, "plan": repr(s.plan), "cost": s.cost, "stats": stats,
                                 "certificate": repr(s.certificate)}
    if alg != "incremental":  # the reference's stream order (the paper profile's) repeats exactly too
        s = solve(pick_place_1d.make_problem(3, seed=7), algorithm=alg, max_time=60, seed=7,
                  stream_info=pick_place_1d.STREAM_INFO, stream_order="ratio")
        runs[f"{alg}/1d-3/ratio"] = {"reason": s.reason, "plan": repr(s.plan), "cost": s.cost,
                                     "stats": {k: v for k, v in s.stats.items() if not k.endswith("_s")}}
print(json.dumps(runs, sort_keys=True))
"""


def _run(hash_seed: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(SRC), "PYTHONHASHSEED": hash_seed}
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_same_seed_same_plan_and_counters_under_different_hash_seeds():
    a, b = _run("1"), _run("4242")
    assert a.keys() == b.keys()
    differing = {k: (a[k], b[k]) for k in a if a[k] != b[k]}
    assert not differing, json.dumps(differing, indent=1)[:4000]
    assert a["bilevel/1d-3"]["reason"] == "solved" and a["incremental/infeasible"]["reason"] == "gave_up"
