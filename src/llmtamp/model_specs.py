"""Every model spec opens here: the LLM layer's providers (`llm.models`) and the simulated LLM (`sim:`).

The simulator is a server built on the planners and the PDDL layer, so it sits above the LLM backends and the LLM
layer cannot open it without an arrow pointing up; this module sits above both (docs/ARCHITECTURE.md's layer
table). `llmtamp.open_model` and `llmtamp.check_model` are these two functions.
"""

from __future__ import annotations

from typing import Any

from llmtamp.llm import models
from llmtamp.llm.base import EngineModel
from llmtamp.sim.errormodel import ErrorModel
from llmtamp.sim.launch import open_sim_model


def open_model(spec: str, base_url: str | None = None, **engine: Any) -> EngineModel:
    """`llm.models.open_model` for every provider; a `sim:` spec opens the simulator at `base_url` (default: a
    server private to this process)."""
    if models.parse_spec(spec)[0] == "sim":
        return open_sim_model(spec.strip(), base_url, **engine)
    return models.open_model(spec, base_url=base_url, **engine)


def check_model(spec: str, base_url: str | None = None) -> str:
    """`spec` stripped, or the ConfigError `open_model` would raise (see `llm.models.check_model`); a `sim:` spec's
    error model is parsed. Opens nothing."""
    provider, name = models.parse_spec(spec)
    if provider == "sim":
        ErrorModel.parse(name)
        return spec.strip()
    return models.check_model(spec, base_url)
