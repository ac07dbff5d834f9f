"""Calibrated simulated models: error rates, latencies and token counts per answer fitted to a real model's answers.

A calibrated model is named `sim:NAME`, `sim:NAME@DOMAIN` or `sim:NAME@DOMAIN/PLANNER` (e.g.
`sim:gemini-2.5-flash@packing-3/adaptive` or `.../adaptive-direct-pddl`). NAME is a calibration shipped in `sim/data/`
(`CALIBRATIONS`); without `@DOMAIN` a run binds its own domain and planner (`errormodel.bind`), so one name serves a
whole grid: the planner's base (adaptive, bilevel) picks the refusal rate, the whole planner name keeps two planners'
latency levels apart. A domain the table lacks takes the nearest size of its family (`rovers-1` -> `rovers-2`).

Each answer is drawn from the cell (component, mode, domain): the component the prompt asks for (PDDL, sampling,
INTEGRATED; MODEL and other prompts have no data and answer ideally), DIRECT or THINKING. A cell pools every table
row with answers of that component, mode and domain (ADAPTIVE and BILEVEL, `-pddl` and `-pddl+poses`), so its
rates are the maximum-likelihood fit of one rate shared by those rows. Rows that recorded no answers of the
component add nothing: the `*-pddl+poses` rows kept only their PDDL chats, so their sampler rates come from the
`*-poses` rows of the same mode and domain. The fit reads per-answer counters only, never outcomes.

Table counters -> the sim's answer kinds (errormodel.py), per answer of the component unless said:

- `num_no_plans_returned` -> `p_refuse` (PDDL, INTEGRATED), per base (`_refusal`); for samplers
  `num_no_samples_returned` (an answer with no values, the sim's "none"). The counter mixes two kinds of answer:
  a refusal of a task that has a plan, and the right answer to one that has none, which the sim already gives
  from Fast Downward's verdict. ADAPTIVE asks at levels where no plan exists yet: every blocked and packing run of
  its rows gave two such answers, every rovers run one (`num_no_plans_returned` = 100 or 50 per 50 runs, or a
  few more), so an ADAPTIVE run's cell refuses at its rows' rate beyond the whole number per run (blocked
  THINKING PDDL: 0). BILEVEL asks for the optimistic task, which has a plan, so its rows measure refusals alone:
  a BILEVEL (or unbound) cell refuses at the BILEVEL rows' rate of its component, mode and domain, else (rovers:
  the reference ran no BILEVEL there) of its component and mode over every domain. `frequencies["p_refuse"]`
  keeps the pooled table rate all the same, as the condition of the later kinds: an answer without a plan can be
  neither invalid nor break a precondition;
- `num_invalid_actions` -> `p_invalid`;
- `num_preimages_not_achieved + num_axioms_not_achieved` -> `p_precondition` (the sim breaks a precondition;
  a failed goal or derived condition is folded in until the sim has answer kinds of its own for them);
- INTEGRATED: `p_omit_values`, a plan without its values, which the paper profile accepts and leaves to the
  engineered sampler, as the reference did. Where the reference's chats kept the answers (DIRECT blocked and
  packing), it is `hash_plans_without_values / hash_plans` of `reference_integrated_refinement.csv` (the
  answers placing a block at a '#' pose that gave no value line; the cell's base row, else both bases pooled,
  with at least MIN_MEASURED such answers). Elsewhere (THINKING chats kept only thoughts; rovers) it is the
  table's `num_no_samples_returned` per answer (capped at 1), an upper estimate: the reference counted a
  missing section twice when the plan's actions were valid, a one-line section as no values (its reader skips
  it), and every rejected plan-less answer too, which puts it near 1 in the DIRECT rows, where the chats show
  0-18 % of such answers without values;
- `num_samples_in_collision + num_samples_not_stable` per value -> `p_collide` (the sim's colliding or
  off-surface value); a sampler answer carries `CANDIDATES` values (the reference asked for 50 placements,
  25 rover configurations); INTEGRATED values are the `checked_values` the chats show the reference's reader
  checked (both bases of the cell's mode and domain, at least MIN_MEASURED); without chats, the answers that
  gave values (those not omitting them) at least one each, and at least as many as the table's per-value
  counters flagged (collision, stability, format, not optimistic: their sum), an upper estimate; with
  neither, 0;
- INTEGRATED `p_conflict` (no table counter: the reference's own checks passed these answers), from
  `reference_integrated_refinement.csv`: the share of accepted answers placing blocks whose placements
  overlap another block standing there at that moment (`conflict_placing / accepted_placing`, read from the
  DIRECT answers; placements at a value the answer gave or at a pose computed before, often an earlier
  answer's value: the sim's answers always give fresh values, so every conflict is one of its values), else, where the chats kept no answers (THINKING), of the value sets the answers left in the next
  prompt whose poses overlap (`value_sets_overlap / value_sets`); the cell's base row, else both bases
  pooled, with at least MIN_MEASURED answers or sets; else 0 (rovers, and blocked, where the reader skipped
  the one-line sections nearly all answers gave). The sim draws it once per answer that gives values,
  independently of the other kinds, so among the answers the planner accepts it keeps the measured share.
  The rate is what the model answered, not an outcome: whether such plans then fail is the engine's test;
- `num_samples_format_failures` per value -> `p_format` for samplers (the sim spoils a whole answer's values, so
  the unreadable values come in bunches but as many on average).

The sim draws an answer's kinds one after another (refusal, then a broken precondition, then an invalid action,
then a malformed answer) and the planner's check reports the first that fails, so the fitted probabilities are
the table's frequencies conditioned on the earlier kinds not having happened (`_sequential`): per answer that
carries a plan, whether its task had one or not, since the sim only draws them for a task with a plan.

Not mapped (they need answer kinds the sim does not have yet, or are the engine's doing): INTEGRATED's
`num_samples_format_failures` (the sim's `p_format` spoils the plan, not the values) and
`num_samples_not_optimistic`, `local_sampling_failures`, `num_backtracking_failures`. The table has no PDDL
format counter, so PDDL answers are never malformed.

Latency: a two-piece log-normal through the cell's p10, p50 and p90 (each pooled as the answer-weighted mean of
the rows' percentiles). These are percentiles over runs of a run's mean seconds per answer, so the draw is a run's
level, not an answer's: every answer of one run and component takes the level drawn once from the run's seed and
bound name (`run_level`), and runs spread as the table's runs did. Drawn per answer instead, a run's mean of many
answers would crowd the median, and no run would be as slow or as quick as the table's p10 and p90 ones. How single
answers spread within a run the table does not say; the sim keeps them at the run's level. Tokens: each answer reports the cell's mean output and thinking tokens
per answer (rounded) as its usage; prompt tokens are counted from the prompt itself, since they are the
protocol's, not the model's.
"""

