"""Shared pick-and-place machinery for Blocked and Packing: scene model, robot stand-in, streams, simulator,
pictures, and domain.pddl / stream.pddl (DOMAINS.md, "Pick-and-place domain")."""
