"""The Dask executor on a real local cluster stores the same rows as the local process pool."""

import pytest

from llmtamp.experiments.spec import parse_spec
from llmtamp.experiments.store import ResultsStore
from llmtamp.experiments.sweep import run_sweep

pytest.importorskip("distributed")

# Fields that measure the machine, not the run; everything else must match exactly.
VOLATILE = {"run_time_s", "cpu_time_s", "flops_estimate"}


def spec(run_fn):
    return parse_spec({
        "name": "exec", "run_fn": run_fn, "time_limit_s": 1, "grace_s": 0.3,
        "grid": [{"planners": ["adaptive", "bilevel"], "domains": ["blocked", "packing-4"], "seeds": 3},
                 {"planners": ["adaptive-thinking-poses"], "domains": ["rovers-2"], "models": ["scripted:x"],
                  "seeds": [5]}],
    })


def stored(db):
    with ResultsStore(db, readonly=True) as store:
        rows = store.rows()
    return {r["run_id"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in rows}


@pytest.mark.parametrize("run_fn", ["trivial", "failing"])
def test_dask_local_cluster_gives_the_local_pool_rows(tmp_path, run_fn):
    s = spec(f"llmtamp.experiments.trivial:{run_fn}")
    local = run_sweep(s, tmp_path / "local.sqlite", executor="local", workers=2, progress=False)
    dask = run_sweep(s, tmp_path / "dask.sqlite", executor="dask", workers=2, progress=False)
    assert local.ran == dask.ran == 13 and not dask.lost
    rows = stored(tmp_path / "dask.sqlite")
    assert rows == stored(tmp_path / "local.sqlite")
    assert {r["outcome"] for r in rows.values()} == {"solved" if run_fn == "trivial" else "error"}


def test_dask_existing_scheduler_by_address(tmp_path):
    from distributed import LocalCluster

    s = spec("llmtamp.experiments.trivial:trivial")
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        result = run_sweep(s, tmp_path / "d.sqlite", executor="dask", scheduler=cluster.scheduler_address,
                           progress=False)
    assert result.ran == 13
    run_sweep(s, tmp_path / "l.sqlite", progress=False)
    assert stored(tmp_path / "d.sqlite") == stored(tmp_path / "l.sqlite")
