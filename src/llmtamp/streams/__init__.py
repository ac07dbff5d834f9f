"""Stream files and the Python side of streams (adapters, info), see DESIGN.md."""

from llmtamp.streams.adapters import (
    OptimizerOutput,
    StreamFn,
    WildOutput,
    from_callable,
    from_fn,
    from_gen_fn,
    from_list_fn,
    from_list_gen_fn,
    from_sampler,
    from_test,
)
from llmtamp.streams.info import FunctionInfo, PartialInputs, StreamInfo

__all__ = [
    "OptimizerOutput",
    "StreamFn",
    "FunctionInfo",
    "PartialInputs",
    "StreamInfo",
    "WildOutput",
    "from_callable",
    "from_fn",
    "from_gen_fn",
    "from_list_fn",
    "from_list_gen_fn",
    "from_sampler",
    "from_test",
]
