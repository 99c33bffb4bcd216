"""Plants and controllers defined in a Python file next to a scenario, without writing a package.

A scenario (or a study's ``[set]``) names what a file defines::

    [plant]
    source = "maglev.py:MAGLEV"        # a hosmc.registry.PlantEntry in maglev.py

    [controllers.pid_fl]
    source = "pid.py:PIDFL"            # a ControllerParams subclass whose NAME is "pid_fl"

The path is relative to the file that names it (``base`` files included); ``:NAME`` may be left out when
the file defines exactly one object of the kind asked for. On the command line, ``--plugin FILE`` (every
command) registers every plant entry and controller class the file defines, so scenarios can name them by
``model`` and in ``scenario.controllers`` as if they were built in.

A file is imported once per process, keyed by its resolved path: a second scenario naming it, or a study's
runs, reuse the module. What it defines is registered with :func:`hosmc.registry.register_plant` and
:func:`hosmc.controllers.register_controller`, the functions every built-in and entry-point extension goes
through, so the same checks apply. A missing file, a name it does not define, an object of the wrong kind
and a file that raises while it is imported are each one :class:`hosmc.validation.InputError` line.
Installed packages keep using entry points (:mod:`hosmc.plugins`).

Examples
--------
>>> from hosmc.sources import split_source
>>> split_source("maglev.py:MAGLEV")
('maglev.py', 'MAGLEV')
>>> split_source("maglev.py")
('maglev.py', None)
"""

from __future__ import annotations

import errno
import hashlib
import importlib.util
import os
import re
import stat
import sys
import threading
from pathlib import Path
from types import ModuleType
from typing import Any

from .controllers import ControllerParams, register_controller
from .plugins import PluginError
from .registry import PLANTS, PlantEntry, register_plant
from .validation import InputError

__all__ = ["SourceError", "split_source", "load_file", "plant_from_file", "controller_from_file", "load_plugin"]

_lock = threading.RLock()
#: resolved path -> the imported module, or the error its import gave (a file is imported once)
_MODULES: dict[Path, ModuleType | InputError] = {}


class SourceError(InputError):
    """A Python file named by ``source`` or ``--plugin`` cannot be used; ``str(err)`` is ``"FILE: problem"``.

    Parameters
    ----------
    file : str
        The file as the user named it.
    problem : str
        What is wrong with it, e.g. ``"Python file not found"``.
    """

    def __init__(self, file: str, problem: str) -> None:
        self.file, self.problem = file, problem
        super().__init__(f"{file}: {problem}")


def split_source(text: str) -> tuple[str, str | None]:
    """``"FILE:NAME"`` -> ``(FILE, NAME)``; ``"FILE"`` -> ``(FILE, None)``.

    The name is what follows the last ``:`` when it is an identifier (so ``C:\\x.py`` stays a path).
    """
    path, sep, name = text.rpartition(":")
    if sep and name.isidentifier() and path:
        return path, name
    return text, None


def _module_name(real: Path) -> str:
    stem = re.sub(r"\W", "_", real.stem) or "file"
    digest = hashlib.sha256(str(real).encode()).hexdigest()[:12]
    return f"hosmc_user_{stem}_{digest}"


def _resolve(path: str | os.PathLike[str], shown: str) -> Path:
    p = Path(path)
    try:
        real = p.resolve(strict=True)
        st = real.stat()
    except (FileNotFoundError, NotADirectoryError):
        raise SourceError(shown, "Python file not found") from None
    except RuntimeError:  # Python < 3.13 reports a symlink loop as RuntimeError
        raise SourceError(shown, "is a symlink loop") from None
    except OSError as err:
        why = "is a symlink loop" if err.errno == errno.ELOOP else f"cannot be read ({err.strerror})"
        raise SourceError(shown, why) from None
    if not stat.S_ISREG(st.st_mode):
        raise SourceError(shown, "is not a regular file")
    return real


def load_file(path: str | os.PathLike[str], *, shown: str | None = None) -> ModuleType:
    """Import the Python file ``path`` once per process (keyed by its resolved path) and return the module.

    Parameters
    ----------
    path : path
        The file, absolute or relative to the working directory.
    shown : str, optional
        How the file is named in errors (default ``str(path)``).

    Raises
    ------
    SourceError
        The file does not exist, is not a regular file, or raised while it was imported (the exception's
        type and text are given; a later call raises the same error without importing it again).
    """
    shown = str(path) if shown is None else shown
    real = _resolve(path, shown)
    with _lock:
        got = _MODULES.get(real)
        if got is None:
            got = _import(real, shown)
            _MODULES[real] = got
    if isinstance(got, InputError):
        raise got
    return got


