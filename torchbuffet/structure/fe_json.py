"""Neutral JSON export and import of a :class:`~torchbuffet.structure.fe.StructureModel`.

The file lets a third party rebuild the model in another FE program: nodes, beam and truss
elements with their section properties and local axes, lumped masses, springs, supports, rigid
links (master–slave constraints), node groups, truss pretensions and, optionally, the axial
forces of a prestressed state (for the geometric stiffness). The schema (``schema`` =
``"torchbuffet.FEModel/1"``) is documented in ``docs/fe_json_schema.md``; in short:

* SI units (m, N, kg, Pa, rad); node and element ids are 0-based and equal to list positions;
* DOF names ``ux, uy, uz, rx, ry, rz`` (global axes, right-handed);
* a beam's ``orientation`` lies in its local x–z plane; ``local_axes`` repeats the resulting unit
  vectors e_x, e_y, e_z; ``Iy`` resists bending with displacement along e_z, ``Iz`` along e_y;
* ``rigid_links`` tie the listed slave DOFs to the master's rigid-body motion; ``constraints`` are
  linear multi-point constraints u[node, dof] = Σ coef · u[node_k, dof_k];
* trusses carry ``pretension`` N0 [N] (force of the unstrained geometry, tension > 0);
* ``prestress`` (or ``null``) holds the member axial forces [N] of the state whose geometric
  stiffness the prestressed modes use.

Floats are written with Python's shortest round-trip repr, so export followed by
:func:`load_fe_json` reproduces the matrices exactly.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DataFormatError, expected_given
from .fe import DOF_NAMES, BeamSection, MemberForces, StructureModel, TrussSection, _frames

__all__ = ["SCHEMA", "FEJson", "export_fe_json", "load_fe_json"]

#: Schema identifier written to and required from every file.
SCHEMA = "torchbuffet.FEModel/1"

_REQUIRED = ("schema", "nodes", "beam_sections", "truss_sections", "beams", "trusses")


def _json_default(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def export_fe_json(
    model: StructureModel,
    path: str | Path,
    *,
    prestress: Any = None,
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write the model to a neutral JSON file and return its path.

    Parameters
    ----------
    model : StructureModel
        The model.
    path : path
        Output file (``.json``); parent folders are created.
    prestress : Equilibrium or MemberForces, optional
        A prestressed state whose member axial forces are written under ``prestress``.
    metadata : mapping, optional
        JSON-serialisable provenance, merged with ``model.metadata``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    xyz = model.coordinates
    beam_sections: dict[BeamSection, int] = {}
    truss_sections: dict[TrussSection, int] = {}
    beams = []
    if model.n_beams:
        nodes = np.array([[b.i, b.j] for b in model.beams])
        _, R = _frames(
            xyz[nodes[:, 0]], xyz[nodes[:, 1]], np.array([b.orientation for b in model.beams])
        )
    for k, b in enumerate(model.beams):
        sid = beam_sections.setdefault(b.section, len(beam_sections))
        beams.append(
            {
                "id": k,
                "nodes": [b.i, b.j],
                "section": sid,
                "orientation": [float(v) for v in b.orientation],
                "local_axes": {"x": R[k, 0].tolist(), "y": R[k, 1].tolist(), "z": R[k, 2].tolist()},
                "mass": "lumped" if b.lumped else "consistent",
                "group": b.group,
            }
        )
    trusses = []
    for k, t in enumerate(model.trusses):
        sid = truss_sections.setdefault(t.section, len(truss_sections))
        trusses.append(
            {
                "id": k,
                "nodes": [t.i, t.j],
                "section": sid,
                "pretension": float(t.pretension),
                "ernst": bool(t.ernst),
                "mass": "lumped" if t.lumped else "consistent",
                "group": t.group,
            }
        )
    forces = getattr(prestress, "forces", prestress)
    doc = {
        "schema": SCHEMA,
        "name": model.name,
        "units": {"length": "m", "force": "N", "mass": "kg", "modulus": "Pa", "angle": "rad"},
        "dof_order": list(DOF_NAMES),
        "nodes": [{"id": n, "x": p[0], "y": p[1], "z": p[2]} for n, p in enumerate(xyz.tolist())],
        "node_groups": {g: [int(v) for v in nodes] for g, nodes in model.groups.items()},
        "beam_sections": [dict(asdict(s), id=i) for s, i in beam_sections.items()],
        "truss_sections": [dict(asdict(s), id=i) for s, i in truss_sections.items()],
        "beams": beams,
        "trusses": trusses,
        "masses": [
            {"node": n, "mass": m, "inertia": [ix, iy, iz]} for n, m, ix, iy, iz in model.masses
        ],
        "springs": [
            {"node": n, "dof": DOF_NAMES[d], "stiffness": k, "to": o}
            for n, d, k, o in model.springs
        ],
        "supports": [
            {"node": n, "dofs": [DOF_NAMES[d] for d in dofs]}
            for n, dofs in sorted(model.supports.items())
        ],
        "rigid_links": [
            {"master": m, "slave": s, "dofs": [DOF_NAMES[d] for d in dofs]}
            for m, s, dofs in model.rigid_links
        ],
        "constraints": [
            {
                "node": n,
                "dof": DOF_NAMES[d],
                "terms": [{"node": mn, "dof": DOF_NAMES[md], "coef": c} for mn, md, c in terms],
            }
            for n, d, terms in model.constraints
        ],
        "prestress": None
        if forces is None
        else {
            "beam_axial": list(map(float, forces.beam)),
            "truss_axial": list(map(float, forces.truss)),
        },
        "metadata": dict(model.metadata, **dict(metadata or {})),
    }
    path.write_text(json.dumps(doc, indent=1, default=_json_default))
    return path


@dataclass(frozen=True, eq=False)
class FEJson:
    """A model read by :func:`load_fe_json`.

    Attributes
    ----------
    model : StructureModel
        The rebuilt model (with its truss pretensions).
    prestress : MemberForces or None
        The stored prestressed member forces.
    metadata : dict
        The stored metadata.
    """

    model: StructureModel
    prestress: MemberForces | None
    metadata: dict[str, Any]


def load_fe_json(path: str | Path) -> FEJson:
    """Rebuild a model from a file written by :func:`export_fe_json`.

    Raises
    ------
    DataFormatError
        If the file is missing, has another schema, or lacks a required key.
    """
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(expected_given("FE JSON file", "an existing file", str(path)))
    doc = json.loads(path.read_text())
    if doc.get("schema") != SCHEMA:
        raise DataFormatError(expected_given(f"schema of {path}", repr(SCHEMA), doc.get("schema")))
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise DataFormatError(expected_given(f"keys of {path}", f"all of {_REQUIRED}", missing))
    m = StructureModel(name=doc.get("name", ""))
    for k, n in enumerate(doc["nodes"]):
        if n["id"] != k:
            raise DataFormatError(
                expected_given(f"{path}: node ids", "0, 1, 2, ... in order", n["id"])
            )
        m.add_node(n["x"], n["y"], n["z"])
    bsec = {
        s["id"]: BeamSection(**{k: v for k, v in s.items() if k != "id"})
        for s in doc["beam_sections"]
    }
    tsec = {
        s["id"]: TrussSection(**{k: v for k, v in s.items() if k != "id"})
        for s in doc["truss_sections"]
    }
    for b in doc["beams"]:
        m.add_beam(
            *b["nodes"],
            bsec[b["section"]],
            orientation=b["orientation"],
            mass=b["mass"],
            group=b.get("group", ""),
        )
    for t in doc["trusses"]:
        m.add_truss(
            *t["nodes"],
            tsec[t["section"]],
            pretension=t["pretension"],
            ernst=t["ernst"],
            mass=t["mass"],
            group=t.get("group", ""),
        )
    for x in doc.get("masses", []):
        m.add_mass(x["node"], x["mass"], inertia=x["inertia"])
    for x in doc.get("springs", []):
        m.add_spring(x["node"], x["dof"], x["stiffness"], to=x["to"])
    for x in doc.get("supports", []):
        m.add_support(x["node"], x["dofs"])
    for x in doc.get("rigid_links", []):
        m.add_rigid_link(x["master"], x["slave"], dofs=x["dofs"])
    for x in doc.get("constraints", []):
        m.add_constraint(
            x["node"], x["dof"], [(t["node"], t["dof"], t["coef"]) for t in x["terms"]]
        )
    for g, nodes in doc.get("node_groups", {}).items():
        m.add_to_group(g, nodes)
    meta = dict(doc.get("metadata", {}))
    m.metadata.update(meta)
    ps = doc.get("prestress")
    forces = (
        None
        if ps is None
        else MemberForces(
            beam=np.array(ps["beam_axial"], float), truss=np.array(ps["truss_axial"], float)
        )
    )
    return FEJson(model=m, prestress=forces, metadata=meta)
