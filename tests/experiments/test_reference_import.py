"""`llmtamp import-reference`: small pickles written here in the reference's layout (its folder names, its classes
under their own module names) become run records that `report` and `compare` read; nothing of the reference's
code is imported, and a hostile pickle runs nothing."""

from __future__ import annotations

import collections
import io
import os
import pickle
import sys
import types
from pathlib import Path

import pytest

from llmtamp.analysis import analyze, load_runs
from llmtamp.analysis.compare import compare_text
from llmtamp.cli import main
from llmtamp.experiments.reference import parse_folder, read_reference
from llmtamp.experiments.store import ResultsStore

TAMP = "examples.pybullet.tamp.run"
ROVERS = "examples.pybullet.turtlebot_rovers.run"


@pytest.mark.parametrize("name, want", [
    (f"adaptive{TAMP} -problem blocked -n 1_0", ("adaptive", "blocked", 0)),
    (f"sesame{TAMP} -problem packed -n 5_49", ("bilevel", "packing-5", 49)),
    (f"adaptive-pddl_llm -pose_sampler_llm -thinking_llm{TAMP} -problem packed -n 3_7",
     ("adaptive", "packing-3", 7)),
    (f"sesame-integrated_llm{TAMP} -problem packed -n 4_2", ("bilevel", "packing-4", 2)),
    (f"adaptive-pose_sampler_llm{ROVERS} -n 2_3", ("adaptive", "rovers-2", 3)),
])
def test_folder_names(name, want):
    planner, domain, seed = parse_folder(name)
    assert (planner.split("-")[0], domain, seed) == want
    assert planner == {0: "adaptive", 49: "bilevel", 7: "adaptive-thinking-pddl+poses", 2: "bilevel-direct-integrated",
                       3: "adaptive-direct-poses"}[seed]


@pytest.mark.parametrize("name", ["llm_info.pkl", f"focused{TAMP} -problem blocked -n 1_0",
                                  f"adaptive-thinking_llm{TAMP} -problem blocked -n 1_0",
                                  f"adaptive{TAMP} -problem kitchen -n 1_0", f"adaptive{ROVERS} -n 9_0"])
def test_other_names_are_not_runs(name):
    assert parse_folder(name) is None


def _module(name: str, **classes) -> types.ModuleType:
    """A module of the reference's name holding `classes`, so pickle writes them as the reference's pickles do."""
    mod = types.ModuleType(name)
    for cls_name, cls in classes.items():
        cls.__module__, cls.__qualname__ = name, cls_name
        setattr(mod, cls_name, cls)
    return mod


class _Conf:
    def __init__(self, values):
        self.values = values


class _Content:
    def __init__(self, role, text):
        self.__dict__.update(role=role, parts=[text])


def _create_namedtuple(name, fields, module):
    return collections.namedtuple(name, fields)


Action = collections.namedtuple("Action", ["name", "args"])


class _ReferencePickler(pickle.Pickler):
    """Writes namedtuple classes as dill does: made by dill._dill._create_namedtuple when read."""

    def reducer_override(self, obj):
        if obj is Action:
            return _create_namedtuple, ("Action", ("name", "args"), "pddlstream.language.constants")
        return NotImplemented


def _dumps(obj) -> bytes:
    buf = io.BytesIO()
    _ReferencePickler(buf).dump(obj)
    return buf.getvalue()


class _Hostile:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _write(folder: Path, summary: dict, info: dict | None = None, extra=None) -> None:
    folder.mkdir(parents=True)
    store = {"summary": summary, "cost_over_time": [], "best_plan": extra or [], "best_cost": summary["cost"],
             "all_plans": []}
    (folder / "store.pkl").write_bytes(_dumps(store))
    if info is not None:
        (folder / "llm_info.pkl").write_bytes(_dumps(info))


def _summary(solved: bool, timeout: bool, run_time: float) -> dict:
    return {"solved": solved, "solutions": int(solved), "cost": 12.5 if solved else float("inf"),
            "length": 4 if solved else float("inf"), "evaluations": 40, "search_time": run_time / 2,
            "sample_time": run_time / 4, "run_time": run_time, "timeout": timeout}


def _info(**counts) -> dict:
    base = {f"{r}_{k}": 0 for r in ("pddl", "sampling", "integrated") for k in ("input_tokens", "thinking_tokens", "output_tokens")}
    base.update({f"{r}_time": 0.0 for r in ("pddl", "sampling", "integrated")})
    base.update(counts)
    return base


