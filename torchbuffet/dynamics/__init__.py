"""Batched modal time integration (Newmark) and the coupled streaming buffeting simulation."""
