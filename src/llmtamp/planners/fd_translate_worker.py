"""A long-lived Fast Downward translator process: one JSON request per line on stdin, one reply per line.

Running the (GPL) translator here, in its own process, keeps it out of llmtamp's process while avoiding a Python
start-up and import per planning call. Request: {"domain": path, "problem": path, "sas": path}.
Reply: {"ok": bool, "error": str, "unsolvable": str}; `unsolvable` is the translator's reason when it proved the
task unsolvable itself (no relaxed solution, a goal violating a mutex, ...) and wrote a trivially unsolvable SAS
task, so the caller can skip the search (it would only read that task and report it unsolvable).
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import sys


def main() -> None:
    bin_dir = sys.argv[1]
    sys.path.insert(0, bin_dir)
    from fast_downward.translate import main as translate_main  # noqa: PLC0415  (needs sys.path first)
    from fast_downward.translate import options

    proofs: list[str] = []
    generate_unsolvable = translate_main.unsolvable_sas_task

    def unsolvable_sas_task(msg: str) -> object:  # the translator's one way of giving up on a task
        proofs.append(msg)
        return generate_unsolvable(msg)

    translate_main.unsolvable_sas_task = unsolvable_sas_task
    parsed = None  # the options of the first request: later ones differ only in the three file names
    protocol = sys.stdout
    for line in sys.stdin:
        request = json.loads(line)
        log = io.StringIO()
        reply = {"ok": True, "error": "", "unsolvable": ""}
        proofs.clear()
        try:
            # building the translator's argparse parser costs ~4 ms, a third of a small task's translation
            if parsed is None:
                options.set_options([request["domain"], request["problem"], "--sas-file", request["sas"]])
                parsed = options.options
            else:
                options.options = copy.copy(parsed)
                options.options.domain, options.options.problem = request["domain"], request["problem"]
                options.options.sas_file = request["sas"]
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                translate_main.main()
            reply["unsolvable"] = "; ".join(proofs)
        except SystemExit as exc:
            if exc.code not in (0, None):
                reply = {"ok": False, "error": f"translator exited with {exc.code}: {log.getvalue()[-2000:]}"}
        except MemoryError:
            reply = {"ok": False, "error": "out_of_memory"}
        except Exception as exc:  # the translator's own errors (bad PDDL it rejects) become a reply: its message,
            # not a traceback into FD's internals
            reply = {"ok": False, "error": f"{type(exc).__name__}: {exc}".strip()}
        protocol.write(json.dumps(reply) + "\n")
        protocol.flush()


if __name__ == "__main__":
    main()
