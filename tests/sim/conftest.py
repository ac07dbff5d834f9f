"""One simulator process for the module's tests (a separate process: it sees only the prompts)."""

import pytest

from llmtamp.planners.pool import PlannerPool
from llmtamp.sim.launch import SimServer


@pytest.fixture(scope="module")
def sim_url():
    with SimServer() as server:
        yield server.url


@pytest.fixture(scope="module")
def planners():
    """Warm planners for answers computed in the test process (`respond`)."""
    with PlannerPool() as pool:
        yield pool
