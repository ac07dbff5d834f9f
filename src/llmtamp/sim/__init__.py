"""The simulated LLM: an OpenAI chat-completions server that answers every LLM component from its prompts.

Modules: `errormodel` (the `sim:` name's error rates and the per-request random stream), `pddl_task` (a PDDL
task read out of a planning prompt, planned with Fast Downward), `geometry` (the scene read out of geometry
text; placements and rover positions that satisfy it), `abstraction` (MODEL answers), `answer` (one
conversation -> one answer, by component and prompt profile), `tokens` (real token counts), `server` (the
HTTP server), `launch` (server processes; `sim:` models through the `openai:` backend).

Example::

    llmtamp sim-server --port 8765 &
    llmtamp solve packing-3 --planner adaptive-direct-pddl --model "sim:p_invalid=0.2,latency=0.5"

A sweep that names `sim:` models starts one server for its runs and stops it at the end.
"""
