"""Experiment harness: sweep specs, isolated runs with hard limits, the results store, executors.

Modules: `spec` (TOML sweep specs), `isolation` (one run per fresh process, hard limits; a
killed run reports the counters of its last `llmtamp.heartbeat`), `store` (SQLite results),
`executors` (local pool, Dask), `sweep` (the driver), `display` (rich progress), `budget` (`llmtamp
estimate`), `trivial` (run functions used as test and benchmark fixtures). Kept import-light on purpose:
run processes import this package.
"""
