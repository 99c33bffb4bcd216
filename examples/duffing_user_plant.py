"""A user-defined plant in a few lines: a forced Duffing oscillator tracked by APID-TOSMC.

    x'' = -delta x' - alpha x - beta x^3 + b (u + d_u) + rho

The controller's model (nominal) has a 20 % error in the cubic stiffness and in the input gain: the
parametric uncertainty of the paper's Eq. (2) is just ``nominal != true``.

Run: ``python examples/duffing_user_plant.py``
"""

from dataclasses import dataclass

import hosmc
from hosmc import metrics


@dataclass(frozen=True)
class DuffingParams:
    delta: float = 0.3  # damping [1/s]
    alpha: float = -1.0  # linear stiffness [1/s^2] (negative: double well)
    beta: float = 1.0  # cubic stiffness [1/(m^2 s^2)]
    b: float = 1.0  # input gain [m/s^2 per N]


def F(t, x, xd, p):
    return -p.delta * xd - p.alpha * x - p.beta * x**3


def G(t, x, xd, p):
    return p.b


def valid(t, x, xd, p):
    return abs(x) < 10.0  # a run beyond +-10 m is reported as having left the valid region


true = DuffingParams()
nominal = DuffingParams(beta=1.2, b=0.8)
plant = hosmc.Plant("duffing", F, G, true, nominal=nominal, valid=valid, units=("m", "m/s", "N"))

reference = hosmc.sine(amplitude=1.0, omega=2.0)  # x_d = sin(2t), derivatives analytic
rho = hosmc.sine(amplitude=0.5, omega=5.0)  # unmodelled forcing [m/s^2]
print(f"{'controller':<16}{'status':<8}{'IAE [m s]':>12}{'max|e| after 2 s':>18}{'TV(u) [N]':>12}")
for ctrl in (hosmc.APIDTOSMC(), hosmc.APIDTOSMC(switching="sat"), hosmc.SuperTwisting(), hosmc.SMC(switching="sat")):
    r = hosmc.simulate(plant, ctrl, x0=(0.5, 0.0), T=10.0, Ts=1e-3, reference=reference, rho=rho)
    late = metrics.max_abs(r.t, r["e"], (2.0, 10.0))
    label = ctrl.LABEL + ("/sat" if getattr(ctrl, "switching", "sign") == "sat" else "")
    tv = metrics.total_variation(r.t, r["u"])
    print(f"{label:<16}{r.status:<8}{metrics.iae(r.t, r['e']):>12.4f}{late:>18.2e}{tv:>12.1f}")
    if not r.ok or late > 0.05:
        raise SystemExit(f"{label} did not track the reference")
