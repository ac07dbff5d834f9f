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
from llmtamp.streams.defer import (
    DeferQuery,
    defer_shared,
    defer_unique,
    get_defer_all_unbound,
    get_defer_any_unbound,
    never_defer,
)
from llmtamp.streams.info import FunctionInfo, PartialInputs, StreamInfo

__all__ = [
    "DeferQuery",
    "OptimizerOutput",
    "StreamFn",
    "FunctionInfo",
    "PartialInputs",
    "StreamInfo",
    "WildOutput",
    "defer_shared",
    "defer_unique",
    "from_callable",
    "from_fn",
    "from_gen_fn",
    "from_list_fn",
    "from_list_gen_fn",
    "from_sampler",
    "from_test",
    "get_defer_all_unbound",
    "get_defer_any_unbound",
    "never_defer",
]
