"""Plots of structural models and mode shapes (matplotlib, imported lazily).

Every function takes ``ax=`` (a matplotlib Axes, or a sequence of them where stated) and
returns what it drew on, so the plots compose into user figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ConfigurationError, expected_given

__all__ = ["plot_deck_shapes", "plot_model"]

_VIEWS = {"xz": (0, 2), "xy": (0, 1), "yz": (1, 2)}


def plot_deck_shapes(
    modal: Any,
    modes: Sequence[int] | None = None,
    *,
    ax: Any = None,
    half_width: float | None = None,
) -> Any:
    """Deck components of mode shapes along x: p = u_y, h = u_z and θ·b (edge displacement).

    Parameters
    ----------
    modal : ModalModel
        The modes at the deck load points.
    modes : sequence of int, optional
        0-based mode indices (default the first six).
    ax : matplotlib Axes or sequence of Axes, optional
        One Axes per mode; default a new figure with one row per mode.
    half_width : float, optional
        [m] b, the lever arm that turns θ into a vertical edge displacement θ·b (default 16 m,
        half the Qingzhou aerodynamic width B = 32 m), so the three curves share one unit.

    Returns
    -------
    numpy.ndarray of Axes
    """
    import matplotlib.pyplot as plt

    idx = list(range(min(6, modal.n_modes))) if modes is None else [int(m) for m in modes]
    if any(not 0 <= m < modal.n_modes for m in idx):
        raise ConfigurationError(expected_given("modes", f"indices in 0..{modal.n_modes - 1}", idx))
    b = 16.0 if half_width is None else float(half_width)
    if ax is None:
        _, axes = plt.subplots(len(idx), 1, figsize=(8, 1.7 * len(idx) + 0.6), sharex=True)
        axes = np.atleast_1d(axes)
    else:
        axes = np.atleast_1d(np.asarray(ax, dtype=object))
        if axes.size != len(idx):
            raise ConfigurationError(expected_given("ax", f"{len(idx)} Axes", axes.size))
    x = modal.x
    for a, m in zip(axes, idx):
        a.plot(x, modal.phi_p[:, m], label="p = u_y")
        a.plot(x, modal.phi_h[:, m], label="h = u_z")
        a.plot(x, modal.phi_theta[:, m] * b, label=f"θ·{b:g} m")
        a.axhline(0.0, color="0.7", lw=0.6)
        a.set_title(
            f"mode {m + 1}: {modal.frequencies[m]:.4f} Hz, {modal.mode_types[m]}",
            fontsize=9,
            loc="left",
        )
        a.set_ylabel("[m]")
    axes[-1].set_xlabel("x [m]")
    axes[0].legend(fontsize=8, ncol=3, loc="upper right")
    return axes


def plot_model(
    model: Any,
    modes: Any = None,
    mode: int = 0,
    *,
    view: str = "xz",
    scale: float | None = None,
    ax: Any = None,
) -> Any:
    """The model's beams and trusses in a plane view, optionally with a deformed mode shape.

    Parameters
    ----------
    model : StructureModel
        The FE model.
    modes : ModeSet, optional
        Modes of the model; with it, mode ``mode`` is drawn over the undeformed grey model.
    mode : int, optional
        0-based mode index.
    view : {"xz", "xy", "yz"}
        Elevation (x–z), plan (x–y) or cross-section (y–z).
    scale : float, optional
        [m per modal unit] displacement scale; default 6 % of the extent of the plotted plane
        over the largest in-plane translation.
    ax : matplotlib Axes, optional
        Default a new figure.

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    if view not in _VIEWS:
        raise ConfigurationError(expected_given("view", f"one of {sorted(_VIEWS)}", view))
    i, j = _VIEWS[view]
    if ax is None:
        _, ax = plt.subplots(figsize=(11, 3.6) if view != "yz" else (5, 6))
    xyz = model.coordinates
    beams = np.array([[b.i, b.j] for b in model.beams], dtype=int).reshape(-1, 2)
    truss = np.array([[t.i, t.j] for t in model.trusses], dtype=int).reshape(-1, 2)

    def segs(pts, pairs):
        return np.stack([pts[pairs[:, 0]][:, [i, j]], pts[pairs[:, 1]][:, [i, j]]], axis=1)

    deformed = modes is not None
    base_beam = dict(colors="0.75" if deformed else "k", linewidths=0.8 if deformed else 1.4)
    base_truss = dict(colors="0.85" if deformed else "tab:blue", linewidths=0.4)
    if beams.size:
        ax.add_collection(LineCollection(segs(xyz, beams), **base_beam))
    if truss.size:
        ax.add_collection(LineCollection(segs(xyz, truss), **base_truss))
    title = f"{model.name or 'model'} ({view})"
    if deformed:
        if not 0 <= mode < modes.n_modes:
            raise ConfigurationError(expected_given("mode", f"0..{modes.n_modes - 1}", mode))
        u = modes.shapes[:, :3, mode]
        # scale with the extent of the plotted plane and the motion within it
        size = np.ptp(xyz[:, [i, j]], axis=0).max()
        s = 0.06 * size / max(np.abs(u[:, [i, j]]).max(), 1e-300) if scale is None else float(scale)
        dxyz = xyz + s * u
        if beams.size:
            ax.add_collection(LineCollection(segs(dxyz, beams), colors="tab:red", linewidths=1.3))
        if truss.size:
            ax.add_collection(LineCollection(segs(dxyz, truss), colors="tab:blue", linewidths=0.4))
        title += f", mode {mode + 1}: {modes.frequencies[mode]:.4f} Hz"
    ax.autoscale()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{'xyz'[i]} [m]")
    ax.set_ylabel(f"{'xyz'[j]} [m]")
    ax.set_title(title, fontsize=9, loc="left")
    return ax
