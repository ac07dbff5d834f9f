"""Calibrated simulated models (`sim:gemini-2.5-flash`): names, the table's fit, and long runs of answers that
reproduce the table's kind frequencies within sampling error (judged by the planner's own answer checks)."""

from __future__ import annotations

import csv
import random
import re
from importlib import resources

import pytest
from scipy import stats

from llmtamp.errors import ConfigError
from llmtamp.llm_planners.pddl_planner import check_plan_answer
from llmtamp.sim import calibration, errormodel
from llmtamp.sim.answer import respond
from llmtamp.sim.errormodel import ErrorModel
from llmtamp.sim.pddl_task import read_task
from llmtamp.sim.server import BadRequest, complete

NAME = "gemini-2.5-flash"
P_MIN = 1e-4  # a correct fit fails a test this strict once in 10,000 draws of the whole run


def test_names_bind_and_fall_back():
    assert ErrorModel.parse(f"sim:{NAME}").calibration == NAME
    assert ErrorModel.parse(f"sim:{NAME}@packing-4").calibration == f"{NAME}@packing-4"
    assert errormodel.bind(f"sim:{NAME}", "rovers-3") == f"sim:{NAME}@rovers-3"
    assert errormodel.bind(f"sim:{NAME}@blocked", "rovers-3") == f"sim:{NAME}@blocked"  # an explicit domain stays
    assert errormodel.bind("sim:p_invalid=0.1", "rovers-3") == "sim:p_invalid=0.1"
    assert errormodel.bind(f"sim:{NAME}", "blocked", "adaptive") == f"sim:{NAME}@blocked/adaptive"
    assert calibration.parse_name(f"{NAME}@blocked/bilevel") == (NAME, "blocked", "bilevel", "bilevel")
    bound = errormodel.bind(f"sim:{NAME}", "blocked", "adaptive", "adaptive-thinking-pddl+poses")
    assert bound == f"sim:{NAME}@blocked/adaptive-thinking-pddl+poses"
    assert calibration.parse_name(bound[len("sim:"):]) == (NAME, "blocked", "adaptive", "adaptive-thinking-pddl+poses")
    assert errormodel.bind(f"sim:{NAME}", "blocked", "adaptive", "bilevel-direct-pddl") == f"sim:{NAME}@blocked/adaptive"
    assert calibration.parse_name(f"{NAME}@blocked/focused") is None  # the table has ADAPTIVE and BILEVEL rows only
    assert calibration.table_domain(NAME, "rovers-1") == "rovers-2"  # the nearest size of the family
    assert calibration.table_domain(NAME, "packing-9") == "packing-5"
    for bad in (f"sim:{NAME}@kitchen", f"sim:{NAME},latency=1", "sim:gemini-9"):
        with pytest.raises(ConfigError, match="simulated model"):
            ErrorModel.parse(bad)


def test_a_calibrated_model_is_no_point_of_the_sensitivity_plots():
    from llmtamp.analysis.sensitivity import error_axis

    assert error_axis(f"sim:{NAME}") == [] and error_axis(f"sim:{NAME}@blocked") == []
    assert error_axis("sim:ideal") != []


def test_an_unbound_name_is_a_bad_request_to_the_server(planners):
    with pytest.raises(BadRequest, match="needs its domain"):
        complete({"model": f"sim:{NAME}", "messages": [{"role": "user", "content": "hi"}]}, planners)


def _table():
    text = resources.files("llmtamp.sim").joinpath("data", "reference_llm_answers.csv").read_text()
    return list(csv.DictReader(text.splitlines()))


