"""A long-lived Fast Downward translator process: one JSON request per line on stdin, one reply per line.

Running the (GPL) translator here, in its own process, keeps it out of llmtamp's process while avoiding a Python
start-up and import per planning call. Request: {"domain": path, "problem": path, "sas": path}.
Reply: {"ok": bool, "error": str}.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys


def main() -> None:
    bin_dir = sys.argv[1]
    sys.path.insert(0, bin_dir)
    from fast_downward.translate import main as translate_main  # noqa: PLC0415  (needs sys.path first)
    from fast_downward.translate import options

    protocol = sys.stdout
    for line in sys.stdin:
        request = json.loads(line)
        log = io.StringIO()
        reply = {"ok": True, "error": ""}
        try:
            options.set_options([request["domain"], request["problem"], "--sas-file", request["sas"]])
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                translate_main.main()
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
