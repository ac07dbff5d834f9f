"""Sweep specifications: a TOML file that names a grid of runs and how to run them.

A sweep is the union of `[[grid]]` blocks; each block is planners x domains x seeds x models.
Planners without an LLM component ignore `models` and run once with model "none", so a grid can
list baselines and LLM planners together without duplicating the baselines per model. Every error
names the file, the key and the bad value, so a typo in a 15,000-run spec fails before any run. A spec
makes at most MAX_RUNS runs, counted from the grid sizes before any run is built.

Top-level keys (all optional but `grid`): name (sweep_id; default the file stem), run_fn
("module:function", default llmtamp.runs:run; the harness finishes every record a run function returns),
time_limit_s (300), grace_s (1: the hard kill
comes at limit + grace), profile (llmtamp | paper: see llmtamp.settings) and a [settings] table of
overrides (dotted keys as `llmtamp solve --set`, e.g. `llm.cache_mode = "record"`, `engine.max_step_calls
= 20`), cache_path (the LLM cache file, relative to the spec file), workers (1), memory_limit_mb (8192;
at least MIN_MEMORY_MB; 0 = none), pictures (false), options (a free-form table for custom run functions, RunSpec.options),
rate_limits (quota -> {tokens_per_minute = N}; a quota is a provider or a provider:model). Each LLM run
under a quota gets RunSpec.rate_limit: the arguments of one llmtamp.llm.ratelimit.SharedTokenBucket
shared by all runs of that quota. Each [[grid]]: planners, domains, seeds (N for 0..N-1, or a list),
models (needed by LLM planners), and per-grid time_limit_s, memory_limit_mb, profile, settings (applied
over the top-level ones), options, and variant: a short name (letters, digits, `_.=-`) for a grid whose
settings differ from another grid's on the same runs (an ablation); its runs are labelled
`PLANNER@VARIANT` in the store and the analysis, so both sets pair by seed (configs/ablations.toml).
"""

from __future__ import annotations

import hashlib
import importlib
import json
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, TypeVar

from llmtamp.errors import ConfigError, LlmTampError, ParseError
from llmtamp.identity import DomainId, PlannerId
from llmtamp.llm.models import PROVIDERS
from llmtamp.records import QuotaShare, RunKey, RunRecord, RunSpec
from llmtamp.settings import RunSettings, make_settings, resolve_keys
from llmtamp.settings.profiles import DEFAULT_PROFILE
from llmtamp.sim.errormodel import is_sim
from llmtamp.text import without_bom

DEFAULT_RUN_FN = "llmtamp.runs:run"  # the lifecycle without its finish, which the harness applies once
BUILT_IN_RUN_FNS = (DEFAULT_RUN_FN, "llmtamp.runs:execute")  # both run the built-in lifecycle (checked up front)
MODEL_RE = re.compile(r"[a-z][a-z0-9_.-]*:\S+")

# bounds that keep values inside what the harness can use (setrlimit, select timeouts, numpy seeds, SQLite)
MAX_SEED = 2**32 - 1
MAX_SEED_COUNT = 1_000_000
MAX_SECONDS = 30 * 24 * 3600.0
MAX_MEMORY_MB = 2**24  # 16 TiB
# a run process needs ~300 MB of address space before its run starts (the interpreter, numpy, the harness): a
# smaller limit (1 MB was accepted) only makes every run an `error` row
MIN_MEMORY_MB = 512
MAX_INT = 2**31 - 1
# runs of one spec: ~7x the paper's full grid, about a year of one worker at 300 s a run; checked from the grid
# sizes before any run is built (28 million runs once took minutes and gigabytes before the first output)
MAX_RUNS = 100_000

_TOP_KEYS = (
    "name", "run_fn", "time_limit_s", "grace_s", "profile", "settings", "cache_path", "workers",
    "memory_limit_mb", "pictures", "options", "rate_limits", "grid",
)
_GRID_KEYS = (
    "planners", "domains", "seeds", "models", "time_limit_s", "memory_limit_mb", "profile", "settings", "options",
    "variant",
)
_Id = TypeVar("_Id", PlannerId, DomainId)
VARIANT_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.=-]*")