def test_cells_pool_the_rows_of_their_component_and_the_pddl_poses_rows_give_no_sampler_rates():
    rows = _table()
    pddl = [r for r in rows if r["domain"] == "blocked" and re.fullmatch(r"\w+-direct-pddl(\+poses)?", r["planner"])]
    c = calibration.cell(NAME, "pddl", "direct", "blocked")
    assert c.answers == sum(int(r["pddl_answers"]) for r in pddl) and len(pddl) == 4
    assert c.frequencies["p_refuse"] == pytest.approx(sum(int(r["num_no_plans_returned"]) for r in pddl) / c.answers)
    poses = [r for r in rows if r["domain"] == "packing-4" and r["planner"].endswith("-thinking-poses")]
    s = calibration.cell(NAME, "sampling", "thinking", "packing-4")
    assert s.answers == sum(int(r["sampling_answers"]) for r in poses)  # not the +poses rows' counters
    bad = sum(int(r["num_samples_in_collision"]) + int(r["num_samples_not_stable"]) for r in poses)
    assert s.frequencies["p_collide"] == pytest.approx(bad / (s.answers * 50))
    assert calibration.cell(NAME, "model", "direct", "blocked") is None  # no data: answers ideally
    thinking = calibration.cell(NAME, "pddl", "thinking", "rovers-2")
    assert thinking.thinking_tokens > 1000 and c.thinking_tokens == 0
    assert thinking.latency_p10 < thinking.latency_p50 < thinking.latency_p90


def _no_plan_rate(rows: list[dict[str, str]], component: str) -> float:
    return sum(int(r["num_no_plans_returned"]) for r in rows) / sum(int(r[f"{component}_answers"]) for r in rows)


def test_the_refusal_rate_comes_from_bilevel_rows_where_every_task_has_a_plan():
    rows = _table()
    # ADAPTIVE's rows hold its structural no-plan answers (about two per packing run, whatever the mode); BILEVEL's
    # optimistic tasks always have a plan, so its rows count refusals alone, and the cell's p_refuse is their rate
    for component, mode, domain in (("pddl", "direct", "packing-4"), ("integrated", "thinking", "blocked")):
        suffix = r"(\+poses)?" if component == "pddl" else ""
        bilevel = [r for r in rows if r["domain"] == domain and re.fullmatch(rf"bilevel-{mode}-{component}{suffix}", r["planner"])]
        adaptive = [r for r in rows if r["domain"] == domain and re.fullmatch(rf"adaptive-{mode}-{component}{suffix}", r["planner"])]
        c = calibration.cell(NAME, component, mode, domain)
        assert c.rates["p_refuse"] == pytest.approx(_no_plan_rate(bilevel, component))
        assert c.rates["p_refuse"] < _no_plan_rate(adaptive, component) / 4 < c.frequencies["p_refuse"]
    # rovers has no BILEVEL rows: the BILEVEL rate of the component and mode over every domain
    every = [r for r in rows if re.fullmatch(r"bilevel-thinking-pddl(\+poses)?", r["planner"])]
    assert calibration.cell(NAME, "pddl", "thinking", "rovers-3").rates["p_refuse"] == pytest.approx(_no_plan_rate(every, "pddl"))
    assert calibration.cell(NAME, "sampling", "direct", "rovers-2").rates["p_refuse"] == pytest.approx(
        calibration.cell(NAME, "sampling", "direct", "rovers-2").frequencies["p_refuse"])  # samplers: their own rows


def test_an_adaptive_run_refuses_as_the_adaptive_rows_did_beyond_their_structural_answers():
    rows = _table()
    # every blocked ADAPTIVE-THINKING-PDDL(+POSES) run gave exactly two no-plan answers (its levels without a
    # plan): Gemini did not refuse there, where BILEVEL's rows (the default) refuse 6.5 % of their answers
    thinking = [r for r in rows if r["domain"] == "blocked" and re.fullmatch(r"adaptive-thinking-pddl(\+poses)?", r["planner"])]
    assert all(int(r["num_no_plans_returned"]) == 2 * int(r["runs"]) for r in thinking)
    assert calibration.cell(NAME, "pddl", "thinking", "blocked", "adaptive").rates["p_refuse"] == 0
    assert calibration.cell(NAME, "pddl", "thinking", "blocked", "bilevel").rates["p_refuse"] > 0.05
    # a row with one answer beyond two per run (adaptive-direct-pddl blocked: 101 of 50 runs) counts that one
    direct = [r for r in rows if r["domain"] == "blocked" and re.fullmatch(r"adaptive-direct-pddl(\+poses)?", r["planner"])]
    extra = sum(int(r["num_no_plans_returned"]) - 2 * int(r["runs"]) for r in direct)
    answers = sum(int(r["pddl_answers"]) - 2 * int(r["runs"]) for r in direct)
    assert calibration.cell(NAME, "pddl", "direct", "blocked", "adaptive").rates["p_refuse"] == pytest.approx(extra / answers)


