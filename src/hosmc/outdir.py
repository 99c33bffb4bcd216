"""Output directories: which command owns one, and the one way to write a file into it atomically.

Every command that writes a directory (``hosmc run``, ``sweep``, ``tune``, ``reproduce``, ``export-c``, ``hil plant``)
follows one rule, :func:`claim`:

* a missing or empty directory becomes the command's: it writes the ownership marker ``.hosmc-output`` (JSON)
  (``{"command": "tune", "files": [...]}``, the names it writes there) before anything else;
* a directory whose marker names the same command is written again: the command replaces only the files
  its marker lists (``replace``; ``hosmc run`` and ``export-c`` only with ``--force``);
* a directory made by another command is refused, with or without ``--force``;
* a directory without a marker that holds files is refused; with ``--force`` the command writes into it
  only if none of its files is there already, so it never overwrites a file it did not write and never
  leaves a mix of its files and someone else's under the same names.

A refusal is one line naming the directory and the reason (:class:`OutputDirError`, exit code 2).
"""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Callable, Collection, Iterable, Mapping
from pathlib import Path
from typing import IO

from .validation import InputError

__all__ = ["MARKER", "OutputDirError", "claim", "check_replaceable", "owner", "record", "write_marker", "atomic_write",
           "atomic_write_all", "tmp_name"]

#: The ownership marker in every output directory.
MARKER = ".hosmc-output"


class OutputDirError(InputError):
    """An output directory a command may not write (one line, exit code 2)."""


def tmp_name(path: Path) -> Path:
    """A fresh temporary name beside ``path`` (hidden, unique per process and call): ``.NAME.PID.HEX.tmp``."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


Data = str | bytes | Callable[[IO[bytes]], None]


def atomic_write(path: str | os.PathLike[str], data: Data) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory and a rename.

    ``data`` is text (UTF-8), bytes, or a function that writes into the open binary file (a large table
    streamed by ``numpy.savetxt``). A reader (or a rerun after a kill) sees the old file or the new one,
    never half of one; the temporary file is removed if the write fails (a full disk). This is the one
    atomic write of the package (:func:`atomic_write_all` for several files at once)."""
    return atomic_write_all({path: data})[0]


def atomic_write_all(files: Mapping[str | os.PathLike[str], Data]) -> list[Path]:
    """Write several files so that either every one is replaced or none is.

    Each file's data goes to a temporary file beside its target and to the disk (``fsync``) first; only
    when all are written is each renamed into place. On a failure (a full disk) the temporary files are
    removed and the targets are as they were. Returns the targets' paths in the order given."""
    staged: list[tuple[Path, Path]] = []
    done = 0  # how many are renamed into place
    try:
        for target, data in files.items():
            path = Path(target)
            tmp = tmp_name(path)
            # os.open with 0o666 honours the umask (a mkstemp file would be private to the user)
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
            staged.append((tmp, path))
            with os.fdopen(fd, "wb") as f:
                if callable(data):
                    data(f)
                else:
                    f.write(data.encode() if isinstance(data, str) else data)
                f.flush()
                os.fsync(f.fileno())
        for i, (tmp, path) in enumerate(staged):
            os.replace(tmp, path)
            done = i + 1
    except BaseException:
        for tmp, _ in staged[done:]:
            tmp.unlink(missing_ok=True)
        raise
    return [path for _, path in staged]


def _shown(names: Iterable[str]) -> str:
    names = sorted(names)
    return ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")


def owner(out: Path) -> tuple[str, set[str]] | None:
    """The command that owns ``out`` and the names it wrote there, from its marker; None without one."""
    m = out / MARKER
    if not m.is_file():
        return None
    try:
        doc = json.loads(m.read_bytes())
        command, files = doc["command"], doc["files"]
        if not isinstance(command, str) or not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise TypeError
    except (OSError, ValueError, KeyError, TypeError):
        raise OutputDirError(f"{m}: is not a readable ownership marker; delete the directory or use another "
                             "--out") from None
    return command, set(files)


def write_marker(out: Path, command: str, files: Iterable[str]) -> None:
    """Record ``command`` as the owner of ``out`` and of ``files`` (names inside it)."""
    doc = {"command": command, "files": sorted(set(files) - {MARKER})}
    atomic_write(out / MARKER, json.dumps(doc, indent=1) + "\n")


def record(out: Path, command: str, files: Iterable[str]) -> None:
    """Add ``files`` to what ``command`` owns in ``out`` (before writing them; ``out`` was claimed)."""
    have = owner(out)
    write_marker(out, command, (have[1] if have is not None else set()) | set(files))


def claim(
    out: str | os.PathLike[str],
    command: str,
    outputs: Collection[str],
    *,
    force: bool = False,
    replace: bool = True,
) -> Path:
    """Check that ``hosmc command`` may write ``outputs`` into ``out`` (see the module docstring); make the
    directory its own and return it.

    Parameters
    ----------
    out : path
        The output directory.
    command : str
        The command's name (``"tune"``).
    outputs : collection of str
        Names (files or directories directly inside ``out``) the command writes.
    force : bool
        Write into a directory without a marker that holds files (none of ``outputs`` among them).
    replace : bool
        Whether the command may replace the files it wrote there earlier (resume, rerun).

    Raises
    ------
    OutputDirError
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"--out {out}: exists and is not a directory")
    have = owner(out) if out.is_dir() else None
    entries = {p.name for p in out.iterdir()} - {MARKER} if out.is_dir() else set()
    owned: set[str] = set()
    if have is not None:
        cmd, owned = have
        if cmd != command:
            raise OutputDirError(f"--out {out}: holds the output of 'hosmc {cmd}', which 'hosmc {command}' does not "
                                 "write into; use another --out")  # fmt: skip
        again = entries & owned & set(outputs)
        if again and not replace:
            raise OutputDirError(f"--out {out}: already holds {_shown(again)} of an earlier 'hosmc {command}'; use "
                                 "--force to replace them, or another --out")  # fmt: skip
    elif entries and not force:
        raise OutputDirError(f"--out {out}: holds {len(entries)} file(s) that 'hosmc {command}' did not write "
                             f"({_shown(entries)}); use another --out, or --force to write beside them")  # fmt: skip
    foreign = (entries - owned) & set(outputs)
    if foreign:
        raise OutputDirError(f"--out {out}: holds {_shown(foreign)}, which 'hosmc {command}' would overwrite but did "
                             "not write; move them away or use another --out")  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    write_marker(out, command, owned | set(outputs))
    return out


def check_replaceable(out: Path, command: str, incoming: Collection[str] = ()) -> set[str]:
    """Check that ``command`` may replace its own files in ``out`` as a whole (``hosmc run --force``); return
    the names in ``out`` it did not write, which the caller keeps (moves into the new directory).

    ``out`` must hold the output of the same command; a file it did not write that bears one of the
    ``incoming`` names (those of the new output) is refused: it would be lost or mixed in."""
    have = owner(out)
    if have is None or have[0] != command:
        made = "no hosmc command" if have is None else f"'hosmc {have[0]}'"
        raise OutputDirError(f"--out {out}: does not hold the output of 'hosmc {command}' (made by {made}); "
                             "refusing to replace it, even with --force")  # fmt: skip
    extra = {p.name for p in out.iterdir()} - have[1] - {MARKER}
    clash = extra & set(incoming)
    if clash:
        raise OutputDirError(f"--out {out}: holds {_shown(clash)}, which 'hosmc {command}' would overwrite but did "
                             "not write; move them away or use another --out")  # fmt: skip
    return extra