from __future__ import annotations

import csv
import math
import random
import re
from collections.abc import Callable
from typing import NamedTuple
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import TYPE_CHECKING

from llmtamp.errors import ConfigError
from llmtamp.identity import DomainId
from llmtamp.sim.seeding import keyed_random

if TYPE_CHECKING:
    from llmtamp.sim.errormodel import ErrorModel

CALIBRATIONS = {"gemini-2.5-flash": "reference_llm_answers.csv"}  # name -> table in sim/data/ (README there)
# name -> its accepted INTEGRATED answers' unrefinable placements (sim/data/README.md; made by
# benchmarks/reference_integrated_refinement.py from the reference's chats)
REFINEMENT = {"gemini-2.5-flash": "reference_integrated_refinement.csv"}
MIN_MEASURED = 20  # answers (or value sets) a row needs for its own conflict rate; fewer: pooled over bases
COMPONENTS = ("pddl", "sampling", "integrated")
MODES = ("direct", "thinking")
CANDIDATES = {"blocked": 50, "packing": 50, "rovers": 25}  # values per sampler answer, by domain family
Z90 = 1.2815515655446004  # the standard normal's 90th percentile
PLANNER_COMPONENTS = {"pddl": ("pddl", "pddl+poses"), "sampling": ("poses",), "integrated": ("integrated",)}
_PLANNER = re.compile(r"(adaptive|bilevel)-(direct|thinking)-(pddl\+poses|pddl|poses|integrated)")
_NAME = re.compile(r"([a-z0-9][a-z0-9.-]*)(?:@([a-z0-9-]+)(?:/((adaptive|bilevel)(?:-[a-z+]+)*))?)?")


