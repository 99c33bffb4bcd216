"""The output directory of a tuning run: its files, the ownership rule (:mod:`hosmc.outdir`), its lock and
its identity file ``tune.json``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .._version import code_fingerprint
from ..results import atomic_write_text, dumps_json
from .store import StoreError, check_recorded_hash, lock_output_dir
from .tune_optuna import STORAGE
from .tune_record import RECORD
from .tune_spec import TuneSpec

__all__ = ["TUNE_JSON", "TUNE_LOCK", "OUTPUTS"]

TUNE_JSON, TUNE_LOCK = "tune.json", "tune.lock"
#: Files and directories a tuning run writes into its output directory (and only these).
OUTPUTS = (
    TUNE_JSON,
    TUNE_LOCK,
    STORAGE,
    f".{STORAGE}.tmp",
    RECORD,
    f"{STORAGE}-wal",
    f"{STORAGE}-shm",
    "trials.csv",
    "best.toml",
    "summary.json",
    "summary.md",
    "plots",
)


class _TuneDir:
    """The output directory of a tuning run, locked while open (see the module docstring)."""

    def __init__(self, spec: TuneSpec, out: Path, force: bool) -> None:
        self.spec, self.out, self.force = spec, out, force
        self._lock: Any = None

    def __enter__(self) -> _TuneDir:
        out, tj = self.out, self.out / TUNE_JSON
        if (out / STORAGE).exists() and not tj.exists():
            raise StoreError(out, f"holds {STORAGE} but no {TUNE_JSON}: not a complete tuning run; use another --out "
                             "or move it away")  # fmt: skip
        self._lock = lock_output_dir(out, TUNE_LOCK, "tune", OUTPUTS, self.force, "tuning run")
        try:
            if tj.exists():
                check_recorded_hash(tj, self.spec.hash, "tuning run")
            doc = {"hash": self.spec.hash, "code": code_fingerprint(), "source": self.spec.source,
                   "tune": self.spec.describe()}  # fmt: skip
            atomic_write_text(tj, dumps_json(doc, indent=2, sort_keys=True) + "\n")
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None
