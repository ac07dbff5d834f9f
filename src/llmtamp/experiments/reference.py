"""`llmtamp import-reference`: the reference implementation's runs (jorge-a-mendez/llm-pddlstream) as a results store.

The reference keeps one folder per run under `results/`, named `{algorithm}{llm flags}{module} {args}_{seed}`
(e.g. `adaptive-pddl_llm -thinking_llmexamples.pybullet.tamp.run -problem packed -n 3_7`), holding `store.pkl`
(the solve summary: solved, timeout, run/search/sample time, plan length and cost, evaluations) and
`llm_info.pkl` (the LLM counters, tokens and seconds per component, and the chats). Each becomes one run record
of our schema, so `report`, `compare`, `compare-studies` and the statistics read it as they read our studies:

- planner: `sesame` is our `bilevel`; `-pddl_llm`, `-pose_sampler_llm` (both: `pddl+poses`), `-integrated_llm`
  the component, `-thinking_llm` THINKING; domain: `-problem packed -n K` is `packing-K`, `blocked` is `blocked`,
  `turtlebot_rovers -n K` is `rovers-K`; model `gemini:gemini-2.5-flash` (the paper's) for LLM planners;
- outcome as the reference's own analysis counts it: solved, else `timeout` when its summary says so, else
  `gave_up`; a seed below `--seeds` without a folder is `token_limit` (the reference writes no folder for a run
  its quota error ended; its analysis counts those as failures), a folder without `store.pkl` an `error`;
- times: `run_time_s`, `search_time_s`, `sampling_time_s` from the summary, `llm_time_s` the components' sum;
  `llm_calls` the model turns of the kept chats (`-pddl+poses` runs kept only their PDDL chats, so their sampler
  calls are missing from it); counters: `num_invalid_actions` -> `pddl_fail_invalid_action`,
  `num_preimages_not_achieved` -> `pddl_fail_precondition`, `num_axioms_not_achieved` -> `pddl_fail_goal` (the
  reference compiles the goal into an axiom, and derived preconditions fail there too), `num_no_plans_returned`
  -> `pddl_fail_no_plan`, each `num_samples_*` failure to its `sample_fail_*`, `num_backtracking_failures` ->
  `llm_backtracking_feedback`, `num_samples_used` -> `samples_used`, tokens per component and kind.

The pickles name the reference's classes (PDDLStream objects, pybullet poses, google-genai chat turns, dill
namedtuples, numpy scalars). They are read with an unpickler that imports nothing: plain containers are
rebuilt, every other class becomes an inert stand-in holding its arguments and state.
"""

from __future__ import annotations

import collections
import math
import pickle
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from llmtamp.errors import ConfigError
from llmtamp.experiments.spec import run_id_for
from llmtamp.identity import DomainId, PlannerId
from llmtamp.records import RunRecord

MODEL = "gemini:gemini-2.5-flash"
SWEEP_ID = "reference"
TIME_LIMIT_S = 300.0  # the reference's `-t 300` (results_analyzer.py)
_FOLDER = re.compile(r"^(?P<alg>.*?)examples\.pybullet\.(?P<module>tamp|turtlebot_rovers)\.run (?P<args>.*?)_(?P<seed>\d+)$")
_FLAGS = {"pddl_llm", "pose_sampler_llm", "integrated_llm", "thinking_llm"}
_SAMPLE_FAILURES = ("collision", "not_stable", "out_of_bounds", "not_visible", "out_of_range", "not_reachable",
                    "not_optimistic", "format", "no_samples")
_REFERENCE_SAMPLE = {"collision": "num_samples_in_collision", "no_samples": "num_no_samples_returned",
                     "format": "num_samples_format_failures"}
_ROLES = ("pddl", "sampling", "integrated")


# ---- reading the pickles without the reference's code -------------------------------------------------------
class Opaque:
    """A stand-in for a class of the reference's: keeps what the pickle gave it and does nothing."""

    args: tuple
    state: Any

    def __new__(cls, *args: Any, **kwargs: Any) -> "Opaque":
        obj = super().__new__(cls)
        obj.args, obj.state = args, None
        return obj

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass

    def __setstate__(self, state: Any) -> None:
        self.state = state

    def fields(self) -> dict[str, Any]:
        """The instance's attributes as the pickle stored them (pydantic objects nest them under __dict__)."""
        state = self.state[1] if isinstance(self.state, tuple) and len(self.state) == 2 else self.state
        if isinstance(state, dict) and isinstance(state.get("__dict__"), dict):
            return state["__dict__"]
        return state if isinstance(state, dict) else {}


