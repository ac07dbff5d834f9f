"""2.5D geometry: shapes with a height interval, overlap tests, swept volumes, SE(2) motion planning.

Modules: `shapes` (boxes, discs, polygons, batched overlap tests), `swept` (gripper approach, arm sweeps),
`motion` (SE(2) footprint planning), `rays` and `turn_drive_turn` (rovers).
"""
