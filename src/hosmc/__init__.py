"""hosmc: adaptive higher-order sliding mode control, simulated fast and reported honestly.

Public API, by layer (the README's layer diagram):

* model: :class:`Plant`, :func:`inverted_pendulum`, :class:`PendulumParams`, :func:`dc_motor`,
  :class:`MotorParams`, :func:`register_plant`; plants with n degrees of freedom :class:`VectorPlant`,
  :class:`LagrangianPlant`, :func:`two_link_arm` (:class:`ArmParams`), :func:`surface_vessel`
  (:class:`VesselParams`); underactuated (m < n) :func:`cart_pole`, :func:`overhead_crane`,
  :func:`double_pendulum_cart`; signals
  :class:`Signal`, :func:`constant`, :func:`sine`, :func:`pulse`; :class:`Sensor`, :class:`Actuator`,
  :class:`Estimator` (output feedback);
* controllers: :class:`APIDTOSMC`, :class:`APIDSOSMC`, :class:`ATOSMC`, :class:`SMC`, :class:`SuperTwisting`,
  :class:`NestedHOSM3`, :class:`QuasiContinuousHOSM3`, :data:`CONTROLLERS`, :func:`make_controller`,
  :func:`register_controller`;
* simulate: :func:`simulate` -> :class:`SimResult` (:class:`Status`), :func:`per_channel` (the laws of a plant
  with several axes, :mod:`hosmc.vector_loop`), :mod:`hosmc.metrics`,
  :func:`run_batch` -> :class:`BatchResult` (many runs in one compiled call), :class:`RealtimeController`;
* studies: :mod:`hosmc.scenario`, :mod:`hosmc.study`, :mod:`hosmc.paper`;
* shipped data: :mod:`hosmc.resources` (the paper's scenarios, the example studies).

The core needs numpy, numba and rocket-fft only; the command line, plots, studies and adapters need the
extras (``pip install 'hosmc[cli]'``, ``[control]``, ``[gym]``, ``[dask]``; ``[all]`` for everything).
"""

# noqa: F401 below - they register the loops of the multivariable and the underactuated laws
from . import joint_batch, joint_loop, metrics, resources, underactuated_loop  # noqa: F401
from ._version import __version__
from .arm import ArmParams, two_link_arm
from .batch import BatchResult, run_batch
from .cart_pole import CartPoleParams, cart_pole, cart_pole_energy, pole_energy
from .controllers import (
    APIDSOSMC,
    APIDTOSMC,
    ATOSMC,
    SMC,
    NestedHOSM3,
    OpenLoop,
    QuasiContinuousHOSM3,
    SuperTwisting,
    get_controller,
    make_controller,
    register_controller,
)  # fmt: skip
from .controllers import REGISTRY as CONTROLLERS
from .crane import CraneParams, crane_energy, overhead_crane
from .double_pendulum import DoublePendulumParams, double_pendulum_cart, double_pendulum_energy
from .motor import MotorParams, dc_motor
from .pendulum import PendulumParams, inverted_pendulum
from .plant import Plant
from .realism import Actuator, Estimator, Sensor
from .realtime import RealtimeController
from .registry import register_plant
from .results import SimResult, Status
from .signals import Pulse, Signal, Sine, constant, pulse, sine, zero
from .simulator import simulate
from .vector_loop import per_channel
from .vector_plant import LagrangianPlant, VectorPlant
from .vessel import VesselParams, surface_vessel

__all__ = [
    "__version__", "metrics", "resources", "APIDTOSMC", "APIDSOSMC", "ATOSMC", "SMC", "SuperTwisting", "NestedHOSM3",
    "QuasiContinuousHOSM3", "OpenLoop", "CONTROLLERS", "get_controller", "make_controller", "register_controller",
    "register_plant", "PendulumParams", "inverted_pendulum", "MotorParams", "dc_motor", "Plant", "RealtimeController",
    "VectorPlant", "LagrangianPlant", "ArmParams", "two_link_arm", "VesselParams", "surface_vessel",
    "Actuator", "Sensor", "Estimator", "run_batch", "BatchResult",
    "SimResult", "Status", "Pulse", "Signal", "Sine", "constant", "pulse", "sine", "zero", "simulate",
    "per_channel", "CartPoleParams", "cart_pole", "cart_pole_energy", "pole_energy", "CraneParams", "overhead_crane",
    "crane_energy", "DoublePendulumParams", "double_pendulum_cart", "double_pendulum_energy",
]  # fmt: skip