@pytest.fixture
def checkout(tmp_path, monkeypatch):
    """A reference checkout: 2 seeds of adaptive on blocked, seed 0 of bilevel and of two LLM planners; pickles of the
    reference's classes, whose modules are gone again when the importer reads them."""
    mods = {
        "examples.pybullet.utils.pybullet_tools.pr2_primitives": _module(
            "examples.pybullet.utils.pybullet_tools.pr2_primitives", Conf=_Conf),
        "google.genai.types": _module("google.genai.types", Content=_Content),
        "dill._dill": _module("dill._dill", _create_namedtuple=_create_namedtuple),
    }
    for name in list(mods):  # their packages too, for pickle's import of the module while writing
        for i in range(1, name.count(".") + 1):
            mods.setdefault(name.rsplit(".", i)[0], types.ModuleType(name.rsplit(".", i)[0]))
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    root = tmp_path / "llm-pddlstream"
    results = root / "results"
    plan = [Action("move", (_Conf((0.0, 1.0)),))]
    _write(results / f"adaptive{TAMP} -problem blocked -n 1_0", _summary(True, False, 14.0), _info(num_samples_used=6), plan)
    _write(results / f"adaptive{TAMP} -problem blocked -n 1_1", _summary(False, False, 30.0), _info())
    _write(results / f"sesame{TAMP} -problem blocked -n 1_0", _summary(True, False, 9.0), _info())
    chats = {0: [_Content("user", "plan"), _Content("model", "--Plan--:"), _Content("user", "again"),
                 _Content("model", "--Plan--:")], 1: [_Content("user", "x"), _Content("model", "y")]}
    _write(results / f"sesame-pddl_llm -thinking_llm{TAMP} -problem packed -n 3_0", _summary(False, True, 300.6),
           _info(pddl_time=41.5, pddl_input_tokens=900, pddl_thinking_tokens=300, pddl_output_tokens=120,
                 num_invalid_actions=2, num_preimages_not_achieved=3, num_axioms_not_achieved=1,
                 num_no_plans_returned=4, num_backtracking_failures=5, chat_histories=chats,
                 chat_types={0: "pddl", 1: "pddl"}, seed=0))
    _write(results / f"adaptive-pose_sampler_llm{ROVERS} -n 2_0", _summary(True, False, 55.0),
           _info(sampling_time=20.0, num_samples_in_collision=7, num_samples_not_visible=2,
                 num_no_samples_returned=1, num_samples_format_failures=3, sampling_output_tokens=50))
    (results / "llm_info.pkl").write_bytes(pickle.dumps({}))  # the reference's stray top-level files
    for name in mods:
        monkeypatch.delitem(sys.modules, name)
    return root


def test_runs_become_records_of_our_schema(checkout):
    imported = read_reference(checkout, seeds=2)
    by = {(r.planner, r.domain, r.seed): r for r in imported.records}
    base = by[("adaptive", "blocked", 0)]
    assert base.outcome == "solved" and base.valid and base.plan_length == 4 and base.plan_cost == 12.5
    assert base.model == "none" and base.samples_used == 6 and base.run_time_s == 14.0 and base.profile == "paper"
    assert by[("adaptive", "blocked", 1)].outcome == "gave_up"
    llm = by[("bilevel-thinking-pddl", "packing-3", 0)]
    assert llm.outcome == "timeout" and llm.plan_cost is None and llm.model == "gemini:gemini-2.5-flash"
    assert (llm.base, llm.mode, llm.llm, llm.k) == ("bilevel", "thinking", "pddl", 3)
    assert llm.llm_calls == 3 and llm.llm_time_s == 41.5 and llm.search_time_s == pytest.approx(150.3)
    c = llm.counters
    assert (c["pddl_fail_invalid_action"], c["pddl_fail_precondition"], c["pddl_fail_goal"], c["pddl_fail_no_plan"]) == (2, 3, 1, 4)
    assert c["llm_backtracking_feedback"] == 5
    assert (c["tokens_pddl_input"], c["tokens_pddl_thinking"], c["tokens_pddl_output"]) == (900, 300, 120)
    rovers = by[("adaptive-direct-poses", "rovers-2", 0)].counters
    assert (rovers["sample_fail_collision"], rovers["sample_fail_not_visible"], rovers["sample_fail_no_samples"],
            rovers["sample_fail_format"]) == (7, 2, 1, 3)
    # seed 1 of the planners with only seed 0: no folder, the reference's quota failure
    missing = by[("bilevel-thinking-pddl", "packing-3", 1)]
    assert missing.outcome == "token_limit" and "quota" in missing.error
    assert imported.missing == 3 and len(imported.records) == 8


def test_hostile_pickles_run_nothing(tmp_path):
    marker = tmp_path / "ran"
    folder = tmp_path / "results" / f"adaptive{TAMP} -problem blocked -n 1_0"
    _write(folder, _summary(True, False, 1.0), _info(), extra=[_Hostile(marker)])
    imported = read_reference(tmp_path, seeds=0)
    assert not marker.exists()
    assert imported.records[0].outcome == "solved"


def test_cli_imports_and_report_and_compare_read_the_store(checkout, tmp_path, capsys):
    out = tmp_path / "reference.sqlite"
    assert main(["import-reference", str(checkout), "--out", str(out), "--seeds", "2"]) == 0
    text = capsys.readouterr().out
    assert "8 runs in 4 planner x domain cells (solved 3, timeout 1, gave_up 1, token_limit 3" in text and "8 added" in text
    assert main(["import-reference", str(checkout / "results"), "--out", str(out), "--seeds", "2"]) == 0
    assert "0 added" in capsys.readouterr().out  # a second import adds nothing twice
    with ResultsStore(out, readonly=True) as store:
        assert len(store.records()) == 8
    assert main(["report", str(out), "--out", str(tmp_path / "report")]) == 0
    assert (tmp_path / "report" / "report.md").is_file()
    text = compare_text(analyze(load_runs(out)), "adaptive", "bilevel", None)
    assert "blocked" in text and "1/2" in text, text


def test_bad_input_is_one_error_line(tmp_path, capsys):
    assert main(["import-reference", str(tmp_path / "nothing"), "--out", str(tmp_path / "s.sqlite")]) == 2
    assert capsys.readouterr().err.startswith("error: ")
    folder = tmp_path / "ref" / "results" / f"adaptive{TAMP} -problem blocked -n 1_0"
    folder.mkdir(parents=True)
    (folder / "store.pkl").write_bytes(b"not a pickle")
    assert main(["import-reference", str(tmp_path / "ref"), "--out", str(tmp_path / "s.sqlite")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "store.pkl" in err and "Traceback" not in err
    assert not (tmp_path / "s.sqlite").exists()  # nothing written before every run was read
