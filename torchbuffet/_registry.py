"""Name -> callable registries (``SPECTRA``, ``COHERENCE``, ``ADMITTANCE``, ``SELF_EXCITED``, ...).

A registry maps a lower-case name to a callable or class. :meth:`Registry.resolve` accepts a
registered name or a user callable with the same signature, and raises
:class:`~torchbuffet.errors.UnknownNameError` (listing the valid names) for anything else.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any, TypeVar

from .errors import ConfigurationError, UnknownNameError

T = TypeVar("T", bound=Callable[..., Any])


class Registry(Mapping[str, Callable[..., Any]]):
    """A read-mostly mapping of names to callables.

    Parameters
    ----------
    kind : str
        What the registry holds, used in error messages (e.g. ``"along-wind spectrum"``).
    """

    def __init__(self, kind: str):
        self.kind = kind
        self._items: dict[str, Callable[..., Any]] = {}

    def register(self, name: str, *aliases: str) -> Callable[[T], T]:
        """Decorator registering ``obj`` under ``name`` (and optional aliases)."""

        def deco(obj: T) -> T:
            for key in (name, *aliases):
                key = key.lower()
                if key in self._items:
                    raise ValueError(f"{self.kind} {key!r} is already registered")
                self._items[key] = obj
            return obj

        return deco

    def resolve(self, spec: str | Callable[..., Any]) -> Callable[..., Any]:
        """Return the registered callable for ``spec``, or ``spec`` itself if it is callable."""
        if isinstance(spec, str):
            try:
                return self._items[spec.lower()]
            except KeyError:
                raise UnknownNameError(self.kind, spec, self._items) from None
        if callable(spec):
            return spec
        raise UnknownNameError(self.kind, spec, self._items)

    def build(self, spec: str | Callable[..., Any], *args: Any, **options: Any) -> Any:
        """Call the resolved ``spec`` with ``args`` and ``options``.

        An option the callable does not take raises :class:`ConfigurationError` naming the
        entry (a misspelt configuration key, not a programming error); other errors propagate.
        """
        fn = self.resolve(spec)
        try:
            return fn(*args, **options)
        except TypeError as exc:
            if "unexpected keyword" in str(exc):
                name = spec if isinstance(spec, str) else getattr(spec, "__name__", repr(spec))
                raise ConfigurationError(f"{self.kind} {name!r}: {exc}") from exc
            raise

    def __getitem__(self, name: str) -> Callable[..., Any]:
        return self.resolve(name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._items)})"
