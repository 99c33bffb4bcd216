"""A single-link robot arm with an uncertain payload, under APID-TOSMC with actuator saturation.

    J q'' + b q' + M g l_c sin(q) = tau,   J = M l_c^2 + J_0

so ``F = -(b q' + M g l_c sin q) / J`` and ``G = 1 / J``. The controller believes the payload mass is
1.0 kg; the true one is 1.4 kg. The torque saturates at 30 N m. The step is 45 degrees.

Run: ``python examples/single_link_arm.py``
"""

import math
from dataclasses import dataclass

import hosmc
from hosmc import metrics


@dataclass(frozen=True)
class ArmParams:
    M: float = 1.0  # link + payload mass [kg]
    l_c: float = 0.4  # distance of the centre of mass from the joint [m]
    J0: float = 0.02  # motor and link inertia about the joint [kg m^2]
    b: float = 0.1  # viscous friction [N m s/rad]
    g: float = 9.81  # [m/s^2]


def F(t, q, qd, p):
    J = p.M * p.l_c**2 + p.J0
    return -(p.b * qd + p.M * p.g * p.l_c * math.sin(q)) / J


def G(t, q, qd, p):
    return 1.0 / (p.M * p.l_c**2 + p.J0)


arm = hosmc.Plant(
    "single_link_arm", F, G, ArmParams(M=1.4), nominal=ArmParams(M=1.0),
    labels=("q", "q_dot", "tau"), units=("rad", "rad/s", "N m"),
)  # fmt: skip
for ctrl in (hosmc.APIDTOSMC(switching="sat"), hosmc.SuperTwisting()):
    r = hosmc.simulate(
        arm, ctrl, x0=(0.0, 0.0), T=8.0, Ts=1e-3,
        reference=hosmc.constant(math.pi / 4), actuator=hosmc.Actuator(u_max=30.0),
    )  # fmt: skip
    ts = metrics.settling_time(r.t, r["e"], settle_tol=0.01)
    print(f"{ctrl.LABEL}: {r.status_line()}")
    print(f"  settling into +-0.01 rad: {ts:.3f} s; max |tau| applied = {metrics.max_abs(r.t, r['u_applied']):.2f} N m")
    print(f"  IAE = {metrics.iae(r.t, r['e']):.4f} rad s, overshoot = {max(0.0, r['e'].max()):.4f} rad")
    if not r.ok or not ts < 6.0:
        raise SystemExit(f"{ctrl.LABEL}: the arm did not settle")