def test_drawn_latencies_have_the_cells_percentiles():
    c = calibration.cell(NAME, "sampling", "thinking", "rovers-2")
    rng = random.Random(1)
    draws = sorted(c.latency(rng) for _ in range(20000))
    for q, want in ((0.1, c.latency_p10), (0.5, c.latency_p50), (0.9, c.latency_p90)):
        assert draws[int(q * len(draws))] == pytest.approx(want, rel=0.05)


def test_a_run_keeps_one_latency_level_and_runs_spread_as_the_tables_runs():
    """The table's percentiles are over runs' mean seconds per answer: every answer of a run takes the run's level,
    drawn from its seed and bound name, and the levels of many runs have the table's p10/p50/p90."""
    em = ErrorModel.parse(f"sim:{NAME}@packing-4/adaptive-direct-poses")
    first = calibration.draw(em, "sampling", "direct", 7)
    assert first is not None and first == calibration.draw(em, "sampling", "direct", 7)  # every answer of the run
    other = ErrorModel.parse(f"sim:{NAME}@packing-4/adaptive-direct-pddl+poses")
    assert calibration.draw(other, "sampling", "direct", 7) != first  # another planner's run on the same seed
    c = calibration.cell(NAME, "sampling", "direct", "packing-4", "adaptive")
    levels = sorted(calibration.draw(em, "sampling", "direct", seed)[0] for seed in range(4000))  # type: ignore[index]
    for q, want in ((0.1, c.latency_p10), (0.5, c.latency_p50), (0.9, c.latency_p90)):
        assert levels[int(q * len(levels))] == pytest.approx(want, rel=0.1)


# ---- long runs: the planner's checks on many simulated answers find the table's frequencies ----------------
PDDL_SYSTEM = """You are a planner. Domain:
(:action move :parameters (?a ?b) :precondition (and (at ?a) (road ?a ?b)) :effect (and (at ?b) (not (at ?a))))
(:action load :parameters (?p ?a) :precondition (and (at ?a) (pkg ?p ?a)) :effect (and (held ?p) (not (pkg ?p ?a))))
Answer with the header --Plan--: followed by one action per line."""
PDDL_USER = """Initial state:
(at l0)
(road l0 l1)
(road l1 l2)
(road l2 l3)
(pkg p l3)
Goal:
(held p)
Valid ground action instances (5):
(move l0 l1)
(move l1 l2)
(move l2 l3)
(move l1 l0)
(load p l3)
"""


