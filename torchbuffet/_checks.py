"""Input checks used at the public boundary of every module.

Each check raises an error from :mod:`torchbuffet.errors` whose message says what was expected and
what was given. Checks return the (converted) value so they can be used inline.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import ConfigurationError, ShapeError, expected_given


def positive(what: str, value: float) -> float:
    """Return ``float(value)`` after checking it is finite and > 0."""
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ConfigurationError(expected_given(what, "a finite value > 0", value))
    return v


def nonnegative(what: str, value: float) -> float:
    """Return ``float(value)`` after checking it is finite and >= 0."""
    v = float(value)
    if not np.isfinite(v) or v < 0.0:
        raise ConfigurationError(expected_given(what, "a finite value >= 0", value))
    return v


def positive_int(what: str, value: int) -> int:
    """Return ``int(value)`` after checking it is an integer >= 1."""
    if isinstance(value, bool) or int(value) != value or int(value) < 1:
        raise ConfigurationError(expected_given(what, "an integer >= 1", value))
    return int(value)


def finite_array(what: str, value, *, dtype=float, ndim: int | None = None) -> np.ndarray:
    """Return ``value`` as a numpy array after checking it holds no NaN or inf."""
    arr = np.asarray(value, dtype=dtype)
    if ndim is not None and arr.ndim != ndim:
        raise ShapeError(expected_given(what, f"a {ndim}-D array", arr))
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(expected_given(what, "finite values (no NaN or inf)", arr))
    return arr


def nyquist_frequencies(f, dt: float) -> np.ndarray:
    """``f`` [Hz] as a 1-D array of finite values in [0, f_N], f_N = 1/(2 dt) (dt [s] > 0)."""
    f = finite_array("f [Hz]", f, ndim=1)
    f_n = 0.5 / positive("dt [s]", dt)
    if np.any(f < 0) or np.any(f > f_n * (1 + 1e-12)):
        raise ConfigurationError(expected_given("f [Hz]", f"values in [0, f_N = {f_n}]", f))
    return f


def check_shape(what: str, value, shape: Sequence[int | None]) -> None:
    """Check ``value.shape`` against ``shape``, where ``None`` matches any length."""
    got = tuple(getattr(value, "shape", np.shape(value)))
    ok = len(got) == len(shape) and all(s is None or s == g for s, g in zip(shape, got))
    if not ok:
        spec = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"{what}: expected shape {spec}, got {got}")


def reject_unknown(what: str, given: dict, allowed: Sequence[str]) -> None:
    """Raise if ``given`` (e.g. ``**kwargs``) has keys outside ``allowed``."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ConfigurationError(
            f"{what}: unknown option(s) {', '.join(map(repr, unknown))}; "
            f"expected some of {', '.join(map(repr, sorted(allowed)))}"
        )


def frozen(value, *, dtype=float) -> np.ndarray | None:
    """A read-only float copy of ``value`` (``None`` stays ``None``), for frozen dataclasses.

    Frozen dataclasses hold numpy arrays; making them read-only keeps them from being changed in
    place behind the dataclass's back.
    """
    if value is None:
        return None
    a = np.array(value, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a