@dataclass(frozen=True)
class Cell:
    """What one (component, mode, domain) of a calibration answers: the sim's rates, latency and tokens."""

    answers: int  # the table's answers behind the fit
    frequencies: dict[str, float]  # the table's kind frequencies per answer (per value for p_collide)
    rates: dict[str, float]  # the error model's probabilities that reproduce them (p_refuse: refusals, `_refusal`)
    latency_p10: float
    latency_p50: float
    latency_p90: float
    output_tokens: int
    thinking_tokens: int

    def latency(self, rng: random.Random) -> float:
        """A run's seconds per answer: a two-piece log-normal through the cell's p10, p50 and p90 (the log spread
        below the median from p10, above it from p90)."""
        if self.latency_p50 <= 0:
            return 0.0
        z = rng.gauss(0.0, 1.0)
        edge = self.latency_p10 if z < 0 else self.latency_p90
        sigma = abs(math.log(max(edge, 1e-6) / self.latency_p50)) / Z90
        return self.latency_p50 * math.exp(z * sigma)


class Name(NamedTuple):
    """A calibrated model's name: `NAME`, `NAME@DOMAIN` or `NAME@DOMAIN/PLANNER` (what a run binds, `bind`);
    `base` is the planner's first part (adaptive, bilevel), `planner` the whole of it."""

    calibration: str
    domain: str | None
    base: str | None
    planner: str | None = None


def parse_name(body: str) -> Name | None:
    """The parts of a `sim:` body that names a calibration, else None (not one)."""
    m = _NAME.fullmatch(body.strip().lower())
    if not m or m.group(1) not in CALIBRATIONS:
        return None
    return Name(m.group(1), m.group(2), m.group(4), m.group(3))


def check(body: str) -> None:
    """ConfigError unless `body` names a calibration and, if given, a domain it can answer."""
    parsed = parse_name(body)
    if parsed is None:
        raise ConfigError(f"{body!r} is no calibrated model (known: {', '.join(CALIBRATIONS)})")
    if parsed.domain is not None:
        table_domain(parsed.calibration, parsed.domain)


@cache
def _rows(name: str) -> tuple[dict[str, str], ...]:
    text = resources.files("llmtamp.sim").joinpath("data", CALIBRATIONS[name]).read_text(encoding="utf-8")
    return tuple(csv.DictReader(text.splitlines()))


@cache  # asked on every request (ErrorModel.parse checks the name)
def table_domain(name: str, domain: str) -> str:
    """The table's domain that answers for `domain`: itself, else the nearest size of its family."""
    did = DomainId.parse(domain)
    known = {DomainId.parse(r["domain"]) for r in _rows(name)}
    family = [d for d in known if d.family == did.family]
    if not family:
        raise ConfigError(f"calibration {name!r} has no {did.family} domain (it has {', '.join(sorted(d.name for d in known))})")
    return min(family, key=lambda d: (abs(d.k - did.k), d.k)).name


def _sequential(freq: dict[str, float]) -> dict[str, float]:
    """Probabilities drawn in the sim's order (refuse, precondition, invalid, format) that give the frequencies
    of the first failure the planner's check finds (no plan, then an invalid action, then a precondition)."""
    refuse = freq["p_refuse"]
    invalid = freq["p_invalid"] / max(1e-12, 1 - refuse)
    precondition = freq["p_precondition"] / max(1e-12, 1 - refuse - freq["p_invalid"])
    fmt = freq["p_format"] / max(1e-12, 1 - refuse)
    out = {"p_refuse": refuse, "p_invalid": invalid, "p_precondition": precondition, "p_format": fmt,
           "p_collide": freq["p_collide"], "p_omit_values": freq["p_omit_values"], "p_conflict": freq["p_conflict"]}
    return {k: min(1.0, max(0.0, v)) for k, v in out.items()}


def _num(row: dict[str, str], key: str) -> float:
    raw = row.get(key, "")
    return float(raw) if raw not in ("", None) else 0.0