def test_a_long_run_of_pddl_answers_reproduces_the_tables_frequencies(planners):
    c = calibration.cell(NAME, "pddl", "direct", "blocked")
    task = read_task(PDDL_SYSTEM, PDDL_USER)
    messages = [{"role": "system", "content": PDDL_SYSTEM}, {"role": "user", "content": PDDL_USER}]
    kinds = {"no_plan": 0, "invalid_action": 0, "precondition": 0, "ok": 0}
    n = 400
    for seed in range(n):
        text = respond(f"sim:{NAME}@blocked", "direct", seed, messages, planners).text
        kinds[check_plan_answer(text, set(task.ground), task.domain, task.problem).kind] += 1
    f, refuse = c.frequencies, c.rates["p_refuse"]
    # refusals at the BILEVEL rate; the answers with a plan at the table's kinds per answer with a plan
    planned = 1 - f["p_refuse"]
    want = [refuse, (1 - refuse) * f["p_invalid"] / planned, (1 - refuse) * f["p_precondition"] / planned]
    expected = [n * p for p in want] + [n * (1 - sum(want))]
    got = [kinds["no_plan"], kinds["invalid_action"], kinds["precondition"], kinds["ok"]]
    assert stats.chisquare(got, expected).pvalue > P_MIN, (got, expected)
    # and the ideal model on the same answers makes none of these errors (the test can tell them apart)
    ideal = respond("sim:ideal", "direct", 0, messages, planners).text
    assert check_plan_answer(ideal, set(task.ground), task.domain, task.problem).kind == "ok"


INTEGRATED_SYSTEM = PDDL_SYSTEM + "\nThen write the header --Values--: and one line per '#' value of the plan."


def test_a_long_run_of_integrated_answers_leaves_values_out_at_the_tables_rate(planners):
    c = calibration.cell(NAME, "integrated", "thinking", "blocked")
    # the table's no-samples answers per answer, as the reference counted them (capped at one per answer)
    rows = [r for r in _table() if r["domain"] == "blocked" and r["planner"].endswith("-thinking-integrated")]
    table = sum(int(r["num_no_samples_returned"]) for r in rows) / sum(int(r["integrated_answers"]) for r in rows)
    assert c.rates["p_omit_values"] == pytest.approx(min(1.0, table)) and 0 < table < 1
    messages = [{"role": "system", "content": INTEGRATED_SYSTEM}, {"role": "user", "content": PDDL_USER}]
    n, planned, omitted = 400, 0, 0
    for seed in range(n):
        text = respond(f"sim:{NAME}@blocked", "thinking", seed, messages, planners).text
        if "--Plan--:" in text:
            planned += 1
            omitted += "--Values--:" not in text
    assert planned > n / 2
    assert stats.binomtest(omitted, planned, c.rates["p_omit_values"]).pvalue > P_MIN, (omitted, planned, c.rates)
    assert "--Values--:" in respond("sim:ideal", "thinking", 0, messages, planners).text  # the ideal model gives them


def _refinement_rows():
    text = resources.files("llmtamp.sim").joinpath("data", calibration.REFINEMENT[NAME]).read_text()
    return list(csv.DictReader(text.splitlines()))


def test_integrated_collisions_are_per_value_the_reference_checked():
    rows = [r for r in _table() if r["domain"] == "packing-3" and r["planner"].endswith("-direct-integrated")]
    total = lambda key: sum(int(r[key]) for r in rows)  # noqa: E731 - a local shorthand
    c = calibration.cell(NAME, "integrated", "direct", "packing-3")
    bad = total("num_samples_in_collision") + total("num_samples_not_stable")
    # the value lines the reference's reader checked, counted in the DIRECT chats (both bases)
    checked = sum(int(r["checked_values"]) for r in _refinement_rows() if (r["mode"], r["domain"]) == ("direct", "packing-3"))
    assert c.frequencies["p_collide"] == pytest.approx(bad / checked) and bad < checked
    # THINKING chats kept no answers: one value per answer that gave any, at least as many as were flagged
    rows = [r for r in _table() if r["domain"] == "packing-3" and r["planner"].endswith("-thinking-integrated")]
    c = calibration.cell(NAME, "integrated", "thinking", "packing-3")
    answers, omit = total("integrated_answers"), c.rates["p_omit_values"]
    flagged = sum(total(k) for k in ("num_samples_in_collision", "num_samples_not_stable",
                                     "num_samples_format_failures", "num_samples_not_optimistic"))
    bad = total("num_samples_in_collision") + total("num_samples_not_stable")
    assert c.frequencies["p_collide"] == pytest.approx(bad / max(answers * (1 - omit), flagged))


