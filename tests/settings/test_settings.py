"""Typed run settings: profiles, overrides from strings and tables, errors that name the key, the record round trip."""

import json
import math

import pytest

from llmtamp.errors import ConfigError
from llmtamp.records import RunRecord
from llmtamp.settings import RunSettings, known_keys, make_settings
from llmtamp.settings.profiles import PROFILES
from llmtamp.vocabulary import CacheMode, TokenProtocol


def test_default_profile_is_todays_behaviour():
    s = make_settings()
    assert s.profile == "llmtamp" and s == RunSettings()
    assert (s.engine.search_sample_ratio, s.engine.max_step_calls, s.llm.max_rounds) == (4.0, 10, 4)
    assert s.llm.cache_mode is CacheMode.OFF and s.llm.token_protocol is TokenProtocol.PAPER


def test_strings_are_converted_to_the_field_type():
    s = make_settings(overrides={
        "engine.search_sample_ratio": "2.5", "max_step_calls": "20", "unit_costs": "yes",
        "engine.max_complexity": "inf", "llm.max_output_tokens": "none", "llm.cache_mode": "Record",
    })
    assert s.engine.search_sample_ratio == 2.5 and s.engine.max_step_calls == 20 and s.engine.unit_costs is True
    assert math.isinf(s.engine.max_complexity) and s.llm.max_output_tokens is None
    assert s.llm.cache_mode is CacheMode.RECORD


def test_nested_tables_as_toml_gives_them():
    s = make_settings(overrides={"llm": {"max_rounds": 2, "token_protocol": "patient"}, "engine": {"max_step_calls": 3}})
    assert (s.llm.max_rounds, s.llm.token_protocol, s.engine.max_step_calls) == (2, TokenProtocol.PATIENT, 3)


@pytest.mark.parametrize(
    "overrides, named",
    [
        ({"engine.ratio": 2}, "'engine.ratio'"),
        ({"max_rounds": "many"}, "'llm.max_rounds': expected an integer"),
        ({"llm.max_rounds": 2.5}, "'llm.max_rounds'"),
        ({"llm.cache_mode": "sometimes"}, "one of off, record, replay, auto"),
        ({"unit_costs": "maybe"}, "true or false"),
        ({"engine.search_sample_ratio": "-1"}, "'engine.search_sample_ratio': must be >= 0"),
        ({"engine.search_sample_ratio": "nan"}, "'engine.search_sample_ratio'"),
        ({"engine.max_step_calls": True}, "'engine.max_step_calls'"),
        ({"llm.max_output_tokens": 0}, "'llm.max_output_tokens'"),
    ],
)
def test_bad_keys_and_values_name_the_key(overrides, named):
    with pytest.raises(ConfigError, match=named.replace("(", r"\(").replace(")", r"\)")):
        make_settings(overrides=overrides)


def test_unknown_profile_lists_the_profiles():
    with pytest.raises(ConfigError, match="unknown profile 'papper'.*paper, llmtamp"):
        make_settings("papper")
    assert set(PROFILES) >= {"paper", "llmtamp"}


def test_flat_dict_round_trips_through_json_and_the_record():
    s = make_settings("paper", {"engine.search_sample_ratio": 1, "llm.max_output_tokens": 64})
    flat = json.loads(json.dumps(s.as_flat_dict(), allow_nan=False))  # strict JSON: no Infinity
    assert flat["engine.search_sample_ratio"] == 1.0 and flat["engine.max_complexity"] == "inf"
    assert RunSettings.from_flat_dict(flat, "paper") == s
    record = RunRecord(profile=s.profile, settings_json=json.dumps(flat))
    assert RunRecord.from_row(record.to_row()).settings() == s


def test_replace_keeps_the_other_values():
    s = make_settings(overrides={"llm.max_rounds": 2}).replace({"max_step_calls": 7})
    assert (s.llm.max_rounds, s.engine.max_step_calls) == (2, 7)


def test_replace_converts_and_checks_like_make_settings():
    base = make_settings("paper", {"llm.max_rounds": 2})
    overrides = {"engine.search_sample_ratio": "inf", "max_step_calls": "7", "llm": {"cache_mode": "replay"}}
    assert base.replace(overrides) == make_settings("paper", {"llm.max_rounds": 2, **overrides})
    assert base.replace({}) == base
    with pytest.raises(ConfigError, match="max_step_calls"):
        base.replace({"max_step_calls": "seven"})
    with pytest.raises(ConfigError, match="no_such_key"):
        base.replace({"engine.no_such_key": 1})


def test_every_key_is_listed_with_its_values():
    keys = known_keys()
    assert "llm.cache_mode (one of off, record, replay, auto)" in keys
    assert "engine.search_sample_ratio (a number or inf)" in keys


def test_lazily_resolved_hints_are_those_of_get_type_hints():
    import typing

    from llmtamp.settings import SECTIONS, _hints

    full = {f"{name}.{k}": v for name, section in SECTIONS.items() for k, v in typing.get_type_hints(section).items()}
    hints = _hints()
    assert list(hints) == list(full) and len(hints) == len(full)
    assert all(hints[key] == full[key] for key in full)
