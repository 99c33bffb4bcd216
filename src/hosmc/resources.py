"""The data files shipped inside the package: the paper's scenarios and the example studies.

They live in ``hosmc/data/`` (in a checkout ``src/hosmc/data/``, with the root ``scenarios`` and ``studies``
links pointing there), so an installed wheel has them as well as the repository::

    data/scenarios/setpoint.toml, path_following.toml   the paper's two experiments
    data/scenarios/variants/*.toml                      one open reading of the paper changed each
    data/scenarios/motor/*.toml                         a current-limited DC motor (step, step_guide, sine,
                                                        sine_feasible)
    data/scenarios/arm/*.toml, vessel/*.toml            plants with several axes: the two-link arm (tracking,
                                                        payload), CyberShip II (move)
    data/studies/*.toml                                 robustness studies (``hosmc sweep``) and tuning
                                                        studies (``tune_*.toml``, ``hosmc tune``)

They are read through :mod:`importlib.resources`, never through a path relative to the source file.

Examples
--------
>>> from hosmc import resources
>>> (resources.scenario_dir() / "setpoint.toml").is_file()
True
>>> sorted(p.name for p in resources.study_dir().glob("*.toml"))  # doctest: +NORMALIZE_WHITESPACE
['fault_tolerance.toml', 'million_setpoint.toml', 'monte_carlo_setpoint.toml', 'tune_motor.toml',
 'tune_path.toml', 'tune_setpoint.toml']
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["data_dir", "scenario_dir", "study_dir"]


def data_dir() -> Path:
    """The directory of the shipped data (``hosmc/data``).

    Returns
    -------
    pathlib.Path
        A real directory on disk. hosmc is installed as files (a wheel or an editable install, never a zip),
        so the traversable that :func:`importlib.resources.files` returns is a path; anything else is an
        installation hosmc does not support, reported as such.
    """
    root = resources.files("hosmc") / "data"
    if not isinstance(root, Path):  # a zipped install: the study and scenario loaders need real files
        raise RuntimeError(f"hosmc's data is not on the file system ({root!r}); install hosmc unzipped")
    return root


def scenario_dir() -> Path:
    """The shipped scenario directory: ``setpoint.toml``, ``path_following.toml`` and ``variants/``.

    Returns
    -------
    pathlib.Path
        ``hosmc/data/scenarios``.
    """
    return data_dir() / "scenarios"


def study_dir() -> Path:
    """The shipped study directory (study files for ``hosmc sweep``).

    Returns
    -------
    pathlib.Path
        ``hosmc/data/studies``; each study's ``base`` is relative to it (``../scenarios/setpoint.toml``).
    """
    return data_dir() / "studies"
