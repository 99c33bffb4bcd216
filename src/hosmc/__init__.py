"""hosmc: adaptive higher-order sliding mode control, simulated fast and reported honestly.

Public API, top to bottom:

* model: :class:`Plant`, :func:`inverted_pendulum`, :class:`PendulumParams`; signals
  :class:`Signal`, :func:`constant`, :func:`sine`, :func:`pulse`; :class:`Sensor`, :class:`Actuator`;
* controllers: :class:`APIDTOSMC`, :class:`APIDSOSMC`, :class:`ATOSMC`, :class:`SMC`,
  :class:`SuperTwisting`, :data:`CONTROLLERS`, :func:`make_controller`;
* simulate: :func:`simulate` -> :class:`SimResult`;
* metrics: :mod:`hosmc.metrics`;
* shipped data: :mod:`hosmc.resources` (the paper's scenarios, the example studies).

The core needs numpy and numba only; the command line, plots, studies and adapters need the extras
(``pip install 'hosmc[cli]'``, ``[control]``, ``[gym]``, ``[dask]``; ``[all]`` for everything).
"""

# The one version source: pyproject.toml reads it (``[tool.setuptools.dynamic]``), so does ``hosmc --version``.
__version__ = "0.1.0"

from . import metrics, resources
from .controllers import APIDSOSMC, APIDTOSMC, ATOSMC, SMC, OpenLoop, SuperTwisting, get_controller, make_controller
from .controllers import REGISTRY as CONTROLLERS
from .pendulum import PendulumParams, inverted_pendulum
from .plant import Plant
from .realism import Actuator, Sensor
from .realtime import RealtimeController
from .results import SimResult
from .signals import Pulse, Signal, Sine, constant, pulse, sine, zero
from .simulator import simulate

__all__ = [
    "__version__", "metrics", "resources", "APIDTOSMC", "APIDSOSMC", "ATOSMC", "SMC", "SuperTwisting", "OpenLoop",
    "CONTROLLERS", "get_controller", "make_controller", "PendulumParams", "inverted_pendulum", "Plant",
    "RealtimeController", "Actuator", "Sensor", "SimResult", "Pulse", "Signal", "Sine", "constant", "pulse", "sine",
    "zero", "simulate",
]  # fmt: skip
