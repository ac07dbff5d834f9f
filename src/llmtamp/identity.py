"""Planner and domain names (DESIGN.md "Core contracts"): parse and format them in one place."""

from __future__ import annotations

import re
from dataclasses import dataclass

from llmtamp.errors import ConfigError, did_you_mean
from llmtamp.vocabulary import Base, Component, Mode, names

BASES = names(Base)
LLM_COMPONENTS = names(Component)
MODES = names(Mode)
DOMAIN_FAMILIES = ("blocked", "packing", "rovers")


@dataclass(frozen=True)
class PlannerId:
    base: str
    llm: str = "none"
    mode: str = "direct"

    @property
    def name(self) -> str:
        if self.llm == "none":
            return self.base
        return f"{self.base}-{self.mode}-{self.llm}"

    @property
    def uses_llm(self) -> bool:
        return self.llm != "none"

    @classmethod
    def parse(cls, name: str) -> "PlannerId":
        parts = name.strip().lower().split("-", 2)
        if len(parts) == 1:
            if parts[0] not in BASES:
                raise ConfigError(f"unknown planner {name!r}: base must be one of {', '.join(BASES)}"
                                  + did_you_mean(name, [p.name for p in all_planners()]))
            return cls(parts[0])
        if len(parts) != 3 or parts[0] not in BASES or parts[1] not in MODES or parts[2] not in LLM_COMPONENTS[1:]:
            raise ConfigError(
                f"unknown planner {name!r}: expected BASE or BASE-MODE-COMPONENT with BASE in {BASES}, "
                f"MODE in {MODES}, COMPONENT in {LLM_COMPONENTS[1:]}" + did_you_mean(name, [p.name for p in all_planners()])
            )
        if parts[2] == "model" and parts[0] != "adaptive":
            raise ConfigError(f"unknown planner {name!r}: MODEL design runs on the adaptive base only")
        return cls(parts[0], parts[2], parts[1])


def all_planners() -> list[PlannerId]:
    """Every planner the paper studies: 2 baselines, 16 LLM planners, 2 MODEL planners (+ focused/incremental)."""
    out = [PlannerId(b) for b in BASES]
    for base in ("adaptive", "bilevel"):
        for mode in MODES:
            for llm in ("pddl", "poses", "pddl+poses", "integrated"):
                out.append(PlannerId(base, llm, mode))
    out += [PlannerId("adaptive", "model", m) for m in MODES]
    return out


# Far more blocks than any table holds (packing fits about 21, blocked about 50; more is a located "no room"
# error), yet few enough that building the block list is instant: packing-99999999999999999999 never returned.
MAX_K = 1000


@dataclass(frozen=True)
class DomainId:
    family: str
    k: int

    @property
    def name(self) -> str:
        return "blocked" if self.family == "blocked" and self.k == 1 else f"{self.family}-{self.k}"

    @classmethod
    def parse(cls, name: str) -> "DomainId":
        m = re.fullmatch(r"(blocked|packing|rovers)(?:-(\d+))?", name.strip().lower())
        if not m:
            examples = ["blocked", *(f"{f}-{k}" for f in ("packing", "rovers") for k in range(1, 6))]
            raise ConfigError(f"unknown domain {name!r}: expected blocked, packing-K or rovers-K"
                              + did_you_mean(name, examples))
        family, k = m.group(1), m.group(2)
        if k is None:
            if family != "blocked":
                raise ConfigError(f"domain {name!r} needs its k, e.g. {family}-3")
            return cls(family, 1)
        k = int(k)
        if k < 1 or k > (4 if family == "rovers" else MAX_K):
            raise ConfigError(f"domain {name!r}: k out of range (rovers: 1..4, others 1..{MAX_K})")
        return cls(family, k)
