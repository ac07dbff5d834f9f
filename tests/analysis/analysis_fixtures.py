"""Synthetic results stores and CSVs for the analysis tests (the store layout the harness writes: table `runs`)."""

from __future__ import annotations

import csv
import random
import sqlite3
from itertools import combinations
from pathlib import Path

from llmtamp.analysis.cld import letter_name
from llmtamp.records import OUTCOMES, RunRecord, columns


def write_store(path: Path, records: list[RunRecord]) -> Path:
    """A SQLite file with one table `runs` whose columns are exactly records.columns()."""
    cols = columns()
    con = sqlite3.connect(path)
    with con:
        decl = ", ".join(c + (" TEXT PRIMARY KEY" if c == "run_id" else "") for c in cols)
        con.execute(f"CREATE TABLE runs ({decl})")
        con.executemany(f"INSERT INTO runs VALUES ({', '.join('?' for _ in cols)})",
                        [tuple(r.to_row()[c] for c in cols) for r in records])
    con.close()
    return path


def write_csv(path: Path, records: list[RunRecord], cols: list[str] | None = None) -> Path:
    cols = cols or columns()
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        writer.writeheader()
        for r in records:
            writer.writerow(r.to_row())
    return path


def run(planner: str, domain: str, seed: int, outcome: str, time_s: float, model: str = "none", **kw) -> RunRecord:
    counters = kw.pop("counters", {})
    rec = RunRecord(run_id=f"{planner}|{domain}|{model}|{seed}", planner=planner, domain=domain, model=model,
                    seed=seed, outcome=outcome, run_time_s=time_s, time_limit_s=kw.pop("time_limit_s", 300.0), **kw)
    rec.counters = dict(counters)
    return rec


# planner -> (success probability, mean seconds when solved); baselines have model "none"
STUDY = {
    "adaptive": (0.95, 5.0),
    "bilevel": (0.9, 8.0),
    "adaptive-direct-pddl": (0.7, 40.0),
    "adaptive-thinking-pddl": (0.4, 120.0),
    "bilevel-direct-poses": (0.25, 60.0),
    "adaptive-direct-integrated": (0.0, 0.0),
}


def synthetic_study(seed: int = 0, seeds: int = 20, domains=("blocked", "packing-3"),
                    models=("gemini:gemini-2.5-flash", "openai:gpt-5-mini")) -> list[RunRecord]:
    """A small study with every kind of outcome and counter, reproducible from `seed`."""
    rng = random.Random(seed)
    failures = [o for o in OUTCOMES if o != "solved"]
    out = []
    for domain in domains:
        for planner, (p, mean) in STUDY.items():
            llm = planner.count("-") > 0
            for model in (models if llm else ("none",)):
                for s in range(seeds):
                    solved = rng.random() < p
                    counters = {"pddl_fail_precondition": rng.randrange(4) if llm else 0,
                                "sample_fail_collision": rng.randrange(6),
                                "tokens_pddl_input": rng.randrange(1000, 5000) if llm else 0,
                                "tokens_pddl_output": rng.randrange(100, 900) if llm else 0}
                    out.append(run(planner, domain, s, "solved" if solved else rng.choice(failures),
                                   round(rng.expovariate(1 / mean), 3) if solved else 300.0, model,
                                   samples_used=rng.randrange(1, 200), backtrack_failures=rng.randrange(3),
                                   flops_estimate=float(rng.randrange(1, 10)) * (1e14 if llm else 1e9),
                                   counters=counters))
    return out


def check_cld(items: list[str], different: set[frozenset], letters: dict[str, list[str]]) -> None:
    """Brute force: every pair, every letter. Raises AssertionError naming the broken property."""
    assert set(letters) == set(items)
    for item in items:
        assert letters[item], f"{item} has no letter"
    for x, y in combinations(items, 2):
        share = bool(set(letters[x]) & set(letters[y]))
        if frozenset((x, y)) in different:
            assert not share, f"{x} and {y} differ but share a letter"
        else:
            assert share, f"{x} and {y} do not differ but share no letter"
    # letters ordered from the best: reading items best first, each new letter is the next one
    order = []
    for item in items:
        for name in letters[item]:
            if name not in order:
                order.append(name)
    assert order == [letter_name(i) for i in range(len(order))], order
    assert letters[items[0]][0] == "a"
    # no letter is redundant: dropping any one breaks a non-different pair or leaves an item bare
    for name in order:
        reduced = {i: [n for n in ls if n != name] for i, ls in letters.items()}
        broken = any(not reduced[i] for i in items) or any(
            frozenset((x, y)) not in different and not set(reduced[x]) & set(reduced[y])
            for x, y in combinations(items, 2))
        assert broken, f"letter {name} is redundant"
