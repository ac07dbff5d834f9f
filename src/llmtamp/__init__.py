"""llmtamp: task and motion planning with PDDLStream, where LLMs can replace planner components."""

from llmtamp.version import __version__


def __getattr__(name):
    # Lazy so that `import llmtamp` stays cheap and the PDDL layer does not import the engine.
    if name in ("PDDLStreamProblem", "solve", "Solution"):
        from llmtamp.algorithms import api

        return getattr(api, name)
    if name == "PlannerPool":  # warm Fast Downward planners for repeated solves; the caller closes it
        from llmtamp.planners.pool import PlannerPool

        return PlannerPool
    if name in ("RunSpec", "RunRecord"):
        from llmtamp import records

        return getattr(records, name)
    if name == "execute":  # one benchmark run, as `llmtamp solve` and the harness do it
        from llmtamp.runs import execute

        return execute
    if name == "make_settings":
        from llmtamp.settings import make_settings

        return make_settings
    raise AttributeError(name)


__all__ = ["PDDLStreamProblem", "solve", "Solution", "PlannerPool", "RunSpec", "RunRecord", "execute", "make_settings", "__version__"]
