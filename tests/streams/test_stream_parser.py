"""The stream-file reader: PDDLStream's rules for each entry, located errors, and fuzzing that only ParseError escapes."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from llmtamp.errors import ParseError
from llmtamp.examples import blocksworld, pick_place_1d
from llmtamp.pddl import parse_domain
from llmtamp.pddl.model import Atom, FuncTerm
from llmtamp.streams.parser import parse_streams

DOMAIN = parse_domain(pick_place_1d.DOMAIN)


def _wrap(body: str) -> str:
    return f"(define (stream s)\n{body}\n)"


def _error(text: str, domain=None) -> ParseError:
    with pytest.raises(ParseError) as info:
        parse_streams(text, domain, file="streams.pddl")
    return info.value


def test_reads_the_example_streams_with_their_kinds():
    sf = parse_streams(pick_place_1d.STREAMS, DOMAIN)
    assert sf.name == "pick-place-1d"
    kinds = {s.name: s.kind for s in sf.streams}
    assert kinds == {"sample-region": "stream", "inverse-kinematics": "stream", "test-cfree": "test", "distance": "function"}
    region = sf.get("sample-region")
    assert region.inputs == ("?b", "?r") and region.outputs == ("?p",)
    assert region.domain == (Atom("block", ("?b",)), Atom("region", ("?r",)))
    assert region.certified == (Atom("pose", ("?b", "?p")), Atom("contained", ("?b", "?p", "?r")))
    assert sf.get("test-cfree").is_test and not region.is_test
    assert sf.get("distance").head == FuncTerm("distance", ("?q1", "?q2"))
    assert sf.get("nothing") is None


def test_predicate_rule_and_single_atom_domains():
    sf = parse_streams(_wrap(
        "(:predicate (Blocked ?a ?b) (and (Block ?a) (Block ?b)))\n"
        "(:rule :inputs (?a) :domain (Block ?a) :certified (Region ?a))\n"
        "(:stream gen :inputs () :domain () :outputs (?x) :certified (Block ?x))"))
    pred, rule, gen = sf.streams
    assert pred.kind == "predicate" and pred.certified == (Atom("blocked", ("?a", "?b")),) and pred.is_test
    assert rule.kind == "rule" and rule.certified == (Atom("region", ("?a",)),) and rule.is_test
    assert gen.inputs == () and gen.domain == () and gen.outputs == ("?x",)


def test_constants_are_allowed_in_conjunctions():
    sf = parse_streams(_wrap("(:stream g :inputs (?b) :domain (and (Block ?b) (Region goal)) :outputs (?p) "
                             ":certified (Contained ?b ?p goal))"), DOMAIN)
    assert sf.streams[0].domain[1] == Atom("region", ("goal",))


def test_a_stream_with_fluents_and_outputs_is_read():
    (s,) = parse_streams(_wrap("(:stream g :inputs (?a) :domain (Block ?a) :fluents (AtPose) :outputs (?p) "
                               ":certified (Pose ?a ?p))"), DOMAIN).streams
    assert (s.kind, s.inputs, s.outputs, s.fluents) == ("stream", ("?a",), ("?p",), ("atpose",))


@pytest.mark.parametrize(
    "entry, message",
    [
        ("(:stream g :inputs (?a ?a) :domain (Block ?a) :outputs (?p) :certified (Pose ?a ?p))", "duplicate parameter ?a"),
        ("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p ?p) :certified (Pose ?a ?p))", "duplicate parameter ?p"),
        ("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?a) :certified (Block ?a))", "overlap: ?a"),
        ("(:stream g :inputs (?a) :domain (Pose ?a ?p) :outputs (?p) :certified (Pose ?a ?p))", "may only use ?a; got ?p"),
        ("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p) :certified (Kin ?a ?p ?q))", "got ?q"),
        ("(:stream g :inputs (?a) :domain (or (Block ?a) (Region ?a)) :outputs (?p) :certified (Pose ?a ?p))", "no 'or'"),
        ("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p) :certified (not (Pose ?a ?p)))", "no 'not'"),
        ("(:stream g :inputs (?a) :domain (exists (?b) (Block ?b)) :outputs (?p) :certified (Pose ?a ?p))", "no 'exists'"),
        ("(:stream g :inputs (?a) :domain (and (Block ?a) (and (Region ?a))) :outputs (?p) :certified (Pose ?a ?p))", "no 'and'"),
        ("(:stream g :inputs (a) :domain (Block a) :outputs (?p) :certified (Pose a ?p))", "must hold ?variables"),
        ("(:stream g :inputs ?a :domain (Block ?a) :outputs (?p) :certified (Pose ?a ?p))", "must be a list"),
        ("(:stream g :inputs (?a) :domain Block :outputs (?p) :certified (Pose ?a ?p))", "conjunction of atoms"),
        ("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p))", "certifies nothing"),
        ("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p) :certified (Pose ?a ?p) :inputs (?b))", "duplicate :inputs"),
        ("(:stream g :inputs (?a) :domian (Block ?a) :outputs (?p) :certified (Pose ?a ?p))", "unexpected ':domian'"),
        ("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p) :certified)", "missing value after :certified"),
        ("(:stream)", "needs a name"),
        ("(:stream g :inputs (?a) :domain (Blok ?a) :outputs (?p) :certified (Blok ?a ?p))", "'blok' takes 1 arguments"),
        ("(:stream g :inputs (?a) :domain (Block ?a ?a) :outputs (?p) :certified (Pose ?a ?p))", "takes 1 arguments"),
        ("(:function Distance)", "expected (:function (NAME ?args) DOMAIN)"),
        ("(:function (Distance ?q ?q) (Conf ?q))", "duplicate parameter ?q"),
        ("(:function (Distance ?q1 ?q2) (Conf ?q3))", "got ?q3"),
        ("(:rule :inputs (?a) :domain (Block ?a) :outputs (?b) :certified (Block ?b))", "unexpected ':outputs'"),
        ("(:rule :inputs (?a) :domain (Block ?a))", "rule certifies nothing"),
        ("(:optimizer)", "(:optimizer NAME ...) needs a name"),
        ("(:optimizer o)", "optimizer 'o' has no :variables and no :constraint"),
        ("(:optimizer o (:objects ?x))", "unknown optimizer entry ':objects'"),
        ("(:optimizer o x)", "an optimizer holds (:variables ...)"),
        ("(:optimizer o (:variables () :graph (Ok)))", ":variables needs at least one ?variable"),
        ("(:optimizer o (:variables (?x) :inputs (?b)))", "certify nothing (give :graph)"),
        ("(:optimizer o (:variables (?x) :graph (Val ?x) :outputs (?y)))", "unexpected ':outputs'"),
        ("(:optimizer o (:variables (?x) :inputs (?x) :graph (Val ?x)))", "inputs and variables overlap: ?x"),
        ("(:optimizer o (:variables (?x) :inputs (?b) :domain (Block ?x) :graph (Val ?x)))", "got ?x"),
        ("(:optimizer o (:variables (?x) :graph (Val ?x ?y)))", "got ?y"),
        ("(:optimizer o (:constraint ge :necessary (Val ?a)))", ":constraint must be one atom"),
        ("(:optimizer o (:constraint (ge ?a 5)))", "must hold ?variables, got '5'"),
        ("(:optimizer o (:constraint (ge ?a ?b) :necessary (Val ?c)))", "got ?c"),
        ("(:optimizer o (:constraint (ge ?a ?b)) (:constraint (ge ?b ?a)))", "duplicate external 'o-ge'"),
        ("(:optimizer o (:constraint (ge ?a ?b)) (:objective cost))", ":objective 'cost' is not a :function"),
        ("(:optimizer o (:constraint (ge ?a ?b)) (:objective))", "expected (:objective FUNCTION)"),
        ("(:stream o :inputs (?a) :domain (Block ?a) :outputs (?p) :certified (Pose ?a ?p))\n"
         "(:optimizer o (:constraint (ge ?a ?b)))", "optimizer 'o' has the name of another external"),
        ("(:state-stream s :inputs (?a))", "':state-stream' is not supported"),
        ("(:wonder w)", "unknown stream-file entry ':wonder'"),
        (("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p) :certified (Pose ?a ?p))\n"
          "(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p) :certified (Pose ?a ?p))"), "duplicate external 'g'"),
    ],
)
def test_rule_violations_are_located_parse_errors(entry, message):
    err = _error(_wrap(entry), DOMAIN)
    assert message in err.message
    assert err.file == "streams.pddl"
    assert err.line is not None and err.line >= 2 and err.col is not None  # points into the entry, not the header
    assert err.located().startswith(f"streams.pddl:{err.line}:{err.col}: ")


def test_an_optimizer_reads_as_its_components_named_as_pddlstream_names_them():
    sf = parse_streams(_wrap("""
  (:function (cost ?w) (Val ?w))
  (:optimizer gurobi
    (:variables (?w ?p2) :inputs (?m) :domain (Machine ?m) :graph (and (Val ?w) (Val ?p2) (Step ?w ?p2)))
    (:constraint (ge ?c1 ?c2) :necessary (and (Val ?c1) (Val ?c2)))
    (:objective cost))"""), DOMAIN)
    variables, constraint = sf.get("gurobi-w-p2"), sf.get("gurobi-ge")
    assert (variables.kind, variables.inputs, variables.outputs, variables.optimizer) == ("stream", ("?m",), ("?w", "?p2"), "gurobi")
    assert variables.domain == (Atom("machine", ("?m",)),)
    assert variables.certified == (Atom("val", ("?w",)), Atom("val", ("?p2",)), Atom("step", ("?w", "?p2")))
    assert (constraint.kind, constraint.inputs, constraint.certified) == ("test", ("?c1", "?c2"), (Atom("ge", ("?c1", "?c2")),))
    assert constraint.domain == (Atom("val", ("?c1",)), Atom("val", ("?c2",))) and constraint.optimizer == "gurobi"
    (opt,) = sf.optimizers
    assert (opt.name, opt.components, opt.objectives) == ("gurobi", ("gurobi-w-p2", "gurobi-ge"), ("cost",))
    assert sf.get("cost").optimizer is None


def test_error_points_at_the_offending_token():
    text = _wrap("(:stream g\n  :inputs (?a)\n  :domain (Pose ?a ?p)\n  :outputs (?p)\n  :certified (Pose ?a ?p))")
    err = _error(text, DOMAIN)
    assert (err.line, err.col) == (4, 20)  # the ?p inside :domain


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "exactly one"),
        ("(define (stream a)) (define (stream b))", "exactly one"),
        ("(domain (stream a))", "expected (define"),
        ("(define (domain a))", "expected (stream NAME)"),
        ("(define (stream a) foo)", "expected (:stream"),
        ("(define (stream a)", "'('"),
    ],
)
def test_file_structure_errors(text, message):
    assert message in str(_error(text))


def test_predicates_the_domain_does_not_declare_are_listed():
    sf = parse_streams(_wrap("(:stream g :inputs (?a) :domain (Block ?a) :outputs (?p) :certified (Reach ?a ?p))"), DOMAIN)
    assert sf.undeclared == (("reach", 2),)


def test_without_a_domain_predicates_are_not_checked():
    sf = parse_streams(_wrap("(:stream g :inputs (?a) :domain (Anything ?a) :outputs (?p) :certified (Other ?a ?p))"))
    assert sf.streams[0].certified == (Atom("other", ("?a", "?p")),)


# ---- fuzzing -------------------------------------------------------------------------------------------------
VALID = [(pick_place_1d.STREAMS, pick_place_1d.DOMAIN), (blocksworld.STREAMS, blocksworld.DOMAIN)]
FRAGMENTS = ["(", ")", "()", "?x", "?", ":", "(and", "(not", "(or", ":inputs", ":outputs", ":domain", ":certified",
             ":stream", ":function", ":predicate", ":rule", ":fluents", "(?a ?a)", "?b", "-", "define", "\n", "\x00",
             "\u00e9", "(= ?a ?b)", "(Pose ?b)", "(exists (?z)", "; c\n"]
SETTINGS = settings(max_examples=60, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


def _parse_or_parse_error(text: str, domain_text: str) -> None:
    try:
        parse_streams(text, parse_domain(domain_text), file="f.pddl")
    except ParseError as exc:
        assert exc.file == "f.pddl" and exc.message
        assert exc.line is None or exc.line >= 1


@SETTINGS
@given(which=st.sampled_from(range(len(VALID))), cut=st.floats(0.0, 1.0))
def test_truncations_raise_parse_error_only(which, cut):
    text, dom = VALID[which]
    _parse_or_parse_error(text[: int(cut * len(text))], dom)


@SETTINGS
@given(which=st.sampled_from(range(len(VALID))), data=st.data())
def test_mutations_raise_parse_error_only(which, data):
    text, dom = VALID[which]
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        i = data.draw(st.integers(0, len(text)), label="at")
        j = min(len(text), i + data.draw(st.integers(1, 10), label="width"))
        kind = data.draw(st.sampled_from(["insert", "delete", "replace"]), label="kind")
        frag = data.draw(st.sampled_from(FRAGMENTS), label="fragment")
        text = {"insert": text[:i] + frag + text[i:], "delete": text[:i] + text[j:], "replace": text[:i] + frag + text[j:]}[kind]
    _parse_or_parse_error(text, dom)
