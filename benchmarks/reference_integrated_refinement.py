"""Count the reference's INTEGRATED answers that passed every local check but whose values cannot be refined.

Why: the calibration table (`sim/data/reference_llm_answers.csv`) counts the answers the reference's local checks
rejected, not the accepted answers whose placements then failed in refinement; those decide INTEGRATED's success
on blocked and packing. This reads what the model answered in the reference's kept chats (`chats/*/chat_N_
integrated.txt` of jorge-a-mendez/llm-pddlstream, a bare git mirror) and writes, per base, mode and domain, how
many accepted answers place a block where it overlaps another block standing there at that moment (another
block placed earlier by the same plan, or one still at its pose): a plan the reference's `place` precondition
(no `UnsafePose`, i.e. `test-cfree-pose-pose` for every block at its pose) cannot refine, whatever the engine
samples. It is an input statistic (the answers' own numbers), not an outcome: no run's success is read.

An answer is accepted when it is the last model turn of its chat and has a plan (the reference answers a
rejection in the same chat, so a chat ends at an accepted plan, a plan-less answer, or the run's time limit:
a run's last chat may end at a rejection its time limit left unanswered, so `accepted_last` counts the accepted
answers of runs' last chats apart, at most one per run). Its placements are replayed from the prompt's facts:
`atpose` and the positions of the computed poses ("Object pN is a pose with position ..."), the answer's
`--Poses--:` values for '#' poses (a '#' pose without a value, or the value of a one-line section, which the
reference's reader skips, was the engineered sampler's: not replayed). Blocks are 0.07 m squares in both
problems (the reference's `problems.py`: blocked and packed set `block_width = 0.07`); two footprints conflict
when they overlap by more than `OVERLAP_M`.

`hash_plans` counts every answer (accepted or not) whose plan places a block at a '#' pose, and
`hash_plans_without_values` those of them with no value line at all: what the model left to the engineered
sampler, read from the answers (the table's `num_no_samples_returned` counts a missing section twice and
every plan-less or rejected answer's too, so per answer it reaches 1 in the DIRECT rows).

`checked_values` counts the value lines the reference's reader checked: those of answers with a plan whose
actions it accepted (the next turn is no invalid-action message; it checks actions first) and a section of more
than one line: the per-value denominator of the table's collision and stability counters.

Counted besides (context, not fitted): accepted answers a later chat of the run followed (the run went on
without a solution from them), BILEVEL chats opened with the reference's refinement-failure message and the
stream it names, and accepted answers repeating an earlier accepted answer of the run (same plan and values).

    python benchmarks/reference_integrated_refinement.py [--mirror PATH] [--out CSV]
"""

from __future__ import annotations

import argparse
import collections
import csv
import math
import re
import subprocess
import sys
from pathlib import Path

MIRROR = Path("/work/.mirror/jorge-a-mendez+llm-pddlstream/repo")
OUT = Path(__file__).resolve().parents[1] / "src/llmtamp/sim/data/reference_integrated_refinement.csv"
BLOCK_HALF = 0.035  # half the reference's block_width (0.07 m, blocked and packed alike)
OVERLAP_M = 5e-4  # footprints must interpenetrate this deep to count (the reference lifts placements 1 mm)
_FOLDER = re.compile(r"^(adaptive|sesame)-integrated_llm(?P<thinking> -thinking_llm)?examples\.pybullet\.tamp\.run "
                     r"-problem (?P<problem>blocked|packed) -n (?P<n>\d+)_(?P<seed>\d+)$")
_TURN = re.compile(r"^(User|Model):\s{2,}", re.MULTILINE)
_POSE_OBJ = re.compile(r"Object (\S+) is a pose with position \(([-\d.e]+), ([-\d.e]+), [-\d.e]+\) and quaternion "
                       r"\([-\d.e]+, [-\d.e]+, ([-\d.e]+), ([-\d.e]+)\)")
_POSE_OBJ_NAME = re.compile(r"Object (p\d+) is a pose with position")
_ATPOSE = re.compile(r"Atom atpose\((\S+), (\S+)\)")
_ACTION = re.compile(r"^\s*\((pick|place) (\S+) (\S+) (\S+)")
_VALUE = re.compile(r"^\s*\((#\S+) (\S+) (\S+)\)\s*:\s*\(([^)]*)\)")
_SUPPORTED = re.compile(r"Atom supported\((\S+), (p\d+), (\S+)\)")
INVALID_ACTIONS = "The plan you provided contains the following invalid actions"
_FAILED = re.compile(r"following function call did not succeed: `([\w-]+):")
COLUMNS = ("base", "mode", "domain", "runs", "chats", "answers", "hash_plans", "hash_plans_without_values", "checked_values", "accepted", "accepted_with_values",
           "conflict", "accepted_placing", "conflict_placing", "conflict_onto_placed", "conflict_onto_standing", "conflict_reused_pose",
           "accepted_followed", "accepted_last", "repeated_answer", "value_sets", "value_sets_overlap", "backtracking_chats", "failed_cfree_pose_pose",
           "failed_cfree_approach_pose", "failed_cfree_traj_pose", "failed_inverse_kinematics",
           "failed_plan_base_motion", "failed_sample_other")
