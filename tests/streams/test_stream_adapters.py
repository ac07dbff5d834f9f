"""The adapters: every user-callable shape becomes the one internal contract (iterator of lists of tuples)."""

from __future__ import annotations

import itertools

import pytest

from llmtamp.streams import (
    StreamFn,
    StreamInfo,
    from_fn,
    from_gen_fn,
    from_list_fn,
    from_list_gen_fn,
    from_sampler,
    from_test,
)


def _drain(sf: StreamFn, *inputs, limit: int = 10) -> list:
    return list(itertools.islice(sf.make(*inputs), limit))


def test_from_gen_fn_wraps_each_item_and_maps_none_to_empty():
    def gen(x):
        yield (x, 1)
        yield None
        yield [x, 2]  # a list is accepted as a tuple

    sf = from_gen_fn(gen)
    assert sf.kind == "gen" and sf.fn is gen
    assert _drain(sf, "a") == [[("a", 1)], [], [("a", 2)]]


def test_from_list_gen_fn_passes_batches_through():
    def gen(x):
        yield [(x,), (x + 1,)]
        yield None
        yield []

    assert _drain(from_list_gen_fn(gen), 1) == [[(1,), (2,)], [], []]


def test_from_sampler_is_called_again_on_every_request_and_can_be_bounded():
    calls = []

    def sample(x):
        calls.append(x)
        return None if len(calls) % 2 else (len(calls),)

    assert _drain(from_sampler(sample), 0, limit=4) == [[], [(2,)], [], [(4,)]]
    assert len(calls) == 4
    calls.clear()
    assert _drain(from_sampler(sample, max_attempts=3), 0) == [[], [(2,)], []]  # then exhausted


def test_one_shot_adapters_yield_once():
    assert _drain(from_fn(lambda x: (x * 2,)), 3) == [[(6,)]]
    assert _drain(from_fn(lambda x: None), 3) == [[]]
    assert _drain(from_list_fn(lambda x: [(x,), (x + 1,)]), 3) == [[(3,), (4,)]]
    assert _drain(from_list_fn(lambda x: None), 3) == [[]]
    assert _drain(from_test(lambda a, b: a < b), 1, 2) == [[()]]
    assert _drain(from_test(lambda a, b: a < b), 2, 1) == [[]]
    assert [from_fn(id).kind, from_list_fn(id).kind, from_test(id).kind] == ["fn", "list_fn", "test"]


def test_generators_are_lazy_and_independent_per_input():
    started = []

    def gen(x):
        started.append(x)
        yield from ((x, i) for i in itertools.count())

    sf = from_gen_fn(gen)
    a, b = sf.make("a"), sf.make("b")
    assert started == []  # nothing runs before the first next()
    assert next(a) == [("a", 0)] and next(a) == [("a", 1)] and next(b) == [("b", 0)]


@pytest.mark.parametrize(
    "sf",
    [from_fn(lambda x: 5), from_gen_fn(lambda x: iter([5])), from_list_fn(lambda x: [5]),
     from_sampler(lambda x: "ab"), from_list_gen_fn(lambda x: iter([[{"a": 1}]]))],
)
def test_a_non_tuple_output_is_a_type_error_naming_the_value(sf):
    with pytest.raises(TypeError, match="must be a tuple"):
        next(sf.make(0))


def test_stream_info_checks_its_priors():
    assert StreamInfo().p_success < 1 and StreamInfo(p_success=0.0).p_success == 0.0
    with pytest.raises(ValueError, match="p_success"):
        StreamInfo(p_success=1.5)
    with pytest.raises(ValueError, match="overhead"):
        StreamInfo(overhead=-1.0)
