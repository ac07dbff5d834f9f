"""LLM components on a problem of one's own: an LLM task planner, an LLM sampler and INTEGRATED on planar_tamp.

`planar_tamp` (a 2D pick-and-place, written as a user would write a PDDLStream problem) knows nothing of LLMs.
What an LLM needs to sample its `sample-pose` stream is written here, as a user writes it for their own stream:
an `LlmSamplerSpec` (the request's words, the answer's numbers `(x, y)`, how they become a pose, the local check:
the block lies inside the region) and the scene as text for the prompts. `llm_components` then builds the
component named, for any model spec; `solve` runs with it and `planar_tamp.check_plan` replays the plan.

    python -m llmtamp.examples.llm_components                                  # pddl+poses on sim:ideal
    python -m llmtamp.examples.llm_components --component integrated --model "sim:p_collide=0.3"
    python -m llmtamp.examples.llm_components --component pddl --model openai:gpt-4o-mini   # OPENAI_API_KEY

`sim:` is the simulated LLM (llmtamp.sim: a local server that answers from the prompt text; no network, no key):
it reads regions written `NAME: centre (X, Y), size W x H, top z=Z` and blocks written `NAME: W x D x H (...),
at (X, Y), yaw A`, which is why the scene text below uses that form; any real model reads it as plain text.
Exit code 0 when the plan is found and replays, 1 when not, 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys

from llmtamp.algorithms.api import Solution, solve
from llmtamp.domains.base import LlmSamplerSpec, SamplerCheck
from llmtamp.examples import planar_tamp
from llmtamp.llm_planners.components import COMPONENTS, LlmComponents, LlmProblem, llm_components
from llmtamp.streams.info import StreamInfo


def scene_text(problem: planar_tamp.PlanarProblem) -> str:
    """The fixed scene for the prompts: the regions and the blocks where they start."""
    w = planar_tamp.WIDTH
    lines = ["Regions (blocks rest on them; a pose is the (x, y) of a block's centre):"]
    for name, (x0, y0, x1, y1) in problem.regions.items():
        lines.append(f"  {name}: centre ({(x0 + x1) / 2:g}, {(y0 + y1) / 2:g}), size {x1 - x0:g} x {y1 - y0:g}, top z=0")
    lines.append(f"Blocks (squares of side {w:g}, never rotated):")
    for fact in problem.init:
        if fact[0] == "AtPose":
            _, block, (x, y) = fact
            lines.append(f"  {block}: {w:g} x {w:g} x {w:g} (square block), at ({x:g}, {y:g}), yaw 0")
    return "\n".join(lines)


def pose_sampler(problem: planar_tamp.PlanarProblem) -> LlmSamplerSpec:
    """How an LLM samples `sample-pose(?b ?r)`: ask for the block's centre (x, y) inside region r; a value
    passes when the whole block lies inside the region (what the engineered sampler guarantees)."""

    def describe(inputs: tuple) -> str:
        block, region = inputs
        x0, y0, x1, y1 = problem.regions[region]
        return (f"pose for block {block} on {region} (x from {x0:g} to {x1:g}, y from {y0:g} to {y1:g}): give the "
                f"centre (x, y) of the {planar_tamp.WIDTH:g} x {planar_tamp.WIDTH:g} block, which must lie wholly "
                f"inside {region}")

    def make_value(inputs: tuple, answer: dict[str, float]) -> tuple:
        return ((round(answer["x"], 3), round(answer["y"], 3)),)

    def check(inputs: tuple, outputs: tuple) -> SamplerCheck:
        block, region = inputs
        (pose,) = outputs
        if planar_tamp.contained(pose, problem.regions[region]):
            return SamplerCheck(True)
        return SamplerCheck(False, "out_of_bounds", f"block {block} at {pose} is not wholly inside {region}")

    return LlmSamplerSpec("sample-pose", describe, ("x", "y"), make_value, check)


def run(component: str = "pddl+poses", model: str = "sim:ideal", variant: str = "blocked", algorithm: str = "adaptive",
        max_time: float = 60.0, seed: int = 0, mode: str = "direct") -> tuple[Solution, LlmComponents]:
    """Solve planar_tamp's `variant` with the LLM component named; the solution and the components (their
    counters and the model's ledger), closed."""
    problem = planar_tamp.make_problem(variant, seed)
    own = LlmProblem(problem, {"sample-pose": pose_sampler(problem)}, geometry=scene_text(problem))
    with llm_components(component, model, own, mode=mode, seed=seed, base=algorithm) as parts:
        info = dict(planar_tamp.STREAM_INFO)
        if "sample-pose" in parts.stream_overrides:
            info["sample-pose"] = StreamInfo(p_success=0.5)  # an LLM's pose may fail the check: try it later
        solution = solve(problem, algorithm=algorithm, max_time=max_time, seed=seed, stream_info=info,
                         **parts.solve_options())
    return solution, parts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m llmtamp.examples.llm_components", description=__doc__.split("\n")[0])
    parser.add_argument("--component", default="pddl+poses", help=f"one of {', '.join(COMPONENTS)} (default pddl+poses)")
    parser.add_argument("--model", default="sim:ideal", help="any model spec: sim:..., local:smollm2-135m, openai:..., gemini:...")
    parser.add_argument("--mode", default="direct", choices=("direct", "thinking"))
    parser.add_argument("--variant", default="blocked", choices=planar_tamp.VARIANTS)
    parser.add_argument("--algorithm", default="adaptive", choices=("adaptive", "bilevel"))
    parser.add_argument("--time-limit", type=float, default=60.0, metavar="T", help="seconds (default 60)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    from llmtamp.errors import ConfigError, LlmTampError
    from llmtamp.model_specs import check_model

    try:
        check_model(args.model)
        solution, parts = run(args.component, args.model, args.variant, args.algorithm, args.time_limit, args.seed,
                              args.mode)
    except ConfigError as exc:  # a bad component, model spec or missing key: nothing ran
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except LlmTampError as exc:  # the provider ended the run (after its retries)
        print(f"run ended: {exc}", file=sys.stderr)
        return 1
    print(f"{args.component} on planar_tamp/{args.variant} with {args.model}: {solution.reason}")
    if solution.plan is not None:
        for name, values in solution.actions:
            print(f"  {name} {' '.join(map(str, values))}")
        replayed = planar_tamp.check_plan(planar_tamp.make_problem(args.variant, args.seed), solution.actions)
        print(f"cost {solution.cost:.3f}; replayed by planar_tamp.check_plan: cost {replayed:.3f}")
    print(parts.counters)
    print(parts.model.ledger)
    return 0 if solution.plan is not None else 1


if __name__ == "__main__":
    sys.exit(main())
