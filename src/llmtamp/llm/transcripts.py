"""Chat transcripts as JSON (for tools) and readable text (for people).

A chat rewrites its transcript after every message when its model has a `transcript_dir` (a turn whose
answer has not come yet is marked `pending`), so a killed run keeps what it had. Thoughts and final answers are kept in separate fields and separate text blocks (the reference's
transcripts lost the answer of thinking turns). Everything written is passed through `redact`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from llmtamp.llm.secrets import redact


def render_text(data: dict[str, Any]) -> str:
    """A transcript dict (see `EngineChat.transcript`) as plain text."""
    head = f"model: {data['model']}  mode: {data['mode']}  role: {data['role']}  seed: {data['seed']}"
    lines = [head, "", "=== SYSTEM ===", data["system"], ""]
    for i, turn in enumerate(data["turns"], 1):
        lines += [f"=== USER [{i}] ===", turn["user"], ""]
        if turn.get("error"):
            lines += [f"=== ERROR [{i}] ===", turn["error"], ""]
            continue
        if turn.get("pending"):
            lines += [f"=== NO ANSWER YET [{i}] ===", ""]
            continue
        if turn.get("thoughts"):
            lines += [f"=== THOUGHTS [{i}] ===", turn["thoughts"], ""]
        u = turn["usage"]
        meta = (
            f"input={u['input']} thinking={u['thinking']} output={u['output']} latency={turn['latency_s']:.3f}s"
            f" finish={turn['finish_reason']}{' cached' if turn.get('cached') else ''}"
        )
        lines += [f"=== ANSWER [{i}] ({meta}) ===", turn["text"], ""]
    return "\n".join(lines)


def save_transcript(data: dict[str, Any], directory: str | Path, name: str) -> tuple[Path, Path]:
    """Write `<name>.json` and `<name>.txt` into `directory`; returns both paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    json_path, text_path = out / f"{name}.json", out / f"{name}.txt"
    _replace(json_path, redact(json.dumps(data, indent=2, ensure_ascii=False)))
    _replace(text_path, redact(render_text(data)))
    return json_path, text_path


def _replace(path: Path, text: str) -> None:
    """Write via a temp file and a rename, so a run killed mid-write leaves the previous version, never half."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
