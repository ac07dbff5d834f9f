"""The task an LLM planner sees is the one the engine builds (engine.optimistic_objects, issue 22).

Under `paper` (PDDLStream's shared optimistic objects) ADAPTIVE-DIRECT-PDDL's first prompt lists a handful of
`#o` placeholders and few action instances, as the reference's prompts do; under `unique` every stream instance
has its own objects and the list is several times longer. Read from the run's transcripts with the simulator's
own prompt reader.
"""

from __future__ import annotations

import json
import re

import pytest

from llmtamp.records import RunSpec
from llmtamp.runs import execute
from llmtamp.settings import make_settings
from llmtamp.sim.pddl_task import read_task

OPTIMISTIC = re.compile(r"#[a-z]\d+")


def first_prompt(domain: str, seed: int, sim_url: str, artifacts, **overrides) -> tuple[int, set[str]]:
    """(action instances listed, '#' objects named) in the first user message of the run's first PDDL chat."""
    spec = RunSpec(planner="adaptive-direct-pddl", domain=domain, seed=seed, time_limit_s=30, model="sim:ideal",
                   sim_url=sim_url, settings=make_settings("paper", overrides), artifacts_dir=str(artifacts),
                   pictures=False)
    record = execute(spec)
    chats = sorted((artifacts / "transcripts").glob("chat_*_pddl.json"))
    assert chats, (record.outcome, record.error)
    chat = json.loads(chats[0].read_text())
    user = chat["turns"][0]["user"]
    return len(read_task(chat["system"], user).ground), set(OPTIMISTIC.findall(user))


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("domain", ["blocked", "packing-3"])
def test_the_paper_first_prompt_is_small(domain, seed, sim_url, tmp_path):
    actions, objects = first_prompt(domain, seed, sim_url, tmp_path)
    assert 0 < actions <= 100 and 0 < len(objects) <= 10, (actions, sorted(objects))
    assert all(o.startswith("#o") for o in objects)  # every one shared: no instance has been refined yet


def test_unique_objects_make_the_first_prompt_several_times_longer(sim_url, tmp_path):
    shared, shared_objects = first_prompt("blocked", 0, sim_url, tmp_path / "shared")
    unique, unique_objects = first_prompt("blocked", 0, sim_url, tmp_path / "unique",
                                          **{"engine.optimistic_objects": "unique"})
    assert unique > 2 * shared and len(unique_objects) > 2 * len(shared_objects), (shared, unique)
