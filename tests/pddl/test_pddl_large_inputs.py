"""Large and endless inputs: the reader is linear in a typed list, plans are validated in bounded memory, devices
and oversized files are refused with one line, and costs print exactly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from llmtamp.cli import main
from llmtamp.errors import ParseError
from llmtamp.pddl import parse_domain, parse_problem
from llmtamp.pddl.files import read_source
from llmtamp.pddl.validate import iter_plan

CORPUS = Path(__file__).parent / "corpus"
DOMAIN = parse_domain("(define (domain d) (:requirements :typing) (:types box) (:predicates (p ?x - box))"
                      " (:action a :parameters (?x - box) :precondition (p ?x) :effect (not (p ?x))))")


@pytest.mark.timeout(120)
def test_a_typed_list_of_50000_objects_parses():
    """Quadratic before (a list scan per name): 50k objects took ~171 s; now about a second."""
    n = 50_000
    text = ("(define (problem q) (:domain d) (:objects " + " ".join(f"o{i}" for i in range(n)) + " - box) (:init "
            + " ".join(f"(p o{i})" for i in range(n)) + ") (:goal (not (p o1))))")
    problem = parse_problem(text, DOMAIN)
    assert len(problem.objects) == n and problem.objects[-1].type == "box"
    with pytest.raises(ParseError, match="duplicate name 'o7'"):
        parse_problem(text.replace(" - box)", " o7 - box)"), DOMAIN)


def test_plan_steps_are_read_one_at_a_time():
    steps = iter_plan("(a x)\n(b y)\n(c z\n", "plan")
    assert next(steps) == ("a", ("x",)) and next(steps) == ("b", ("y",))
    with pytest.raises(ParseError, match="unclosed"):
        next(steps)


def test_validating_a_large_plan_keeps_memory_bounded(tmp_path):
    """200,000 steps (2.5 MB): the validator's process stays far below what the plan as parsed trees would take."""
    plan = tmp_path / "plan"
    plan.write_text("(unstack c a)\n(put-down c)\n(pick-up c)\n(stack c a)\n" * 50_000)
    code = (
        "import sys\n"
        "from llmtamp.cli import main\n"
        "rc = main(['validate', sys.argv[1], sys.argv[2], sys.argv[3], '--json'])\n"
        "# VmHWM: this process's peak resident memory (ru_maxrss would include the parent's, kept across exec)\n"
        "print([line.split()[1] for line in open('/proc/self/status') if line.startswith('VmHWM')][0], file=sys.stderr)\n"
        "sys.exit(rc)\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-c", code, str(CORPUS / "blocks_strips_domain.pddl"),
                           str(CORPUS / "blocks_strips_p3.pddl"), str(plan)],
                          capture_output=True, text=True, env=env, timeout=600)
    result = json.loads(proc.stdout)
    assert proc.returncode == 1 and result["reason"] == "goal"  # all 200k steps applied, then the goal is checked
    peak_mb = int(proc.stderr.strip().splitlines()[-1]) / 1024
    assert peak_mb < 150, peak_mb  # ~400 MB when the plan was first read into located s-expression trees


def test_a_plan_file_malformed_after_an_invalid_step_is_still_bad_input(capsys, tmp_path):
    plan = tmp_path / "plan"
    plan.write_text("(stack a b)\n(pick-up\n")
    code = main(["validate", str(CORPUS / "blocks_strips_domain.pddl"), str(CORPUS / "blocks_strips_p3.pddl"),
                 str(plan)])
    assert code == 2 and "unclosed" in capsys.readouterr().err


@pytest.mark.parametrize("path", ["/dev/zero", "/dev/null"])
def test_devices_are_refused_with_one_line(path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    for argv in (["plan", path, path], ["validate", str(CORPUS / "blocks_strips_domain.pddl"),
                                         str(CORPUS / "blocks_strips_p3.pddl"), path]):
        proc = subprocess.run([sys.executable, "-m", "llmtamp.cli", *argv], capture_output=True, text=True, env=env,
                              timeout=60)
        assert proc.returncode == 2 and proc.stderr == f"error: {path}: not a regular file\n"


def test_oversized_files_are_refused(tmp_path):
    big = tmp_path / "big.pddl"
    big.write_text("(define (domain d))" + " " * 100)
    with pytest.raises(ParseError, match="over the limit of 64"):
        read_source(big, max_bytes=64)
    assert read_source(big, max_bytes=1000).startswith("(define")


def test_costs_print_exactly(capsys):
    code = main(["plan", str(CORPUS / "cave_costs_domain.pddl"), str(CORPUS / "cave_costs_large.pddl")])
    out = capsys.readouterr().out
    assert code == 0 and "cost = 4350006," in out
    assert main(["plan", str(CORPUS / "cave_costs_domain.pddl"), str(CORPUS / "cave_costs_large.pddl"),
                 "--cost-scale", "0"]) == 2



def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    """Opening a FIFO for reading blocked plan and validate forever, past --time-limit."""
    fifo = tmp_path / "fifo.pddl"
    os.mkfifo(fifo)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    for argv in (["plan", str(fifo), str(fifo), "--time-limit", "5"],
                 ["validate", str(CORPUS / "blocks_strips_domain.pddl"), str(CORPUS / "blocks_strips_p3.pddl"),
                  str(fifo)]):
        proc = subprocess.run([sys.executable, "-m", "llmtamp.cli", *argv], capture_output=True, text=True, env=env,
                              timeout=60)
        assert proc.returncode == 2 and proc.stderr == f"error: {fifo}: not a regular file\n"


@pytest.mark.parametrize("scale", ["²", "١٠٠٠", "-1", "1.5"])
def test_a_cost_scale_that_is_no_ascii_integer_is_one_line(capsys, scale):
    """'²'.isdigit() is true but int('²') raises: a traceback before."""
    code = main(["plan", str(CORPUS / "cave_costs_domain.pddl"), str(CORPUS / "cave_costs_large.pddl"),
                 "--cost-scale", scale])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: --cost-scale") and err.count("\n") == 1, err
