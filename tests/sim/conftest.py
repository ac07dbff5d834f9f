"""One simulator process for the module's tests (a separate process: it sees only the prompts)."""

import pytest

from llmtamp.sim.launch import SimServer


@pytest.fixture(scope="module")
def sim_url():
    with SimServer() as server:
        yield server.url
