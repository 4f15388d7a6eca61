"""Automatic classification of bridge modes from kinetic-energy fractions.

For a mass-normalised mode φ (φᵀ M φ = 1) the kinetic energy at unit modal velocity is ½. It is
split over DOF sets with the diagonal blocks of the reduced mass matrix M_r = Tᵀ M T (so the mass
of rigidly linked slaves, e.g. cable anchorages and eccentric deck mass, counts at their master,
with its eccentricity: a girder-plane mass m at distance r adds m r² to the deck's θ_x)::

    E_S = φ_Sᵀ M_r[S, S] φ_S,   S ∈ {deck u_x, deck u_y (p), deck u_z (h), deck θ_x (θ), tower}

Cross terms between sets are left out, so the fractions below are normalised by their sum. For
a spine deck with its mass on the spine, E_θ = Σ I_m θ² = Σ m (r_g θ)² with the radius of
gyration r_g, i.e. the θ·r weighting of the deck's kinetic energy.

Rules (the thresholds are parameters):

1. ``"tower"`` if the tower's share E_tower / (E_tower + E_deck) >= ``tower_threshold`` (0.5),
   with E_deck = E_x + E_p + E_h + E_θ;
2. ``"longitudinal"`` if the deck's longitudinal share E_x / E_deck >= 0.5 (a floating mode);
3. otherwise the section fractions f_c = E_c / (E_p + E_h + E_θ) over c ∈ {p, h, θ}: the
   dominant one gives ``"lateral"``, ``"vertical"`` or ``"torsional"`` if f_c >= ``threshold``
   (0.75), else ``"coupled"``. (The u_x that accompanies antisymmetric vertical bending does not
   make a vertical mode coupled.)

The dominant component is also returned as the mode's *family* (``"tower"`` for tower modes),
used to match modes to published tables by type and order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError, expected_given
from .fe import ModeSet, StructureModel

__all__ = ["COMPONENTS", "ModeClassification", "classify_modes"]

#: Columns of :attr:`ModeClassification.fractions`.
COMPONENTS = ("longitudinal", "lateral", "vertical", "torsional", "tower")


@dataclass(frozen=True, eq=False)
class ModeClassification:
    """Types of modes and their energy fractions.

    Attributes
    ----------
    types : tuple of str
        One of ``tower, longitudinal, lateral, vertical, torsional, coupled`` per mode.
    families : tuple of str
        The dominant component (``tower`` for tower modes), per mode.
    fractions : numpy.ndarray
        Shape (n_modes, 5), columns :data:`COMPONENTS`: the longitudinal share E_x / E_deck,
        the section fractions of p, h and θ (summing to 1), and the tower share
        E_tower / (E_tower + E_deck).
    """

    types: tuple[str, ...]
    families: tuple[str, ...]
    fractions: np.ndarray

    def summary(self, frequencies: Sequence[float] | None = None) -> str:
        """A table of the fractions and types."""
        head = f"{'mode':>4} " + ("" if frequencies is None else f"{'f [Hz]':>8} ")
        head += " ".join(f"{c[:5]:>6}" for c in COMPONENTS) + "  type"
        lines = [head]
        for n, t in enumerate(self.types):
            row = f"{n + 1:>4} " + ("" if frequencies is None else f"{frequencies[n]:8.4f} ")
            row += " ".join(f"{v:6.3f}" for v in self.fractions[n]) + f"  {t}"
            lines.append(row)
        return "\n".join(lines)


def _reduced_index(model: StructureModel, nodes: np.ndarray, dof: int) -> np.ndarray:
    a = model.assemble()
    col = np.full(model.n_dofs, -1)
    col[a.reduced_dofs] = np.arange(a.n_reduced)
    idx = col[6 * np.asarray(nodes, dtype=int) + dof]
    return idx[idx >= 0]


def _block_energy(M_r, q: np.ndarray, idx: np.ndarray) -> np.ndarray:
    if idx.size == 0:
        return np.zeros(q.shape[1])
    sub = M_r[idx][:, idx]
    qs = q[idx]
    return np.einsum("in,in->n", qs, sub @ qs)


def classify_modes(
    model: StructureModel,
    modes: ModeSet,
    *,
    deck_nodes: Sequence[int] | np.ndarray,
    tower_nodes: Sequence[int] | np.ndarray | None = None,
    threshold: float = 0.75,
    tower_threshold: float = 0.5,
) -> ModeClassification:
    """Classify modes as vertical, lateral, torsional, longitudinal, coupled or tower.

    Parameters
    ----------
    model : StructureModel
        The model the modes belong to.
    modes : ModeSet
        Its modes (from :func:`~torchbuffet.structure.fe.modal_analysis`).
    deck_nodes : sequence of int
        The deck (spine) nodes.
    tower_nodes : sequence of int, optional
        Tower (and pier) nodes; without them no mode is called ``"tower"``.
    threshold : float, optional
        [-] deck fraction above which a mode is pure (default 0.75).
    tower_threshold : float, optional
        [-] tower share above which a mode is a tower mode (default 0.5).

    Returns
    -------
    ModeClassification
    """
    if not 0.5 <= threshold <= 1.0:
        raise ConfigurationError(expected_given("threshold [-]", "a value in [0.5, 1]", threshold))
    if not 0.0 < tower_threshold <= 1.0:
        raise ConfigurationError(
            expected_given("tower_threshold [-]", "a value in (0, 1]", tower_threshold)
        )
    M_r = model.mass(reduced=True).tocsr()
    q = modes.reduced
    deck = np.asarray(deck_nodes, dtype=int)
    e = [_block_energy(M_r, q, _reduced_index(model, deck, d)) for d in (0, 1, 2, 3)]
    E_deck = np.stack(e, axis=1)  # (n_modes, 4)
    if tower_nodes is not None and len(tower_nodes):
        tw = np.asarray(tower_nodes, dtype=int)
        idx = np.concatenate([_reduced_index(model, tw, d) for d in range(6)])
        E_tower = _block_energy(M_r, q, idx)
    else:
        E_tower = np.zeros(q.shape[1])
    total_deck = E_deck.sum(axis=1)
    section = E_deck[:, 1:].sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        longi = np.where(total_deck > 0, E_deck[:, 0] / total_deck, 0.0)
        frac = np.where(section[:, None] > 0, E_deck[:, 1:] / section[:, None], 0.0)
        share = np.where(total_deck + E_tower > 0, E_tower / (total_deck + E_tower), 0.0)
    names = ("lateral", "vertical", "torsional")
    types, families = [], []
    for n in range(q.shape[1]):
        if share[n] >= tower_threshold:
            types.append("tower")
            families.append("tower")
        elif longi[n] >= 0.5:
            types.append("longitudinal")
            families.append("longitudinal")
        else:
            k = int(np.argmax(frac[n]))
            families.append(names[k])
            types.append(names[k] if frac[n, k] >= threshold else "coupled")
    return ModeClassification(
        types=tuple(types),
        families=tuple(families),
        fractions=np.column_stack([longi, frac, share]),
    )
