"""Cost of the LLM layer itself, and the embedded model's speed on this machine.

Rows: engine overhead per call (scripted answers, no cache), the same with the SQLite cache
recording and replaying, one acquire+settle of the shared token bucket, and SmolLM2-135M (the
bundled local model) load time, prompt and generation tokens per second at 1 and 2 threads.

    PYTHONPATH=src python benchmarks/llm_backends.py [--calls 2000] [--no-local]

Prints a markdown table (machine, date and load average first) for benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import tempfile
import time
from pathlib import Path

from llmtamp.llm import ResponseCache, ScriptedModel, SharedTokenBucket, open_model


def _per_call(fn, n: int) -> float:
    start = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - start) / n


def engine_rows(calls: int, tmp: Path) -> list[tuple[str, str]]:
    rows = []
    model = ScriptedModel(lambda role, system, messages: "ok")
    rows.append(("engine, scripted, no cache", f"{_per_call(lambda i: model.start_chat('s').send(f'q{i}'), calls) * 1e6:.0f} us/call"))
    path = tmp / "bench.sqlite"
    rec = ScriptedModel(lambda role, system, messages: "ok", cache=ResponseCache(path, "record"))
    rows.append(("engine + cache record", f"{_per_call(lambda i: rec.start_chat('s').send(f'q{i}'), calls) * 1e6:.0f} us/call"))
    rep = ScriptedModel([], cache=ResponseCache(path, "replay"))
    rows.append(("engine + cache replay (hit)", f"{_per_call(lambda i: rep.start_chat('s').send(f'q{i}'), calls) * 1e6:.0f} us/call"))
    bucket = SharedTokenBucket(tmp / "bucket.sqlite", "bench", 10**12)
    rows.append(("shared bucket acquire + settle", f"{_per_call(lambda i: (bucket.acquire(100), bucket.settle(-1)), calls) * 1e6:.0f} us/op"))
    return rows


def local_rows(threads: int) -> list[tuple[str, str]]:
    start = time.perf_counter()
    model = open_model("local:smollm2-135m", n_ctx=2048, n_threads=threads)
    model.start_chat("s", max_output_tokens=1).send("warm up")  # loads the weights
    load = time.perf_counter() - start
    prompt = " ".join(f"block{i} is on table{i % 7}." for i in range(40))
    prompt_rates, gen_rates = [], []
    for k in range(3):
        chat = model.start_chat("You are a planner.", seed=k, max_output_tokens=1)
        first = chat.send(f"{k}: {prompt} Which block is on table3?")
        prompt_rates.append(first.usage.input / first.latency_s)
        # same prompt again: llama.cpp reuses the evaluated prefix, so this is mostly generation
        gen = model.start_chat("You are a planner.", seed=k, max_output_tokens=33).send(f"{k}: {prompt} Which block is on table3?")
        if gen.usage.output > 1:
            gen_rates.append(gen.usage.output / gen.latency_s)
    model.close()
    return [
        (f"SmolLM2-135M load + first call, {threads} thread(s)", f"{load:.2f} s"),
        (f"SmolLM2-135M prompt eval, {threads} thread(s)", f"{max(prompt_rates):.0f} tok/s (best of 3, {first.usage.input} tokens)"),
        (f"SmolLM2-135M generation, {threads} thread(s)", f"{max(gen_rates):.0f} tok/s (best of 3)" if gen_rates else "n/a"),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--no-local", action="store_true")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        rows = engine_rows(args.calls, Path(tmp))
    if not args.no_local:
        rows += local_rows(1) + local_rows(2)
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"## LLM layer ({now})\n")
    print(f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"load average {load_before:.1f} at the start, {os.getloadavg()[0]:.1f} at the end (shared machine)  ")
    print(f"Command: `PYTHONPATH=src python benchmarks/llm_backends.py --calls {args.calls}`\n")
    print("| measurement | result |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")


if __name__ == "__main__":
    main()