def _namedtuple(name: str, names: Any, *_: Any) -> type:
    return collections.namedtuple(name, list(names))


_CONTAINERS: dict[tuple[str, str], Any] = {
    ("builtins", "set"): set, ("builtins", "frozenset"): frozenset, ("builtins", "list"): list,
    ("builtins", "dict"): dict, ("builtins", "tuple"): tuple, ("builtins", "object"): object,
    ("collections", "OrderedDict"): collections.OrderedDict, ("collections", "defaultdict"): collections.defaultdict,
    ("dill._dill", "_create_namedtuple"): _namedtuple,
}


class _Unpickler(pickle.Unpickler):
    def __init__(self, file: Any):
        super().__init__(file)
        self._stand_ins: dict[tuple[str, str], type] = {}

    def find_class(self, module: str, name: str) -> Any:
        known = _CONTAINERS.get((module, name))
        if known is not None:
            return known
        key = (module, name)
        if key not in self._stand_ins:
            self._stand_ins[key] = type(name, (Opaque,), {"__qualname__": f"{module}.{name}", "__module__": __name__})
        return self._stand_ins[key]


def read_pickle(path: Path) -> Any:
    """A reference pickle's contents (ConfigError naming the file when it cannot be read)."""
    try:
        with path.open("rb") as fh:
            return _Unpickler(fh).load()
    except (OSError, pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError, IndexError) as exc:
        raise ConfigError(f"{path}: not a readable pickle ({type(exc).__name__}: {exc})") from None


# ---- folders -> records -------------------------------------------------------------------------------------
def parse_folder(name: str) -> tuple[str, str, int] | None:
    """(our planner, our domain, seed) of a reference results folder name; None for any other name."""
    m = _FOLDER.match(name)
    if not m:
        return None
    base, _, rest = m.group("alg").partition("-")
    flags = {f.lstrip("-") for f in rest.split()}
    if base not in ("adaptive", "sesame") or not flags <= _FLAGS:
        return None
    parts = [p for p, flag in (("pddl", "pddl_llm"), ("poses", "pose_sampler_llm"), ("integrated", "integrated_llm"))
             if flag in flags]
    if len(parts) > 2 or (len(parts) == 2 and "integrated" in parts) or (not parts and "thinking_llm" in flags):
        return None
    ours = "bilevel" if base == "sesame" else "adaptive"
    planner = ours if not parts else f"{ours}-{'thinking' if 'thinking_llm' in flags else 'direct'}-{'+'.join(parts)}"
    n = re.search(r"(?:^|\s)-n (\d+)(?:\s|$)", m.group("args"))
    problem = re.search(r"(?:^|\s)-problem (\w+)(?:\s|$)", m.group("args"))
    if n is None:
        return None
    k = int(n.group(1))
    if m.group("module") == "turtlebot_rovers":
        domain = f"rovers-{k}"
    elif problem is not None and problem.group(1) in ("packed", "blocked"):
        domain = f"packing-{k}" if problem.group(1) == "packed" else ("blocked" if k == 1 else f"blocked-{k}")
    else:
        return None
    try:
        DomainId.parse(domain)
    except ConfigError:
        return None
    return planner, domain, int(m.group("seed"))


def _int(info: dict, key: str) -> int:
    value = info.get(key, 0)
    return int(value) if isinstance(value, (int, float)) and math.isfinite(value) else 0


def _float(d: dict, key: str) -> float:
    value = d.get(key, 0.0)
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else 0.0


def _model_turns(info: dict) -> int:
    chats = info.get("chat_histories") or {}
    turns = 0
    for chat in chats.values() if isinstance(chats, dict) else []:
        for turn in chat if isinstance(chat, list) else []:
            if isinstance(turn, Opaque) and turn.fields().get("role") == "model":
                turns += 1
    return turns


def _blank(planner: str, domain: str, seed: int, code_version: str) -> RunRecord:
    pid, did = PlannerId.parse(planner), DomainId.parse(domain)
    model = MODEL if pid.uses_llm else "none"
    return RunRecord(run_id=run_id_for(planner, domain, model, seed), sweep_id=SWEEP_ID, planner=planner,
                     base=pid.base, llm=pid.llm, mode=pid.mode, model=model, domain=domain, k=did.k, seed=seed,
                     time_limit_s=TIME_LIMIT_S, code_version=code_version, profile="paper")


