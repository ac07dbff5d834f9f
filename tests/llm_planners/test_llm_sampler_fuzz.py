"""Fuzzing the POSES and MODEL answer handling: any text is a classified, counted outcome, never a crash."""

from __future__ import annotations

from functools import lru_cache

from hypothesis import HealthCheck, given, settings, strategies as st

from llmtamp.domains import make_domain
from llmtamp.llm.scripted import ScriptedModel
from llmtamp.llm_planners import model_design as M
from llmtamp.llm_planners.sampler import HEADER, LlmSampler
from llmtamp.llm_planners.context import FailureCounters

NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(repr),
    st.floats(-3, 3).map(lambda v: f"{v:.3f}"),
    st.sampled_from(["1e308", "-1e308", "1e-320", "nan", "inf", "0x10", "1/2", "", "-", ".", "1,5", "3.0.1"]),
)
SEP = st.sampled_from([", ", " ", ",", " , ", "\t"])
TUPLE = st.builds(
    lambda nums, sep, wrap, marker: marker + wrap[0] + sep.join(nums) + wrap[1],
    st.lists(NUMBER, min_size=0, max_size=4),
    SEP,
    st.sampled_from([("(", ")"), ("[", "]"), ("", ""), ("((", "))"), ("(", "")]),
    st.sampled_from(["", "- ", "1. ", "* ", "**", "Step 2: "]),
)
LINE = st.one_of(TUPLE, TUPLE, st.text(max_size=40), st.sampled_from(["none", "None.", "```", "Note: careful", HEADER]))
ANSWER = st.builds(
    lambda before, header, lines, after: "\n".join([before, header, *lines, after]),
    st.text(max_size=60),
    st.sampled_from([HEADER, f"**{HEADER}**", "### Candidates:", "Candidates", "Placements:", ""]),
    st.lists(LINE, max_size=8),
    st.text(max_size=30),
)


@lru_cache(maxsize=None)
def _domain(name: str):
    return make_domain(name, 0)


def _check_answer(name: str, stream: str, inputs: tuple, text: str) -> None:
    domain = _domain(name)
    spec = domain.llm_samplers[stream]
    counters = FailureCounters()
    sampler = LlmSampler(spec, domain, ScriptedModel([]), counters, "direct", 0)
    verdict = sampler.evaluate(inputs, text)
    counted = sum(counters.sampling.values()) + sum(counters.pddl.values())
    # one feedback line per counted failure or accepted value; nothing vanishes silently
    assert len(verdict.feedback) == counted + len(verdict.outputs)
    assert counted + len(verdict.outputs) >= 1
    for outputs in verdict.outputs:
        assert spec.check(inputs, outputs).ok


@settings(max_examples=450, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ANSWER)
def test_placement_answers_are_always_classified(text):
    _check_answer("packing-3", "sample-pose", ("b2", "plate"), text)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ANSWER)
def test_rover_answers_are_always_classified(text):
    _check_answer("rovers-2", "com-inv-visible", ("v1", "lander"), text)


@lru_cache(maxsize=None)
def _model_parts():
    domain = _domain("packing-3")
    cat = M.catalog(domain)
    real = domain.problem
    init = "\n".join(f"(AtPose b{i + 1} p{i})" for i in range(3))
    good = "\n".join([
        "--Domain--:", real.domain_pddl, "--Streams--:", real.stream_pddl,
        "--Mapping--:", *(f"{k} -> {k}" for k in real.stream_map),
        "--Init--:", init, "--Goal--:", "(On b1 plate)",
    ])
    return domain, cat, good


@st.composite
def mutated_designs(draw):
    _, _, good = _model_parts()
    text = good
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 40)))
        op = draw(st.sampled_from(["delete", "insert", "replace"]))
        junk = draw(st.text(alphabet=st.sampled_from(list("()?-: abcxyz01\n;.>=")), max_size=12))
        text = text[:i] + ("" if op == "delete" else junk) + (text[j:] if op != "insert" else text[i:])
    return text


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(mutated_designs(), st.text(max_size=200), st.builds(lambda t: "--Cannot--:" + t, st.text(max_size=20))))
def test_design_answers_are_accepted_or_rejected_with_reasons(text):
    _, cat, _ = _model_parts()
    try:
        design = M.parse_design(text, cat)
    except M.DesignRejected as exc:
        assert exc.problems and all(isinstance(p, str) and p for p in exc.problems)
        return
    assert set(design.mapping.values()) <= set(cat.functions)  # only names from the list are ever bound
    assert set(design.problem.stream_map) == set(design.mapping)
