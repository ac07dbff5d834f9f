"""The simulator's random streams: each a pure function of a JSON-able key, so the same run, model and request
draw the same numbers in any process, whatever else runs beside them."""

from __future__ import annotations

import hashlib
import json
import random
from typing import Any


def keyed_random(key: list[Any]) -> random.Random:
    """A Random seeded by the SHA-256 of `key` written as JSON."""
    body = json.dumps(key, sort_keys=True, ensure_ascii=False)
    return random.Random(int.from_bytes(hashlib.sha256(body.encode("utf-8")).digest()[:8], "big"))
