"""Prompt sizes of the LLM components, in characters and in tokens of the local model's tokenizer.

For each component (PDDL, POSES, INTEGRATED, MODEL where it applies) on packing-3 and rovers-2, one scripted
run (the prompt-reading Fast Downward responder of tests/llm_planners/llm_responders.py; POSES requests get
placement slots or no answer) gives the component's chats: the system prompt, the first chat's initial
prompt and the largest initial prompt of the run. Then the largest INTEGRATED initial prompt over packing-3
runs, for seeds 0-2 with three responders: one that solves at once; one whose first placements all sit at
the plate centre (locally valid, so they pass the checks, but colliding), so refinement fails and more
values get sampled; and one that answers "no plan" to its first three solvable tasks (on packing-3 ADAPTIVE
then gives up: nothing is left beyond that complexity limit). In all of them the engineered fallback behind the
proposals rescues refinement, so a run needs one INTEGRATED chat with a reachable action. Target: <= 12,000 characters (the reference's grew to
about 34,000 on packing-3 because it listed every trajectory waypoint).

Tokens come from the bundled SmolLM2-135M GGUF, loaded vocabulary only (llama_cpp.Llama(vocab_only=True)).

    PYTHONPATH=src python benchmarks/prompts.py [--no-record]

Prints a table and appends it to benchmarks/RESULTS.md (machine, date, command).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "llm_planners"))  # the scripted responders the tests use

TARGET_CHARS = 12_000
ROLE_OF = {"pddl": "pddl", "poses": "sampling", "integrated": "integrated", "model": "model"}


class Tokenizer:
    def __init__(self) -> None:
        from llama_cpp import Llama

        from llmtamp.llm.local import bundled_path

        self.llama = Llama(model_path=str(bundled_path("smollm2-135m")), vocab_only=True, verbose=False)

    def count(self, text: str) -> int:
        return len(self.llama.tokenize(text.encode("utf-8"), add_bos=False, special=False)) if text else 0


def scripted_run(planner: str, domain: str, seed: int, responder, time_limit: float = 60.0):
    """(record, chats of the run's model) for one run with a scripted responder."""
    from llmtamp.llm import ScriptedModel
    from llmtamp.records import RunSpec
    from llmtamp.runs import execute

    model = ScriptedModel(responder)
    try:
        record = execute(RunSpec(planner=planner, domain=domain, seed=seed, time_limit_s=time_limit,
                                 llm_model=model))
    finally:
        closer = getattr(responder, "close", None)
        if closer:
            closer()
    return record, model.chats


def first_prompts(chats, role: str) -> list[tuple[str, str]]:
    return [(c.system, c.turns[0]["user"]) for c in chats if c.options.role == role and c.turns]


class PosesResponder:
    """POSES runs: placement slots for placement requests, an honest 'no idea' for anything else."""

    def __init__(self, fd):
        self.fd = fd

    def __call__(self, role, system, messages):
        from llm_responders import placements

        text = messages[-1]["content"]
        if role == "sampling":
            return placements(text) if "resting on" in text else "I cannot tell."
        return self.fd(role, system, messages)

    def close(self):
        self.fd.close()


def component_rows(tok: Tokenizer) -> list[dict]:
    from llm_responders import FdResponder

    from llmtamp.domains import make_domain

    rows = []
    for domain in ("packing-3", "rovers-2"):
        components = ["pddl", "poses", "integrated"] + (["model"] if not domain.startswith("rovers") else [])
        for comp in components:
            instance = make_domain(domain, 0, "adaptive")
            fd = FdResponder(instance)
            responder = PosesResponder(fd) if comp == "poses" else fd
            record, chats = scripted_run(f"adaptive-direct-{comp}", domain, 0, responder, time_limit=40.0)
            prompts = first_prompts(chats, ROLE_OF[comp])
            if not prompts:
                rows.append({"domain": domain, "component": comp, "note": f"no chat ({record.outcome}: {record.error[:80]})"})
                continue
            system, first = prompts[0]
            largest = max((u for _, u in prompts), key=len)
            rows.append({
                "domain": domain, "component": comp, "chats": len(prompts),
                "system_chars": len(system), "system_tokens": tok.count(system),
                "first_chars": len(first), "first_tokens": tok.count(first),
                "largest_chars": len(largest), "largest_tokens": tok.count(largest),
                "note": record.outcome,
            })
    return rows


def centre_mangle(answer: str) -> str:
    """Every proposed placement at the centre of its surface: locally valid, mutually colliding."""
    import re

    return re.sub(r"^(\(#\S+ b\d+ plate\)): \(.*\)$", r"\1: (0.0 0.0 0.0)", answer, flags=re.MULTILINE)


def give_up(answer: str) -> str:
    """No plan for a task that has one."""
    return "I could not find a plan for this task."


def integrated_runs(tok: Tokenizer) -> list[dict]:
    from llm_responders import FdResponder

    from llmtamp.domains import make_domain

    rows = []
    for seed in (0, 1, 2):
        for label, mangles in (
            ("solves at once", []),
            ("colliding placements first", [centre_mangle] * 3),
            ("says no plan 3 times first", [give_up] * 3),
        ):
            responder = FdResponder(make_domain("packing-3", seed, "adaptive"), mangles=list(mangles))
            record, chats = scripted_run("adaptive-direct-integrated", "packing-3", seed, responder, time_limit=90.0)
            prompts = [u for _, u in first_prompts(chats, "integrated")]
            largest = max(prompts, key=len) if prompts else ""
            rows.append({"seed": seed, "responder": label, "outcome": record.outcome, "chats": len(prompts),
                         "largest_chars": len(largest), "largest_tokens": tok.count(largest)})
    return rows


def table(rows: list[dict], integrated: list[dict]) -> str:
    out = [
        "| domain | component | chats | system chars / tokens | first initial prompt chars / tokens | largest initial prompt chars / tokens | run |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        if "chats" not in r:
            out.append(f"| {r['domain']} | {r['component']} | 0 | | | | {r['note']} |")
            continue
        out.append(
            f"| {r['domain']} | {r['component']} | {r['chats']} | {r['system_chars']:,} / {r['system_tokens']:,} | "
            f"{r['first_chars']:,} / {r['first_tokens']:,} | {r['largest_chars']:,} / {r['largest_tokens']:,} | {r['note']} |"
        )
    out += ["", "Largest INTEGRATED initial prompt over packing-3 runs (target <= 12,000 characters):", "",
            "| seed | responder | outcome | chats | largest chars | largest tokens | target |",
            "|---:|---|---|---:|---:|---:|---|"]
    for r in integrated:
        ok = "ok" if r["largest_chars"] <= TARGET_CHARS else "OVER"
        out.append(f"| {r['seed']} | {r['responder']} | {r['outcome']} | {r['chats']} | {r['largest_chars']:,} | "
                   f"{r['largest_tokens']:,} | {ok} |")
    worst = max(r["largest_chars"] for r in integrated)
    out += ["", f"Largest over all runs: {worst:,} characters ({'ok' if worst <= TARGET_CHARS else 'OVER'} against 12,000)."]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-record", action="store_true", help="print only; do not append to RESULTS.md")
    args = parser.parse_args(argv)
    import logging

    logging.disable(logging.WARNING)
    tok = Tokenizer()
    load0 = os.getloadavg()[0]
    rows = component_rows(tok)
    integrated = integrated_runs(tok)
    text = table(rows, integrated)
    print(text)
    if not args.no_record:
        stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        header = (
            f"\n## LLM prompt sizes ({stamp})\n\n"
            f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}; load average {load0:.1f} at the start (shared machine)  \n"
            "Command: `PYTHONPATH=src python benchmarks/prompts.py` (scripted runs, seed 0 for the component table; "
            "tokens of the SmolLM2-135M tokenizer)\n\n"
        )
        with open(ROOT / "benchmarks" / "RESULTS.md", "a", encoding="utf-8") as f:
            f.write(header + text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