def _matching(name: str, component: str, mode: str, base: str | None, domain: str | None) -> list[dict[str, str]]:
    """The table's rows with answers of `component` in `mode` (of one base and domain where given)."""
    out = []
    for row in _rows(name):
        m = _PLANNER.fullmatch(row["planner"])
        if not m or m.group(2) != mode or m.group(3) not in PLANNER_COMPONENTS[component]:
            continue
        if (base is None or m.group(1) == base) and (domain is None or row["domain"] == domain) \
                and _num(row, f"{component}_answers") > 0:
            out.append(row)
    return out


def _refusal(name: str, component: str, mode: str, domain: str, base: str | None) -> float | None:
    """Refusals per answer of a task with a plan (see the module's docstring). For an ADAPTIVE run, its rows'
    no-plan answers beyond the structural ones, taken as the whole number of them every run of a row gave (its
    levels without a plan yet); otherwise the BILEVEL rows' no-plan rate. Of `domain`, else of every domain;
    None where the table has no such answers of the component and mode."""
    which = "adaptive" if base == "adaptive" else "bilevel"
    rows = _matching(name, component, mode, which, domain) or _matching(name, component, mode, which, None)
    refused = answered = 0.0
    for r in rows:
        no_plans, runs = _num(r, "num_no_plans_returned"), _num(r, "runs")
        structural = runs * math.floor(no_plans / runs) if which == "adaptive" and runs else 0.0
        refused += no_plans - structural
        answered += _num(r, f"{component}_answers") - structural
    return refused / answered if answered > 0 else None


@cache
def _refinement_rows(name: str) -> tuple[dict[str, str], ...]:
    table = REFINEMENT.get(name)
    if table is None:
        return ()
    text = resources.files("llmtamp.sim").joinpath("data", table).read_text(encoding="utf-8")
    return tuple(csv.DictReader(text.splitlines()))


def _measured(rows: list[dict[str, str]]) -> float | None:
    """The rows' share of accepted answers placing blocks whose placements conflict: read from the answers where
    the chats kept them (DIRECT), else from the value sets the answers left in the next prompt (THINKING: the
    reference kept only the model's thoughts); None with fewer than MIN_MEASURED of either."""
    replayed = sum(_num(r, "accepted_placing") for r in rows)
    if replayed >= MIN_MEASURED:
        return sum(_num(r, "conflict_placing") for r in rows) / replayed
    sets = sum(_num(r, "value_sets") for r in rows)
    if sets >= MIN_MEASURED:
        return sum(_num(r, "value_sets_overlap") for r in rows) / sets
    return None


def _own_or_pooled(name: str, mode: str, domain: str, base: str | None,
                   rate: Callable[[list[dict[str, str]]], float | None]) -> float | None:
    """`rate` of the refinement rows of a base (of mode and table domain), else of both bases pooled."""
    rows = [r for r in _refinement_rows(name) if r["mode"] == mode and r["domain"] == domain]
    own = rate([r for r in rows if r["base"] == base]) if base else None
    return own if own is not None else rate(rows)


def conflict_rate(name: str, mode: str, domain: str, base: str | None) -> float:
    """`p_conflict` of an INTEGRATED cell: its base's row, else both bases' rows pooled, else 0 (rovers: the
    reference's chats give configurations, not placements)."""
    rate = _own_or_pooled(name, mode, domain, base, _measured)
    return rate if rate is not None else 0.0


def _omitted(rows: list[dict[str, str]]) -> float | None:
    plans = sum(_num(r, "hash_plans") for r in rows)
    return sum(_num(r, "hash_plans_without_values") for r in rows) / plans if plans >= MIN_MEASURED else None


def _checked_values(name: str, mode: str, domain: str) -> float | None:
    """The value lines the reference's reader checked in the chats of both bases (None below MIN_MEASURED)."""
    values = sum(_num(r, "checked_values") for r in _refinement_rows(name) if r["mode"] == mode and r["domain"] == domain)
    return values if values >= MIN_MEASURED else None


