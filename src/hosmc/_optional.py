"""Which extra of ``pip install hosmc[...]`` brings each optional dependency (one table, read by the CLI).

The core (``import hosmc``, :func:`hosmc.simulate`, the metrics, the batch engine) needs numpy, numba and
rocket-fft only. Everything else is imported where it is used, and a missing one is reported with the extra to install.
The extras themselves are declared in ``pyproject.toml``; this table must name the same ones.
"""

from __future__ import annotations

__all__ = ["EXTRA_OF", "install_hint"]

#: top-level module -> the extra that installs it
EXTRA_OF: dict[str, str] = {
    "matplotlib": "cli",
    "tqdm": "cli",
    "pyarrow": "cli",
    "scipy": "stats",
    "pandas": "pandas",
    "control": "control",
    "gymnasium": "gym",
    "dask": "dask",
    "distributed": "dask",
    "optuna": "tune",
    "cmaes": "tune",
    "tomli_w": "tune",
    "filelock": "cli",
}


def install_hint(err: ImportError) -> str | None:
    """A one-line hint for a missing optional dependency, or ``None`` if ``err`` is not about one.

    Parameters
    ----------
    err : ImportError
        The error raised by an ``import`` (its ``name`` is the missing module).

    Returns
    -------
    str or None
        ``"<module> is not installed: pip install 'hosmc[<extra>]'"``.

    Examples
    --------
    >>> install_hint(ModuleNotFoundError("No module named 'tqdm'", name="tqdm"))
    "tqdm is not installed: pip install 'hosmc[cli]'"
    >>> install_hint(ModuleNotFoundError("No module named 'nothing_known'", name="nothing_known")) is None
    True
    """
    top = (err.name or "").partition(".")[0]
    extra = EXTRA_OF.get(top)
    if extra is None:
        return None
    return f"{top} is not installed: pip install 'hosmc[{extra}]'"