_FAILED_COLUMN = {"test-cfree-pose-pose": "failed_cfree_pose_pose", "test-cfree-approach-pose": "failed_cfree_approach_pose",
                  "test-cfree-traj-pose": "failed_cfree_traj_pose", "inverse-kinematics": "failed_inverse_kinematics",
                  "plan-base-motion": "failed_plan_base_motion"}


def git(mirror: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(mirror), *args], capture_output=True, text=True, check=True).stdout


def turns(text: str) -> list[tuple[str, str]]:
    """(role, text) of each turn; continuation lines are indented under the role label."""
    marks = list(_TURN.finditer(text))
    return [(m.group(1), text[m.end():marks[i + 1].start() if i + 1 < len(marks) else len(text)])
            for i, m in enumerate(marks)]


def _section(answer: str, header: str, stop: str | None = None) -> list[str]:
    start = answer.find(header)
    if start < 0:
        return []
    body = answer[start + len(header):]
    if stop and stop in body:
        body = body[:body.find(stop)]
    return [line for line in body.splitlines() if line.strip()]


def corners(x: float, y: float, yaw: float) -> list[tuple[float, float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * dx - s * dy, y + s * dx + c * dy) for dx, dy in
            ((BLOCK_HALF, BLOCK_HALF), (-BLOCK_HALF, BLOCK_HALF), (-BLOCK_HALF, -BLOCK_HALF), (BLOCK_HALF, -BLOCK_HALF))]


