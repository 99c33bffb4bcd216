"""The record of a tuning run, ``trials.jsonl``: what it asked and told, to verify Optuna's storage on resume.

Optuna's storage (``optuna.db``) is a file anyone can edit, and its own writes are not atomic per trial:
asking a trial commits the trial, then each parameter on its own. The tuning run therefore keeps its own
append-only record next to it, one JSON line per event, flushed to disk:

``{"event": "asked", "number": n, "params": {...}, "study": HASH}``
    written once trial ``n`` has been asked completely (every parameter stored);
``{"event": "told", "number": n, "params": {...}, "value": c, "study": HASH}``
    written (and synced) before trial ``n`` is told its cost ``c``.

On resume (:func:`reconcile`) every finished trial in storage must equal its last ``told`` line and
every running one its ``asked`` line, bit for bit; a trial the record does not know is the last one,
asked when the run was killed: it is deleted from storage and asked again, which gives the same trial
(the sampler is seeded by the trial number). Anything else (a value or a parameter edited, a trial
added or removed) is refused with one line naming the file. A line torn by a kill is ignored.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from .store import StoreError

__all__ = ["RECORD", "TrialRecord", "Recorded"]

RECORD = "trials.jsonl"


@dataclass(frozen=True)
class Recorded:
    """What the record says of one trial: the parameters it was asked with, and its cost once told."""

    params: dict[str, float] | None = None
    told: tuple[dict[str, float], float] | None = None


class TrialRecord:
    """The append-only record ``DIR/trials.jsonl`` of one tuning study (identified by its hash)."""

    def __init__(self, path: Path, study_hash: str) -> None:
        self.path, self.hash = path, study_hash
        self._f: IO[str] | None = None

    def read(self) -> dict[int, Recorded]:
        """Every trial the record names, by number (the last line of a trial and event wins)."""
        out: dict[int, Recorded] = {}
        try:
            raw = self.path.read_bytes()
        except FileNotFoundError:
            return out
        except OSError as err:
            raise StoreError(self.path, f"cannot be read ({err.strerror or err})") from None
        for line in raw.split(b"\n"):
            d = _parse(line, self.hash)
            if d is None:
                continue
            n, rec = d["number"], out.get(d["number"], Recorded())
            if d["event"] == "asked":
                out[n] = Recorded(d["params"], rec.told)
            else:
                out[n] = Recorded(rec.params if rec.params is not None else d["params"], (d["params"], d["value"]))
        return out

    def _append(self, lines: list[str], sync: bool) -> None:
        try:
            self._write(lines, sync)
        except OSError as err:  # a full disk: one line naming the file (the trials so far are kept)
            raise StoreError(self.path, f"cannot be written ({err.strerror or err}); free disk space and rerun the "
                             "same command to resume") from None  # fmt: skip

    def _write(self, lines: list[str], sync: bool) -> None:
        if self._f is None:
            torn = self.path.exists() and self.path.stat().st_size > 0 and not _ends_with_newline(self.path)
            self._f = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open while the run writes
            if torn:
                self._f.write("\n")  # end a line torn by a kill, so that the next one stands on its own
        self._f.write("".join(lines))
        self._f.flush()
        if sync:
            os.fsync(self._f.fileno())

    def asked(self, number: int, params: dict[str, float]) -> None:
        """Record that trial ``number`` was asked completely, with ``params``."""
        self._append([self._line("asked", number, params)], sync=False)

    def told(self, items: list[tuple[int, dict[str, float], float]]) -> None:
        """Record the costs of trials about to be told (synced: a told trial always has its line)."""
        self._append([self._line("told", n, p, v) for n, p, v in items], sync=True)

    def _line(self, event: str, number: int, params: dict[str, float], value: float | None = None) -> str:
        d: dict[str, Any] = {"event": event, "number": number, "params": {k: float(v) for k, v in params.items()},
                             "study": self.hash}  # fmt: skip
        if value is not None:
            d["value"] = float(value)
        return json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=True) + "\n"

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as f:
        f.seek(-1, os.SEEK_END)
        return f.read(1) == b"\n"


def _parse(line: bytes, study_hash: str) -> dict[str, Any] | None:
    """A record line as a dict if it is complete and of this study, else None (torn or foreign)."""
    if not line.strip():
        return None
    try:
        d = json.loads(line)
    except ValueError:
        return None
    if not isinstance(d, dict) or d.get("study") != study_hash or d.get("event") not in ("asked", "told"):
        return None
    n, params = d.get("number"), d.get("params")
    if isinstance(n, bool) or not isinstance(n, int) or n < 0 or not isinstance(params, dict):
        return None
    if not all(isinstance(v, float) for v in params.values()):
        return None
    if d["event"] == "told" and not isinstance(d.get("value"), float):
        return None
    return d


def _same(a: dict[str, float], b: dict[str, float]) -> bool:
    """Equal parameter sets, bit for bit (a float that went through JSON comes back exactly)."""
    return a.keys() == b.keys() and all(float(a[k]) == float(b[k]) for k in a)


def reconcile(trials: list[Any], record: dict[int, Recorded], storage_path: Path) -> list[Any]:
    """Check the trials in storage against the record; return the trials to delete (asked when killed).

    Parameters
    ----------
    trials : list of optuna.trial.FrozenTrial
        Every trial in storage.
    record : dict
        :meth:`TrialRecord.read`.
    storage_path : Path
        The storage file, named in the error.

    Raises
    ------
    StoreError
        A trial in storage differs from the record, or the record misses a trial that is not the last.
    """
    trials = sorted(trials, key=lambda t: t.number)
    stale: list[Any] = []

    def refuse(n: int, what: str) -> StoreError:
        return StoreError(storage_path, f"trial {n} {what} (the file was edited or damaged); delete the output "
                          "directory to start over, or use another --out")  # fmt: skip

    for t in trials:
        rec = record.get(t.number)
        state = t.state.name
        if state == "COMPLETE":
            if rec is None or rec.told is None:
                raise refuse(t.number, f"is finished but {RECORD} has no cost for it")
            params, value = rec.told
            if not _same(dict(t.params), params) or t.value != value:
                raise refuse(t.number, f"does not match what the run recorded in {RECORD}")
        elif state == "RUNNING":
            if rec is None or rec.params is None:
                stale.append(t)  # asked when the run was killed: maybe partial, asked again
            elif not _same(dict(t.params), rec.params):
                raise refuse(t.number, f"has other parameters than those recorded in {RECORD}")
            elif stale:
                raise refuse(t.number, "follows a trial that was never recorded")
        elif state == "WAITING":
            if t.number != 0 or len(trials) != 1:
                raise refuse(t.number, "is waiting, which a hosmc tuning run leaves only for trial 0")
        else:
            raise refuse(t.number, f"is in state {state}, which a hosmc tuning run never leaves")
    return stale
