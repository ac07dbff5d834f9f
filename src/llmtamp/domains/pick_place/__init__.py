"""Shared pick-and-place machinery for Blocked and Packing (DOMAINS.md, "Pick-and-place domain").

Modules: `model` (scene, values), `robot` (PR2 stand-in: footprint, gripper, grasps, reach, sweeps), `checks`
(deterministic geometric queries), `streams` (the Python side of stream.pddl), `simulate` (ground truth),
`render` (PNG/GIF), `instance` (DomainInstance assembly), `scripted` (a greedy sequential planner for tests and
measurements), and `domain.pddl` / `stream.pddl`.

Where the stand-in differs from the reference PR2 (no PR2 model is installable):
- reach is an annulus 0.4-0.9 m in front of the base within a +-0.5 rad heading wedge and a 0.4-1.3 m height band;
  the learned inverse-reachability database becomes base draws in that annulus facing the target (side grasps:
  roughly along the gripper's pointing direction), up to 8 draws per IK attempt until the footprint is clear;
- the arm is one straight link from a shoulder at 1.10 m to the back of the wrist, swept as a staircase of boxes
  along the tool path carry -> approach -> grasp (a straight line, not a BiRRT);
- placements float 0.5 mm above their surface (the reference: 1 mm) so that resting is contact, not collision.
"""
