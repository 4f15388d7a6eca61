"""Structural models: 3-D frame FE, initial equilibrium, prestressed modes and modal reduction.

Modules (DOF convention in :mod:`torchbuffet.structure.fe`)::

    fe          nodes, beams, trusses, masses, springs, supports, rigid links; static, modal and
                buckling solves
    prestress   dead-load equilibrium with cable pretensions (zero-displacement method)
    classify    vertical / lateral / torsional / coupled / tower classification of modes
    modal       ModalModel, the interface to the rest of the engine (from_fe, NPZ/JSON, CSV)
    fe_json     neutral JSON export and import of an FE model
    plotting    mode-shape and model plots
    bridges     presets (bridges.qingzhou)
"""

from .classify import ModeClassification, classify_modes
from .fe import (
    BeamSection,
    MemberForces,
    ModeSet,
    StructureModel,
    TrussSection,
    buckling_analysis,
    modal_analysis,
    static_solve,
)
from .fe_json import export_fe_json, load_fe_json
from .modal import THESIS_RAYLEIGH, ModalModel
from .prestress import Equilibrium, zero_displacement_pretensions

__all__ = [
    "THESIS_RAYLEIGH",
    "BeamSection",
    "Equilibrium",
    "MemberForces",
    "ModalModel",
    "ModeClassification",
    "ModeSet",
    "StructureModel",
    "TrussSection",
    "buckling_analysis",
    "classify_modes",
    "export_fe_json",
    "load_fe_json",
    "modal_analysis",
    "static_solve",
    "zero_displacement_pretensions",
]