@dataclass
class GridSpec:
    """One `[[grid]]` block after validation."""

    planners: list[PlannerId]
    domains: list[DomainId]
    seeds: list[int]
    models: list[str]
    time_limit_s: float
    memory_limit_mb: int | None
    settings: RunSettings = field(default_factory=RunSettings)
    variant: str = ""
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class SweepSpec:
    """A validated sweep: global settings plus its grids. `runs()` expands it to RunSpecs."""

    name: str
    grids: list[GridSpec]
    run_fn: str = DEFAULT_RUN_FN
    time_limit_s: float = 300.0
    grace_s: float = 1.0
    cache_path: str | None = None
    workers: int = 1
    memory_limit_mb: int | None = 8192
    pictures: bool = False
    options: dict[str, Any] = field(default_factory=dict)
    # quota name ("gemini" for a provider-wide quota, "gemini:gemini-2.5-flash" for a per-model one) -> limits
    rate_limits: dict[str, dict[str, Any]] = field(default_factory=dict)
    source: str = "<spec>"

    def runs(self, artifacts_root: str | Path | None = None) -> list[RunSpec]:
        """Every run of the sweep, in grid order; `artifacts_dir` is `artifacts_root/<run_id>` when given.

        A command expands the list once (the sweep driver: `sweep.plan_runs`) and hands it on."""
        out: list[RunSpec] = []
        seen: dict[RunKey, int] = {}
        for gi, grid in enumerate(self.grids):
            for planner in grid.planners:
                models = grid.models if planner.uses_llm else ["none"]
                for model in models:
                    for domain in grid.domains:
                        for seed in grid.seeds:
                            run = self._run(grid, planner, domain, model, seed, artifacts_root)
                            key = run.key()
                            if key in seen:  # lists hold no repeats, so only another grid can repeat a run
                                raise ConfigError(
                                    f"{self.source}: grid[{gi}] repeats run {tuple(key)} of grid[{seen[key]}]"
                                )
                            seen[key] = gi
                            out.append(run)
        return out

    def quota_of(self, model: str) -> str | None:
        """The `rate_limits` key whose quota a model draws on: the model itself, else its provider."""
        for key in (model, model.split(":", 1)[0]):
            if key in self.rate_limits:
                return key
        return None

    def _run(self, grid: GridSpec, planner: PlannerId, domain: DomainId, model: str, seed: int,
             artifacts_root: str | Path | None) -> RunSpec:
        label = planner.name + (f"@{grid.variant}" if grid.variant else "")
        run_id = run_id_for(label, domain.name, model, seed)
        quota = self.quota_of(model) if planner.uses_llm else None
        share = QuotaShare(quota, **self.rate_limits[quota]) if quota is not None else None
        return RunSpec(
            planner=planner,
            domain=domain,
            seed=seed,
            time_limit_s=grid.time_limit_s,
            model=model,
            run_id=run_id,
            sweep_id=self.name,
            settings=grid.settings,
            variant=grid.variant,
            cache_path=self.cache_path,
            artifacts_dir=str(Path(artifacts_root) / run_id) if artifacts_root is not None else None,
            memory_limit_mb=grid.memory_limit_mb,
            pictures=self.pictures,
            options={**self.options, **grid.options},
            rate_limit=share,
        )


def run_id_for(planner: str, domain: str, model: str, seed: int) -> str:
    """A readable, filesystem-safe id that is a pure function of RunSpec.key() (so resuming finds it)."""
    digest = hashlib.sha1(json.dumps([planner, domain, model, seed]).encode()).hexdigest()[:8]
    model_slug = re.sub(r"[^A-Za-z0-9.+-]+", "_", model)
    return f"{planner}__{domain}__{model_slug}__s{seed}__{digest}"