def test_integrated_answers_leave_values_out_as_the_chats_show_where_they_kept_the_answers():
    row = next(r for r in _refinement_rows() if (r["base"], r["mode"], r["domain"]) == ("adaptive", "direct", "packing-3"))
    c = calibration.cell(NAME, "integrated", "direct", "packing-3", "adaptive")
    assert c.rates["p_omit_values"] == pytest.approx(int(row["hash_plans_without_values"]) / int(row["hash_plans"]))
    assert c.rates["p_omit_values"] < 0.1  # the table's counter (its upper bound) is near 1 per answer here


SIGHT_SYSTEM = """You are an expert in geometric reasoning: you find base positions (x y) from which a rover sees a target.
Maximum distance from the rover to the target: 2.
Fixed obstacles ((lower_x, lower_y), (upper_x, upper_y)):
  wall_north: ((-2.550, 2.450), (2.550, 2.550))
  rock: ((0.400, -0.600), (1.400, 0.400))
Give 25 positions per request. Then write the header line
Positions:
followed by one position per line, (x, y), for example
(0.1, 0.2)
"""
SIGHT_USER = ("Request 1: The base of rover v0 can only be placed within x in [-2.5, 2.5], y in [-2.5, 2.5], theta in "
              "[-pi, pi].\nTarget point: (0.900, -0.100, 0.200) (o1); the base must be within 2 of it\n\n"
              "Give 25 positions (x, y) under the header Positions:")
OBSTACLES = [((-2.55, 2.45), (2.55, 2.55)), ((0.4, -0.6), (1.4, 0.4))]


def _positions(text: str) -> list[tuple[float, float]] | None:
    body = text.split("Positions:", 1)[1]
    out = []
    for m in re.findall(r"\(([^()]*)\)", body):
        try:
            x, y = (float(v) for v in m.split(","))
        except ValueError:
            return None  # one unreadable value spoils the answer's reading
        out.append((x, y))
    return out


def test_a_long_run_of_sampler_answers_reproduces_the_tables_per_value_rates(planners):
    c = calibration.cell(NAME, "sampling", "direct", "rovers-2")
    messages = [{"role": "system", "content": SIGHT_SYSTEM}, {"role": "user", "content": SIGHT_USER}]
    n, refused, unreadable, values, inside = 600, 0, 0, 0, 0
    for seed in range(n):
        got = _positions(respond(f"sim:{NAME}@rovers-2", "direct", seed, messages, planners).text)
        if got == []:
            refused += 1
            continue
        if got is None:
            unreadable += 1
            continue
        assert len(got) == calibration.CANDIDATES["rovers"]
        values += len(got)
        inside += sum(any(lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] for lo, hi in OBSTACLES) for x, y in got)
    assert stats.binomtest(refused, n, c.frequencies["p_refuse"]).pvalue > P_MIN, (refused, n, c.frequencies)
    # the sim spoils a whole answer's values at once: answers are unreadable at the per-value rate
    assert stats.binomtest(unreadable, n - refused, c.rates["p_format"]).pvalue > P_MIN, (unreadable, n, c.rates)
    assert stats.binomtest(inside, values, c.frequencies["p_collide"]).pvalue > P_MIN, (inside, values, c.frequencies)


def test_a_calibrated_answer_bills_the_cells_tokens(planners):
    c = calibration.cell(NAME, "sampling", "direct", "rovers-2")
    body = {"model": f"sim:{NAME}@rovers-2", "seed": 3, "reasoning_effort": "minimal",
            "messages": [{"role": "system", "content": SIGHT_SYSTEM}, {"role": "user", "content": SIGHT_USER}]}
    usage = complete(body, planners)["usage"]  # waits the drawn latency (a few seconds) for real
    assert usage["completion_tokens"] == c.output_tokens
    assert usage["completion_tokens_details"]["reasoning_tokens"] == 0
