"""llmtamp: task and motion planning with PDDLStream, where LLMs can replace planner components."""

__version__ = "0.1.0"


def __getattr__(name):
    # Lazy so that `import llmtamp` stays cheap and the PDDL layer does not import the engine.
    if name in ("PDDLStreamProblem", "solve", "Solution"):
        from llmtamp.algorithms import api

        return getattr(api, name)
    raise AttributeError(name)


__all__ = ["PDDLStreamProblem", "solve", "Solution", "__version__"]
