"""Stream files and the Python side of streams (adapters, info), see DESIGN.md."""

from llmtamp.streams.adapters import (
    StreamFn,
    from_fn,
    from_gen_fn,
    from_list_fn,
    from_list_gen_fn,
    from_sampler,
    from_test,
)
from llmtamp.streams.info import StreamInfo

__all__ = [
    "StreamFn",
    "StreamInfo",
    "from_fn",
    "from_gen_fn",
    "from_list_fn",
    "from_list_gen_fn",
    "from_sampler",
    "from_test",
]