def _import(real: Path, shown: str) -> ModuleType | InputError:
    name = _module_name(real)
    spec = importlib.util.spec_from_file_location(name, real)
    if spec is None or spec.loader is None:
        return SourceError(shown, "cannot be imported as a Python file")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses and numba look the module up by name while it runs
    try:
        spec.loader.exec_module(mod)
    except BaseException as err:  # noqa: BLE001 - a user file's failure, whatever it is, is one line
        del sys.modules[name]
        if isinstance(err, KeyboardInterrupt):
            raise
        text = " ".join(str(err).split())
        return SourceError(shown, f"importing it raised {type(err).__name__}" + (f": {text}" if text else ""))
    return mod


def _plants(mod: ModuleType) -> dict[str, PlantEntry]:
    return {k: v for k, v in vars(mod).items() if isinstance(v, PlantEntry)}


def _controllers(mod: ModuleType) -> dict[str, type[ControllerParams]]:
    # classes defined in this file, not the ones it imports (ControllerParams itself, a built-in law)
    return {
        k: v for k, v in vars(mod).items()
        if isinstance(v, type) and issubclass(v, ControllerParams) and v.__module__ == mod.__name__
    }  # fmt: skip


def _pick(mod: ModuleType, shown: str, name: str | None, found: dict[str, Any], kind: str) -> Any:
    """The object ``name`` of ``mod`` if it is one of ``found`` (objects of ``kind``), or the only one of them."""
    have = f"it defines {', '.join(found)}" if found else "it defines none"
    if name is None:
        if len(found) != 1:
            raise SourceError(shown, f"name one {kind} as 'FILE:NAME' ({have})")
        return next(iter(found.values()))
    if not hasattr(mod, name):
        raise SourceError(shown, f"defines no '{name}' (a {kind}: {have})")
    if name not in found:
        obj = getattr(mod, name)
        what = f"class {obj.__name__}" if isinstance(obj, type) else type(obj).__name__
        raise SourceError(shown, f"'{name}' is a {what}, not a {kind} ({have})")
    return found[name]


def _register_plant(entry: PlantEntry, shown: str) -> PlantEntry:
    if PLANTS.registered(entry.name) == entry:
        return entry  # this file's entry, registered already (a file is imported once)
    try:
        register_plant(entry.name, entry.params_type, entry.factory, entry.description)
    except PluginError as err:
        raise SourceError(shown, str(err)) from None
    return entry


def _register_controller(cls: type[ControllerParams], shown: str) -> type[ControllerParams]:
    try:
        return register_controller(cls)
    except PluginError as err:
        raise SourceError(shown, str(err)) from None


def plant_from_file(source: str, *, relative_to: str | os.PathLike[str] | None = None) -> PlantEntry:
    """Import the file of ``source`` (``"FILE[:NAME]"``), register its plant entry and return it.

    ``NAME`` is a module-level :class:`hosmc.registry.PlantEntry`; without it the file must define exactly
    one. ``relative_to`` is the directory a relative ``FILE`` is read from (default: the working directory).
    """
    path, name = split_source(source)
    full = Path(relative_to) / path if relative_to is not None else Path(path)
    mod = load_file(full, shown=path)
    return _register_plant(_pick(mod, path, name, _plants(mod), "hosmc.registry.PlantEntry"), path)


def controller_from_file(source: str, *, relative_to: str | os.PathLike[str] | None = None) -> type[ControllerParams]:
    """Import the file of ``source`` (``"FILE[:NAME]"``), register its controller class and return it.

    ``NAME`` is a :class:`hosmc.controllers.ControllerParams` subclass defined in the file; without it the
    file must define exactly one.
    """
    path, name = split_source(source)
    full = Path(relative_to) / path if relative_to is not None else Path(path)
    mod = load_file(full, shown=path)
    kind = "hosmc.controllers.ControllerParams subclass"
    return _register_controller(_pick(mod, path, name, _controllers(mod), kind), path)


def load_plugin(path: str | os.PathLike[str]) -> list[str]:
    """``--plugin FILE``: import ``FILE`` and register every plant entry and controller class it defines.

    Returns
    -------
    list of str
        The registered names, plants first.

    Raises
    ------
    SourceError
        As :func:`load_file`; also when the file defines neither a plant entry nor a controller class, or
        when a registration is refused.
    """
    shown = str(path)
    mod = load_file(path, shown=shown)
    plants, ctrls = _plants(mod), _controllers(mod)
    if not plants and not ctrls:
        raise SourceError(
            shown, "defines no plant entry (hosmc.registry.PlantEntry) and no controller class "
            "(a hosmc.controllers.ControllerParams subclass)",
        )  # fmt: skip
    names = [_register_plant(e, shown).name for e in plants.values()]
    names += [_register_controller(cls, shown).NAME for cls in ctrls.values()]
    return names