def resolve_run_fn(path: str) -> Callable[[RunSpec], RunRecord]:
    """Import a "module:function" run function; a bad path is a ConfigError naming it."""
    module_name, sep, attr = path.partition(":")
    if not sep or not module_name or not attr:
        raise ConfigError(f"run_fn {path!r}: expected 'module:function'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"run_fn {path!r}: cannot import {module_name!r} ({exc})") from exc
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise ConfigError(f"run_fn {path!r}: {module_name!r} has no function {attr!r}")
    return fn


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep TOML file; relative `cache_path` is taken relative to the file."""
    from llmtamp.pddl.files import read_source

    path = Path(path)
    try:
        text = read_source(path)  # a FIFO, a device, a folder or a bad UTF-8 byte: refused, never waited on
    except ParseError as exc:  # located (a line) only for a bad byte
        if exc.line is not None:
            raise ConfigError(f"{path}: not a UTF-8 text file ({exc.message} at line {exc.line}, column {exc.col}); "
                              "TOML must be UTF-8") from None
        raise ConfigError(f"{path}: cannot read sweep spec ({exc.message})") from None
    try:
        data = tomllib.loads(without_bom(text))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from exc
    except RecursionError:  # tomllib recurses per nested array or inline table
        raise ConfigError(f"{path}: invalid TOML: arrays or tables nested too deeply for the parser") from None
    spec = parse_spec(data, source=str(path), default_name=path.stem)
    if spec.cache_path and not Path(spec.cache_path).is_absolute():
        spec.cache_path = str((path.parent / spec.cache_path).resolve())
    for grid in spec.grids:  # like cache_path: the run processes work elsewhere, so the name must be absolute
        grid.models = [_absolute_script(m, path.parent) for m in grid.models]
    return spec


def _absolute_script(model: str, base: Path) -> str:
    provider, _, name = model.partition(":")
    if provider != "scripted" or Path(name).expanduser().is_absolute():
        return model
    return f"scripted:{(base / name).resolve()}"


def check_runnable(spec: SweepSpec) -> None:
    """What only the environment can say, checked before any run (a ConfigError naming the key):
    every model can be opened (scripted files read and valid, API keys set, local models present) and runs on its
    grid's clock (llm.clock = virtual needs a simulated model), and every domain's scene can be built for its
    grid's first seed (e.g. packing-99 does not fit the table)."""
    from llmtamp.domains import make_domain
    from llmtamp.llm_planners.factory import check_clock
    from llmtamp.model_specs import check_model

    checked: set = set()
    for gi, grid in enumerate(spec.grids):
        where = f"{spec.source}: grid[{gi}]."
        for model in grid.models if any(p.uses_llm for p in grid.planners) else []:
            try:
                check_clock(str(grid.settings.llm.clock), model)  # the grid's own settings: checked per grid
            except ConfigError as exc:
                raise ConfigError(f"{where}models: {exc}") from None
            if model in checked:
                continue
            checked.add(model)
            try:
                check_model(model)
            except LlmTampError as exc:
                raise ConfigError(f"{where}models: {model!r} cannot be used: {exc}") from None
        for domain in grid.domains:
            if (domain.name, grid.seeds[0]) in checked:
                continue
            checked.add((domain.name, grid.seeds[0]))
            try:
                make_domain(domain, grid.seeds[0])
            except LlmTampError as exc:
                raise ConfigError(f"{where}domains: {domain.name!r} cannot be built (seed {grid.seeds[0]}): {exc}") from None


def parse_spec(data: dict[str, Any], source: str = "<spec>", default_name: str = "sweep") -> SweepSpec:
    """Validate a decoded TOML document into a SweepSpec."""
    v = _Validator(source)
    v.known(data, _TOP_KEYS, "")
    time_limit = v.positive_float(data, "time_limit_s", 300.0)
    memory = v.memory(data, "memory_limit_mb", 8192)
    spec = SweepSpec(
        name=v.required_string(data, "name", default_name),
        grids=[],
        run_fn=v.run_fn(data, "run_fn"),
        time_limit_s=time_limit,
        grace_s=v.positive_float(data, "grace_s", 1.0),
        cache_path=v.string(data, "cache_path", None),
        workers=v.positive_int(data, "workers", 1),
        memory_limit_mb=memory,
        pictures=v.boolean(data, "pictures", False),
        options=v.table(data, "options"),
        rate_limits=v.rate_limits(data),
        source=source,
    )
    profile = v.string(data, "profile", DEFAULT_PROFILE)
    overrides = v.table(data, "settings")
    v.settings(profile, overrides, "")  # a bad top-level setting is reported once, under its own key
    grids = data.get("grid")
    if not isinstance(grids, list) or not grids or not all(isinstance(g, dict) for g in grids):
        raise ConfigError(f"{source}: key 'grid' must be one or more [[grid]] tables")
    for i, g in enumerate(grids):
        grid = v.grid(g, f"grid[{i}].", time_limit, memory, profile, overrides)
        if grid.settings.llm.cache_mode != "off" and not spec.cache_path:
            raise ConfigError(f"{source}: settings llm.cache_mode = {grid.settings.llm.cache_mode.value!r} "
                              "needs a cache_path")
        spec.grids.append(grid)
    total = sum(len(g.domains) * len(g.seeds) * sum(len(g.models) if p.uses_llm else 1 for p in g.planners)
                for g in spec.grids)
    if total > MAX_RUNS:
        raise ConfigError(f"{source}: the grids make {total:,} runs, over the limit of {MAX_RUNS:,} per spec; "
                          "split the sweep into several specs")
    return spec


class _Validator:
    """Type checks that name the file and key path of the offending value."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, msg: str) -> ConfigError:
        return ConfigError(f"{self.source}: key '{key}': {msg}")

    def known(self, table: dict, keys: tuple[str, ...], prefix: str) -> None:
        for key in table:
            if key not in keys:
                raise ConfigError(f"{self.source}: unknown key '{prefix}{key}' (known: {', '.join(keys)})")

    def string(self, t: dict, key: str, default: str | None, prefix: str = "") -> str | None:
        val = t.get(key, default)
        if val is not None and (not isinstance(val, str) or not val.strip()):
            raise self.fail(prefix + key, f"expected a non-empty string, got {val!r}")
        return val

    def merged(self, base: dict[str, Any], extra: dict[str, Any], prefix: str) -> dict[str, Any]:
        try:
            return {**resolve_keys(base), **resolve_keys(extra)}
        except ConfigError as exc:
            raise self.fail(prefix + "settings", str(exc)) from None

    def settings(self, profile: str | None, overrides: dict[str, Any], prefix: str) -> RunSettings:
        try:
            return make_settings(profile or DEFAULT_PROFILE, overrides)
        except ConfigError as exc:
            raise self.fail(prefix + ("settings" if overrides else "profile"), str(exc)) from None

    def boolean(self, t: dict, key: str, default: bool) -> bool:
        val = t.get(key, default)
        if not isinstance(val, bool):
            raise self.fail(key, f"expected true or false, got {val!r}")
        return val

    def positive_int(self, t: dict, key: str, default: int | None, prefix: str = "", at_most: int = MAX_INT) -> int:
        val = t.get(key, default)
        if isinstance(val, bool) or not isinstance(val, int) or val < 1:
            raise self.fail(prefix + key, f"expected a positive integer, got {val!r}")
        if val > at_most:
            raise self.fail(prefix + key, f"expected at most {at_most}, got {val}")
        return val

    def positive_float(self, t: dict, key: str, default: float, prefix: str = "") -> float:
        val = t.get(key, default)
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not 0 < val <= MAX_SECONDS:
            raise self.fail(prefix + key, f"expected a positive number of seconds up to {MAX_SECONDS}, got {val!r}")
        return float(val)

    def memory(self, t: dict, key: str, default: int | None, prefix: str = "") -> int | None:
        if t.get(key) == 0:  # 0 switches the limit off
            return None
        if key not in t:
            return default
        val = self.positive_int(t, key, default, prefix, MAX_MEMORY_MB)
        if val < MIN_MEMORY_MB:
            raise self.fail(prefix + key, f"expected at least {MIN_MEMORY_MB} (MB: a run process needs about that "
                                          f"much to start), or 0 for no limit, got {val}")
        return val

    def table(self, t: dict, key: str, prefix: str = "") -> dict[str, Any]:
        val = t.get(key, {})
        if not isinstance(val, dict):
            raise self.fail(prefix + key, f"expected a table, got {val!r}")
        return dict(val)

    def required_string(self, t: dict, key: str, default: str) -> str:
        val = self.string(t, key, default)
        assert val is not None  # a default is given
        return val

    def run_fn(self, t: dict, key: str) -> str:
        val = self.required_string(t, key, DEFAULT_RUN_FN)
        if not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", val):
            raise self.fail(key, f"expected 'module:function', got {val!r}")
        return val

    def rate_limits(self, t: dict) -> dict[str, dict[str, Any]]:
        out = {}
        for quota, limit in self.table(t, "rate_limits").items():
            key = f"rate_limits.{quota}"
            if not (MODEL_RE.fullmatch(quota) or re.fullmatch(r"[a-z][a-z0-9_.-]*", quota)):
                raise self.fail(key, f"expected a provider (gemini) or provider:model, got {quota!r}")
            if not isinstance(limit, dict):
                raise self.fail(key, f"expected a table like {{tokens_per_minute = 1000000}}, got {limit!r}")
            self.known(limit, ("tokens_per_minute",), key + ".")
            out[quota] = {"tokens_per_minute": self.positive_int(limit, "tokens_per_minute", None, key + ".")}
        return out

    def grid(self, g: dict, prefix: str, time_limit: float, memory: int | None, profile: str | None,
             overrides: dict[str, Any]) -> GridSpec:
        self.known(g, _GRID_KEYS, prefix)
        planners = [self._parse(PlannerId.parse, p, prefix + "planners") for p in self._names(g, "planners", prefix)]
        domains = [self._parse(DomainId.parse, d, prefix + "domains") for d in self._names(g, "domains", prefix)]
        models = self._names(g, "models", prefix, required=False)
        for m in models:
            if not MODEL_RE.fullmatch(m):
                raise self.fail(prefix + "models", f"expected 'provider:model' (e.g. gemini:gemini-2.5-flash), got {m!r}")
            if m.partition(":")[0] not in PROVIDERS and not is_sim(m):
                raise self.fail(prefix + "models", f"unknown provider in {m!r} (providers: {', '.join(PROVIDERS)})")
        if any(p.uses_llm for p in planners) and not models:
            llm = next(p.name for p in planners if p.uses_llm)
            raise self.fail(prefix + "models", f"required: planner {llm!r} uses an LLM")
        return GridSpec(
            planners=planners,
            domains=domains,
            seeds=self._seeds(g, prefix),
            models=models,
            time_limit_s=self.positive_float(g, "time_limit_s", time_limit, prefix),
            memory_limit_mb=self.memory(g, "memory_limit_mb", memory, prefix),
            settings=self.settings(self.string(g, "profile", profile, prefix),
                                   self.merged(overrides, self.table(g, "settings", prefix), prefix), prefix),
            options=self.table(g, "options", prefix),
            variant=self.variant(g, prefix),
        )

    def variant(self, g: dict, prefix: str) -> str:
        val = self.string(g, "variant", None, prefix)
        if val is None:
            return ""
        if not VARIANT_RE.fullmatch(val) or len(val) > 60:
            raise self.fail(prefix + "variant", f"expected letters, digits and _.=- (at most 60), got {val!r}")
        return val

    def _names(self, g: dict, key: str, prefix: str, required: bool = True) -> list[str]:
        val = g.get(key, [] if not required else None)
        if val is None:
            raise self.fail(prefix + key, "required")
        if not isinstance(val, list) or not all(isinstance(x, str) for x in val) or (required and not val):
            raise self.fail(prefix + key, f"expected a non-empty list of names, got {val!r}")
        if len(set(val)) != len(val):
            raise self.fail(prefix + key, f"lists a name twice: {val!r}")
        return val

    def _parse(self, parse: Callable[[str], _Id], name: str, key: str) -> _Id:
        try:
            return parse(name)
        except ConfigError as exc:
            raise self.fail(key, str(exc)) from None

    def _seeds(self, g: dict, prefix: str) -> list[int]:
        key = prefix + "seeds"
        val = g.get("seeds")
        if isinstance(val, int) and not isinstance(val, bool) and 1 <= val <= MAX_SEED_COUNT:
            return list(range(val))
        if isinstance(val, list) and val and all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_SEED
                                                 for s in val):
            if len(set(val)) != len(val):
                raise self.fail(key, f"lists a seed twice: {val!r}")
            return list(val)
        raise self.fail(key, f"expected a count N (seeds 0..N-1, N <= {MAX_SEED_COUNT}) or a list of integers "
                             f"0..{MAX_SEED}, got {val!r}")
