"""Registries of named extensions, filled by the package and by other installed packages (entry points).

A registry maps a name (as written in scenario files and on the command line) to an object: a plant entry
(:data:`hosmc.registry.PLANTS`) or a controller class (:data:`hosmc.controllers.REGISTRY`). hosmc
registers its own at import; another installed package adds its own by declaring an entry point in the
group of the registry (``hosmc.plants``, ``hosmc.controllers``), see ``docs/extending.md``:

.. code-block:: toml

    [project.entry-points."hosmc.controllers"]
    my_pid = "my_package.controllers:MyPID"

Entry points are discovered once, the first time a registry is read, without importing anything; an entry
point is imported (loaded) the first time its name is looked up, or when the registry's values are
listed. A failure to load one is a :class:`PluginError` naming the entry point, its distribution and the
cause, raised whenever that name is used (it never hides the names that do load). A command that uses no
plug-in (``hosmc reproduce``) imports them all first (:meth:`Registry.load_all`) and reports the broken ones
as warnings before it writes anything.
"""

from __future__ import annotations

import importlib.metadata
import threading
from collections.abc import Callable, Iterator, MutableMapping
from typing import Any, Generic, TypeVar

from .validation import InputError, short_repr

__all__ = ["PluginError", "Registry"]

T = TypeVar("T")


class PluginError(InputError):
    """An extension could not be registered: a broken entry point, a clash of names, a malformed object."""


def _describe(ep: importlib.metadata.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    origin = f" of distribution '{dist.name}'" if dist is not None and getattr(dist, "name", None) else ""
    return f"{ep.group} entry point '{ep.name}' ({ep.value}){origin}"


class Registry(MutableMapping[str, T], Generic[T]):
    """Names to extensions, completed lazily from the entry points of ``group``.

    Parameters
    ----------
    kind : str
        What is registered, for messages (``"plant"``, ``"controller"``).
    group : str
        Entry-point group read for other packages' extensions.
    adopt : callable
        ``adopt(name, obj) -> T``: checks an object loaded from an entry point named ``name`` and returns
        what to store, or raises :class:`PluginError` (without the entry point's name; it is added).
    """

    def __init__(self, kind: str, group: str, adopt: Callable[[str, Any], T]) -> None:
        self.kind, self.group, self._adopt = kind, group, adopt
        self._items: dict[str, T] = {}
        self._pending: dict[str, importlib.metadata.EntryPoint] | None = None
        self._errors: dict[str, PluginError] = {}
        # a batch may look names up from several threads; an entry point is imported by one of them
        self._lock = threading.RLock()

    # -- entry points ---------------------------------------------------------------------------
    def _discover(self) -> dict[str, importlib.metadata.EntryPoint]:
        with self._lock:
            return self._discover_locked()

    def _discover_locked(self) -> dict[str, importlib.metadata.EntryPoint]:
        if self._pending is None:
            pending: dict[str, importlib.metadata.EntryPoint] = {}
            for ep in importlib.metadata.entry_points(group=self.group):
                if ep.name in pending and pending[ep.name].value != ep.value:
                    self._errors[ep.name] = PluginError(
                        f"{_describe(ep)} clashes with {_describe(pending[ep.name])}: two {self.kind}s named "
                        f"'{ep.name}'; uninstall one of the distributions"
                    )
                pending.setdefault(ep.name, ep)
            self._pending = pending
        return self._pending

    def _load(self, name: str) -> None:
        """Import the entry point ``name`` if it is pending; raise its :class:`PluginError` if broken."""
        if name in self._items and self._pending is not None and name not in self._pending and name not in self._errors:
            return  # the common case: a name already known, no entry point left to import for it
        with self._lock:
            self._load_locked(name)

    def _load_locked(self, name: str) -> None:
        if name in self._errors:
            raise self._errors[name]
        ep = self._discover().pop(name, None)
        if ep is None:
            return
        try:
            if name in self._items:
                raise PluginError(
                    f"a {self.kind} named '{name}' is already registered by {short_repr(self._items[name])}"
                )
            try:
                obj = ep.load()
            except Exception as err:  # noqa: BLE001 - any failure of a foreign import is reported as one line
                raise PluginError(f"cannot import it: {type(err).__name__}: {err}") from err
            self._items[name] = self._adopt(name, obj)
        except PluginError as err:
            self._errors[name] = PluginError(f"{_describe(ep)}: {err}")
            raise self._errors[name] from err.__cause__

    def load_all(self) -> list[PluginError]:
        """Import every entry point not imported yet; the errors of those that cannot be used.

        A broken entry point does not stop the others from loading, and its error is raised again whenever
        its name is used. A command that needs no plug-in calls this first to report the broken ones as
        warnings, before it writes anything.
        """
        with self._lock:
            for name in list(self._discover()):
                try:
                    self._load_locked(name)
                except PluginError:
                    pass  # recorded in self._errors, returned below
            return list(self._errors.values())

    def usable(self) -> dict[str, T]:
        """Every extension that can be used, by name (entry points imported, the broken ones left out)."""
        with self._lock:
            self.load_all()
            return dict(self._items)

    def register(self, name: str, value: T, owner: Callable[[T], str], *, replace: bool = False) -> None:
        """Register ``value`` as ``name``: the one rule of every registry.

        Registering the same value again does nothing. Another value under a name already taken is a
        :class:`PluginError` naming both (``owner(value)`` says where each comes from), unless
        ``replace=True``, which says the caller means to replace it.
        """
        with self._lock:
            taken = self._items.get(name)
            if taken is not None and taken == value:
                return
            if taken is not None and not replace:
                raise PluginError(
                    f"{self.kind} name '{name}' is taken by {owner(taken)}; choose another name for "
                    f"{owner(value)} (or pass replace=True to replace it)"
                )
            self._items[name] = value

    def registered(self, name: str) -> T | None:
        """What is registered as ``name`` so far (``None`` if nothing), without loading entry points."""
        return self._items.get(name)

    # -- mapping --------------------------------------------------------------------------------
    def __getitem__(self, name: str) -> T:
        self._load(name)
        return self._items[name]

    def __setitem__(self, name: str, value: T) -> None:
        self._items[name] = value

    def __delitem__(self, name: str) -> None:
        del self._items[name]

    def __contains__(self, name: object) -> bool:
        return name in self._items or name in self._discover() or name in self._errors

    def __iter__(self) -> Iterator[str]:
        names = dict.fromkeys(self._items)
        names.update(dict.fromkeys(self._discover()))
        names.update(dict.fromkeys(self._errors))
        return iter(list(names))

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __repr__(self) -> str:
        return f"Registry({self.kind}s: {', '.join(self)})"
