"""The paper's setpoint case (section 3.1) through the Python API.

Pendulum from theta(0) = pi/8, theta_d = 0, rho(t) = 1 + sin(pi t/2) rad/s^2 added to theta'', and a
1000 N cart-force pulse of 1 ms (duration GUESSED, reconstruction §1.3) at t = 2.5 s. APID-TOSMC with the paper's
gains; eps = 0.01 and the initial gains (10, 5, 1) are GUESSES (reconstruction §2.1.8).

Run: ``python examples/paper_setpoint.py``
"""

import math

import hosmc
from hosmc import metrics

plant = hosmc.inverted_pendulum()
controller = hosmc.APIDTOSMC()  # the paper's beta1, beta2, k1..k3, gammas; "smooth" singular term
rho = hosmc.Signal(offset=1.0, sines=(hosmc.Sine(amplitude=1.0, omega=math.pi / 2),))
kick = hosmc.pulse(magnitude=1000.0, start=2.5, duration=1e-3)

res = hosmc.simulate(plant, controller, x0=(math.pi / 8, 0.0), T=10.0, Ts=1e-3, rho=rho, d_u=kick)
print("status:", res.status_line())
m = metrics.integral_metrics(res.t, res["e"])
s = metrics.sum_metrics(res.t, res["e"], sum_period=0.01)
print(f"integral  IAE={m['IAE']:.4f} rad s  ITAE={m['ITAE']:.4f} rad s^2  ISE={m['ISE']:.5f} rad^2 s")
print(f"sum@10ms  IAE={s['IAE_sum']:.3f}  ITAE={s['ITAE_sum']:.3f}  ISE={s['ISE_sum']:.4f}")
print("paper Table 1 (APID-TOSMC): IAE=15.1146  ITAE=20.6926  ISE=1.1023")
print("(the paper states neither units nor sampling: docs/reconstruction.md §4.3)")
print(f"k_p_hat: {res['ctrl.k_p_hat'][0]:.3f} -> {res['ctrl.k_p_hat'][-1]:.3f}")
print(f"final |theta| = {abs(res['x'][-1]):.2e} rad")
if not res.ok or abs(res["x"][-1]) > 0.01:
    raise SystemExit("the pendulum was not stabilised")
