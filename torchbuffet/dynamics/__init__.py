"""Batched modal time integration (Newmark) and the coupled streaming buffeting simulation."""

from .newmark import FORMS, SCHEMES, Newmark, NewmarkState, NewmarkTrajectory, lag_coefficients

__all__ = ["FORMS", "SCHEMES", "Newmark", "NewmarkState", "NewmarkTrajectory", "lag_coefficients"]