def record_of(folder: Path, planner: str, domain: str, seed: int, code_version: str = "") -> RunRecord:
    """The run record of one reference results folder."""
    rec = _blank(planner, domain, seed, code_version)
    store_path = folder / "store.pkl"
    if not store_path.is_file():
        rec.outcome, rec.error = "error", "the reference's folder has no store.pkl"
        return rec
    store = read_pickle(store_path)
    summary = store.get("summary") if isinstance(store, dict) else None
    if not isinstance(summary, dict):
        raise ConfigError(f"{store_path}: no 'summary' dictionary")
    solved = bool(summary.get("solved"))
    rec.outcome = "solved" if solved else ("timeout" if summary.get("timeout") else "gave_up")
    rec.valid = solved
    rec.run_time_s = _float(summary, "run_time")
    rec.search_time_s = _float(summary, "search_time")
    rec.sampling_time_s = _float(summary, "sample_time")
    rec.stream_evaluations = _int(summary, "evaluations")
    if solved:
        rec.plan_length = _int(summary, "length")
        cost = summary.get("cost")
        rec.plan_cost = float(cost) if isinstance(cost, (int, float)) and math.isfinite(cost) else None
    info_path = folder / "llm_info.pkl"
    info = read_pickle(info_path) if info_path.is_file() else {}
    if not isinstance(info, dict):
        raise ConfigError(f"{info_path}: not a dictionary")
    rec.llm_time_s = sum(_float(info, f"{role}_time") for role in _ROLES)
    rec.samples_used = _int(info, "num_samples_used")
    rec.llm_calls = _model_turns(info)
    counters = {
        "pddl_fail_invalid_action": _int(info, "num_invalid_actions"),
        "pddl_fail_precondition": _int(info, "num_preimages_not_achieved"),
        "pddl_fail_goal": _int(info, "num_axioms_not_achieved"),
        "pddl_fail_no_plan": _int(info, "num_no_plans_returned"),
        "llm_backtracking_feedback": _int(info, "num_backtracking_failures"),
    }
    for kind in _SAMPLE_FAILURES:
        counters[f"sample_fail_{kind}"] = _int(info, _REFERENCE_SAMPLE.get(kind, f"num_samples_{kind}"))
    for role in _ROLES:
        for kind in ("input", "thinking", "output"):
            counters[f"tokens_{role}_{kind}"] = _int(info, f"{role}_{kind}_tokens")
    rec.counters = counters
    return rec


@dataclass
class Imported:
    """What an import found: the records, and the folders it skipped (unexpected names) or filled in."""

    records: list[RunRecord] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    missing: int = 0  # seeds below --seeds without a folder, recorded as token_limit


def _code_version(checkout: Path) -> str:
    try:
        out = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return "llm-pddlstream"
    return f"llm-pddlstream@{out.stdout.strip()[:12]}" if out.returncode == 0 and out.stdout.strip() else "llm-pddlstream"


def read_reference(checkout: str | Path, seeds: int = 50) -> Imported:
    """Every run under `checkout/results/` as a record; seeds 0..seeds-1 of a (planner, domain) without a folder
    as `token_limit` runs (seeds=0: none filled in)."""
    root = Path(checkout)
    results = root / "results" if (root / "results").is_dir() else root
    if not results.is_dir():
        raise ConfigError(f"{root}: no such folder (expected a checkout of jorge-a-mendez/llm-pddlstream)")
    version = _code_version(root)
    out = Imported()
    seen: dict[tuple[str, str], set[int]] = {}
    for folder in sorted(p for p in results.iterdir() if p.is_dir()):
        parsed = parse_folder(folder.name)
        if parsed is None:
            out.skipped.append(folder.name)
            continue
        planner, domain, seed = parsed
        if seed in seen.setdefault((planner, domain), set()):
            out.skipped.append(folder.name)  # a second folder for the same run (e.g. another flag order)
            continue
        seen[(planner, domain)].add(seed)
        out.records.append(record_of(folder, planner, domain, seed, version))
    if not seen:
        raise ConfigError(f"{results}: no reference results folders (e.g. 'adaptiveexamples.pybullet.tamp.run -problem blocked -n 1_0')")
    for (planner, domain), have in sorted(seen.items()):
        for seed in range(seeds):
            if seed not in have:
                rec = _blank(planner, domain, seed, version)
                rec.outcome = "token_limit"
                rec.error = "no results folder: the reference keeps none for a run its quota error (APIError) ended"
                out.records.append(rec)
                out.missing += 1
    return out