def overlap(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    """Two block footprints (x, y, yaw) interpenetrate deeper than OVERLAP_M (separating axes)."""
    ca, cb = corners(*a), corners(*b)
    for yaw in (a[2], a[2] + math.pi / 2, b[2], b[2] + math.pi / 2):
        ux, uy = math.cos(yaw), math.sin(yaw)
        pa = [x * ux + y * uy for x, y in ca]
        pb = [x * ux + y * uy for x, y in cb]
        if min(max(pa), max(pb)) - max(min(pa), min(pb)) <= OVERLAP_M:
            return False
    return True


def replay(prompt: str, answer: str) -> tuple[bool, bool, set[str]]:
    """(whether the answer gave a value for a placement it makes, whether any of its placements could be
    replayed (a given value or a computed pose), the conflicts its placements meet)."""
    poses = {m.group(1): (float(m.group(2)), float(m.group(3)), 2 * math.atan2(float(m.group(4)), float(m.group(5))))
             for m in _POSE_OBJ.finditer(prompt)}
    at: dict[str, tuple[float, float, float] | None] = {o: poses.get(p) for o, p in _ATPOSE.findall(prompt)}
    moved: set[str] = set()
    values = {}
    lines = [m for m in map(_VALUE.match, _section(answer, "--Poses--:")) if m]
    for m in lines if len(lines) > 1 else []:  # the reference's reader skips a one-line section
        nums = [float(v) for v in re.split(r"[\s,]+", m.group(4).strip()) if v]
        if len(nums) in (3, 4):
            values[(m.group(1), m.group(2))] = (nums[0], nums[1], nums[-1])
    gave, placed, conflicts = False, False, set()
    for line in _section(answer, "--Plan--:", "--Poses--:"):
        m = _ACTION.match(line)
        if not m:
            continue
        kind, _, body, pose = m.groups()
        if kind == "pick":
            at[body] = None
            continue
        where = values.get((pose, body)) if pose.startswith("#") else poses.get(pose)
        if where is None:
            continue
        gave, placed = gave or pose.startswith("#"), True
        for other, there in at.items():
            if other != body and there is not None and overlap(where, there):
                conflicts.add("onto_placed" if other in moved else "onto_standing")
                if not pose.startswith("#"):
                    conflicts.add("reused_pose")
        at[body] = where
        moved.add(body)
    return gave, placed, conflicts


def value_sets(before: str, after: str) -> list[list[tuple[str, str, tuple[float, float, float]]]]:
    """The placements the model's accepted values became between two prompts of a run: poses `pN` the later
    prompt has and the earlier lacks, as (body, surface, (x, y, yaw)), cut into one set per answer where a body
    repeats (the reference numbers new poses in order, one per placed body and answer)."""
    old = set(_POSE_OBJ_NAME.findall(before))
    poses = {m.group(1): (float(m.group(2)), float(m.group(3)), 2 * math.atan2(float(m.group(4)), float(m.group(5))))
             for m in _POSE_OBJ.finditer(after)}
    owner = {p: (body, surface) for body, p, surface in _SUPPORTED.findall(after)}
    new = sorted((p for p in poses if p not in old and p in owner), key=lambda p: int(p[1:]))
    sets: list[list[tuple[str, str, tuple[float, float, float]]]] = [[]]
    for p in new:
        body, surface = owner[p]
        if any(b == body for b, _, _ in sets[-1]):
            sets.append([])
        sets[-1].append((body, surface, poses[p]))
    return [s for s in sets if s]


def count(mirror: Path) -> tuple[list[dict[str, object]], str]:
    commit = git(mirror, "rev-parse", "HEAD").strip()
    files = [f for f in git(mirror, "ls-tree", "-r", "--name-only", "HEAD", "chats/").splitlines() if f.endswith("_integrated.txt")]
    runs: dict[str, list[tuple[int, str]]] = collections.defaultdict(list)
    for f in files:
        folder, name = f.split("/")[1], f.split("/")[2]
        runs[folder].append((int(name.split("_")[1]), f))
    rows: dict[tuple[str, str, str], collections.Counter] = collections.defaultdict(collections.Counter)
    for folder, chats in sorted(runs.items()):
        m = _FOLDER.match(folder)
        if not m:
            continue  # rovers: configurations, not placements
        base = "bilevel" if folder.startswith("sesame") else "adaptive"
        mode = "thinking" if m.group("thinking") else "direct"
        domain = "blocked" if m.group("problem") == "blocked" else f"packing-{m.group('n')}"
        row = rows[(base, mode, domain)]
        row["runs"] += 1
        seen: set[tuple[str, ...]] = set()
        chats.sort()
        prompt_before = ""
        for k, (_, path) in enumerate(chats):
            chat = turns(git(mirror, "show", f"HEAD:{path}"))
            prompt = chat[0][1] if chat and chat[0][0] == "User" else ""
            if prompt_before and prompt:
                for group in value_sets(prompt_before, prompt):
                    row["value_sets"] += 1
                    row["value_sets_overlap"] += any(
                        a[0] != b[0] and a[1] == b[1] and overlap(a[2], b[2]) for i, a in enumerate(group) for b in group[i + 1:])
            prompt_before = prompt or prompt_before
            row["chats"] += 1
            if chat and chat[0][0] == "User":
                failed = _FAILED.search(chat[0][1])
                if "attempted the following plan in the past" in chat[0][1]:
                    row["backtracking_chats"] += 1
                    row[_FAILED_COLUMN.get(failed.group(1) if failed else "", "failed_sample_other")] += 1
            models = [t for role, t in chat if role == "Model"]
            row["answers"] += len(models)
            replies = [t for role, t in chat[1:] if role == "User"]
            for i, answer in enumerate(models):
                plan = _section(answer, "--Plan--:", "--Poses--:")
                lines = sum(bool(_VALUE.match(line)) for line in _section(answer, "--Poses--:"))
                # the values the reference's reader checked: of a plan whose actions it accepted, a section of
                # more than one line (it skips a one-line section)
                reply = replies[i] if i < len(replies) else ""
                if plan and not reply.lstrip().startswith(INVALID_ACTIONS) and lines > 1:
                    row["checked_values"] += lines
                # every answer that places a block at a '#' pose: did it give values at all?
                if any((m := _ACTION.match(line)) and m.group(1) == "place" and m.group(4).startswith("#") for line in plan):
                    row["hash_plans"] += 1
                    row["hash_plans_without_values"] += lines == 0
            last_chat = k == len(chats) - 1
            if not models or chat[-1][0] != "Model" or not _section(models[-1], "--Plan--:", "--Poses--:"):
                continue
            answer = models[-1]
            row["accepted"] += 1
            row["accepted_last" if last_chat else "accepted_followed"] += 1
            key = tuple(line.strip() for line in answer[answer.find("--Plan--:"):].splitlines() if line.strip())
            if key in seen:
                row["repeated_answer"] += 1
            seen.add(key)
            gave, placed, conflicts = replay(chat[0][1], answer)
            if placed:
                row["accepted_placing"] += 1
                row["conflict_placing"] += bool(conflicts & {"onto_placed", "onto_standing"})
            if gave:
                row["accepted_with_values"] += 1
                if conflicts & {"onto_placed", "onto_standing"}:
                    row["conflict"] += 1
                for kind in conflicts:
                    row[f"conflict_{kind}"] += 1
    out: list[dict[str, object]] = []
    for (base, mode, domain), counts in sorted(rows.items()):
        out.append({"base": base, "mode": mode, "domain": domain, **{k: counts[k] for k in COLUMNS[3:]}})
    return out, commit


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--mirror", type=Path, default=MIRROR, help="bare git mirror of jorge-a-mendez/llm-pddlstream")
    ap.add_argument("--out", type=Path, default=OUT, help=f"CSV to write (default: {OUT})")
    args = ap.parse_args(argv)
    try:
        rows, commit = count(args.mirror)
    except subprocess.CalledProcessError as exc:
        print(f"error: {args.mirror} is not a readable git mirror of the reference ({exc.stderr.strip() or exc})",
              file=sys.stderr)
        return 2
    with args.out.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    print(f"{len(rows)} rows from {args.mirror} at {commit} -> {args.out}")
    for r in rows:
        print(" ".join(f"{k}={r[k]}" for k in COLUMNS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
