"""Batched modal time integration (Newmark) and the coupled streaming buffeting simulation."""

from .newmark import FORMS, SCHEMES, Newmark, NewmarkState, NewmarkTrajectory, lag_coefficients
from .simulate import BuffetingResult, BuffetingSimulation, StaticResponse, static_response

__all__ = [
    "FORMS",
    "SCHEMES",
    "BuffetingResult",
    "BuffetingSimulation",
    "Newmark",
    "NewmarkState",
    "NewmarkTrajectory",
    "StaticResponse",
    "lag_coefficients",
    "static_response",
]
