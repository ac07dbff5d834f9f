"""Benchmark domains: blocked, packing-k, rovers-k (see DOMAINS.md)."""

from __future__ import annotations

import importlib

from llmtamp.domains.base import DomainInstance
from llmtamp.identity import DomainId

_FAMILY_MODULES = {
    "blocked": "llmtamp.domains.blocked",
    "packing": "llmtamp.domains.packing",
    "rovers": "llmtamp.domains.rovers",
}


def make_domain(domain: DomainId | str, seed: int, algorithm: str = "adaptive") -> DomainInstance:
    """Build `domain` for `seed`; the algorithm picks per-algorithm stream settings. A run passes the DomainId its
    RunSpec holds; a name (e.g. 'packing-3', from scripts and tests) is parsed here."""
    ident = DomainId.parse(domain) if isinstance(domain, str) else domain
    module = importlib.import_module(_FAMILY_MODULES[ident.family])
    return module.make(k=ident.k, seed=seed, algorithm=algorithm)
