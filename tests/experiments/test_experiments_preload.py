"""A sweep's forkserver imports its models' SDKs once, so run processes do not import them run by run."""

import json
import subprocess
import sys

from llmtamp.llm.models import preload_modules

# a fresh interpreter per case: the forkserver is one per process and takes its preload list when it starts
SCRIPT = """
import json, sys
from llmtamp.experiments.isolation import Supervisor
from llmtamp.records import RunSpec
modules = ["xml.dom.minidom", "no_such_module_llmtamp"]
sup = Supervisor("llmtamp.experiments.trivial:preloaded", preload=json.loads(sys.argv[1]))
record = next(iter(sup.run([RunSpec("bilevel", "packing-3", 0, run_id="r", options={"modules": modules})])))
print(record.outcome, record.plan_json)
"""


def _imported_at_start(preload: list[str]) -> tuple[str, list[str]]:
    out = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(preload)], capture_output=True, text=True,
                         timeout=120, check=True).stdout.split(maxsplit=1)
    return out[0], json.loads(out[1])


def test_run_processes_inherit_the_preloaded_modules():
    assert _imported_at_start([]) == ("solved", [])
    # a module that does not import is skipped: the runs still run (and would report it themselves)
    assert _imported_at_start(["xml.dom.minidom", "no_such_module_llmtamp"]) == ("solved", ["xml.dom.minidom"])


def test_the_modules_follow_the_sweeps_models():
    assert preload_modules(["none"]) == []
    assert preload_modules(["not a model", ""]) == []
    sim = preload_modules(["sim:gemini-2.5-flash", "none"])
    assert sim[0] == "openai" and "llmtamp.sim.launch" in sim
    both = preload_modules(["openai:gpt-5-mini", "sim:ideal", "gemini:gemini-2.5-flash"])
    assert both.count("openai") == 1 and "google.genai" in both and "llmtamp.llm.gemini_chat" in both
    assert "llama_cpp" not in preload_modules(["local:smollm2-135m"])