@cache
def cell(name: str, component: str, mode: str, domain: str, base: str | None = None) -> Cell | None:
    """The fitted cell, or None where the table has no answers of `component` (MODEL, other prompts)."""
    if component not in COMPONENTS:
        return None
    where = table_domain(name, domain)
    rows = _matching(name, component, mode, None, where)
    if not rows:
        return None
    total = lambda key: sum(_num(r, key) for r in rows)  # noqa: E731 - a local shorthand
    answers = total(f"{component}_answers")
    bad = total("num_samples_in_collision") + total("num_samples_not_stable")
    omit = min(1.0, total("num_no_samples_returned") / answers) if component == "integrated" else 0.0
    if component == "integrated":  # read from the answers where the chats kept them (the table's is an upper bound)
        measured = _own_or_pooled(name, mode, where, base, _omitted)
        omit = measured if measured is not None else omit
    checked = _checked_values(name, mode, where) if component == "integrated" else None
    if component == "sampling":
        values = answers * CANDIDATES[DomainId.parse(where).family]
    elif checked is not None:  # INTEGRATED: the value lines the reference checked, counted in its chats
        values = checked
    else:  # INTEGRATED: one value per answer that gave any, at least as many as the per-value counters flagged
        flagged = bad + total("num_samples_format_failures") + total("num_samples_not_optimistic")
        values = max(answers * (1 - omit), flagged)
    plans = component != "sampling"
    freq = {
        "p_refuse": total("num_no_plans_returned" if plans else "num_no_samples_returned") / answers,
        "p_invalid": total("num_invalid_actions") / answers if plans else 0.0,
        "p_precondition": (total("num_preimages_not_achieved") + total("num_axioms_not_achieved")) / answers if plans else 0.0,
        "p_format": total("num_samples_format_failures") / values if component == "sampling" else 0.0,
        "p_collide": bad / values if component != "pddl" and values else 0.0,
        "p_omit_values": omit,
        "p_conflict": conflict_rate(name, mode, where, base) if component == "integrated" else 0.0,
    }
    timed = [r for r in rows if r.get(f"{component}_s_per_answer_p50")]
    weight = sum(_num(r, f"{component}_answers") for r in timed)
    pct = {q: sum(_num(r, f"{component}_answers") * _num(r, f"{component}_s_per_answer_{q}") for r in timed) / weight
           if weight else 0.0 for q in ("p10", "p50", "p90")}
    rates = _sequential(freq)
    refusal = _refusal(name, component, mode, where, base) if plans else None
    if refusal is not None:
        rates["p_refuse"] = min(1.0, refusal)
    return Cell(int(answers), freq, rates, pct["p10"], pct["p50"], pct["p90"],
                round(total(f"{component}_output_tokens") / answers), round(total(f"{component}_thinking_tokens") / answers))


def bound(body: str) -> Name:
    """A bound name `NAME@DOMAIN[/PLANNER]`; ConfigError for an unbound or unknown one."""
    parsed = parse_name(body)
    if parsed is None:
        raise ConfigError(f"{body!r} is no calibrated model")
    if parsed.domain is None:
        raise ConfigError(f"calibrated model {body!r} needs its domain: sim:{parsed.calibration}@DOMAIN "
                          "(a run binds its own)")
    return parsed


def resolve(body: str, component: str, mode: str) -> Cell | None:
    """The cell answering one request to `sim:BODY` (a bound calibration name)."""
    name = bound(body)
    return cell(name.calibration, component, mode, name.domain or "", name.base)


def run_level(seed: int | None, model: str, component: str, mode: str) -> random.Random:
    """The random stream of a run's latency level: one per (seed, bound name, component, mode), so every answer of
    a run shares it and two planners bound to one domain do not (the bound name carries the planner)."""
    return keyed_random([seed, model, component, mode])


def draw(em: ErrorModel, component: str, mode: str, seed: int | None) -> tuple[float, int, int] | None:
    """(seconds, output tokens, thinking tokens) of one answer of a calibrated model of a run with `seed`: its
    run's latency level (`run_level`) and the cell's tokens; None for any other model or a component without data."""
    if not em.calibration:
        return None
    c = resolve(em.calibration, component, mode)
    if c is None:
        return None
    return c.latency(run_level(seed, em.calibration, component, mode)), c.output_tokens, c.thinking_tokens
