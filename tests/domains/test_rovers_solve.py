"""ADAPTIVE on Rovers end to end: the solver's plan replays as valid in the ground truth."""

from llmtamp import solve
from llmtamp.domains.rovers import make


def test_adaptive_solves_rovers2_and_the_plan_is_ground_truth_valid(tmp_path):
    inst = make(2, seed=0)
    sol = solve(inst.problem, algorithm="adaptive", max_time=120, seed=0, stream_info=inst.stream_info)
    assert sol.solved, sol.reason
    result = inst.simulate(sol.plan)
    assert result.valid, result.message
    names = [name for name, _ in sol.plan]
    assert names.count("take_image") == 2 and names.count("send_image") >= 2 and "sample_rock" in names
    assert inst.render(tmp_path / "plan.png", sol.plan).stat().st_size > 0
