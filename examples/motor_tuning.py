"""The tuning guide's worked example: APID-TOSMC on a current-limited DC motor (docs/tuning_guide.md).

The motor of ``scenarios/motor/step.toml``, ``theta'' = -(b/J) theta' + (K_t/J) i - friction`` with the
current clipped at 2 A, follows a smooth 1 rad step over 3 s. APID-TOSMC runs twice: with the paper's gains
(tuned for the cart-pendulum) and with the gains the guide's rules give for this motor
(``scenarios/motor/step_guide.toml``):

* ``switching = "sat"``: the paper's sign switch has an amplitude ``k3 / (k_d_hat G_n)`` = 50 / 5 = 10 A in
  the current, five times the limit; the boundary layer makes the control continuous;
* ``k3 = 2.5``: switching amplitude 0.5 A, inside the 0.64 A the move leaves free (nominal), and
  ``k3 > k_d_hat sup |mu|`` (about 2 rad/s^2 for +-30 % on J and b);
* ``phi = 2 k3 Ts = 0.005``: the layer's gain ``k3 / phi`` = 500 1/s keeps ``(k3 / phi) Ts`` = 0.5;
* ``k_p_hat0 = 20, k_i_hat0 = 100`` (``k_d_hat0 = 1``): the sliding set's error dynamics
  ``e'' + 20 e' + 100 e = 0`` have a double root at 10 rad/s (GUESS: about the motor's pole b/J), where the
  paper's (10, 5, 1) put the slow root at 0.53 rad/s.

Each is run on the nominal motor and on two motors 30 % off the controller's model (a GUESS of the spread).
The example asserts the accuracy the guide states: after the move, ``|e| <= 1e-4 rad`` with the command never
beyond the 2 A limit (no sample clipped), on all three motors.

Run: ``python examples/motor_tuning.py``
"""

from hosmc import metrics
from hosmc.resources import scenario_dir
from hosmc.scenario_io import load

FILES = {  # the paper's gains (step.toml) and the guide's (step_guide.toml: the same step, other gains)
    "paper": scenario_dir() / "motor" / "step.toml",
    "guide": scenario_dir() / "motor" / "step_guide.toml",
}
MOTORS = {  # true plant / nominal model (J, b, tau_c): the controller always has the nominal
    "nominal": (1.0, 1.0, 1.0),
    "J, b, tau_c +30 %": (1.3, 1.3, 1.3),
    "J -30 %, b, tau_c +30 %": (0.7, 1.3, 1.3),
}
E_AFTER = 1e-4  # [rad] max |e| after the move, the stated accuracy (the guide: measured 3.7e-5)
U_LIMIT = 2.0  # [A]

worst = {}
for gains, path in FILES.items():
    c = load(path).controllers["apid_tosmc"]
    print(
        f"APID-TOSMC, {gains} gains ({path.name}): switching {c.switching!r}, k3 = {c.k3:g}, phi = {c.phi:g}, "
        f"(k_p, k_i, k_d)_hat0 = ({c.k_p_hat0:g}, {c.k_i_hat0:g}, {c.k_d_hat0:g}), beta = ({c.beta1:g}, {c.beta2:g})"
    )
    for motor, factors in MOTORS.items():
        nominal = {"J": 0.01, "b": 0.1, "tau_c": 0.005}  # step.toml's [plant.nominal]
        ov = {f"plant.true.{k}": v * f for (k, v), f in zip(nominal.items(), factors, strict=True)}
        sc = load(path, overrides={"scenario.controllers": ["apid_tosmc"], **ov})
        res = sc.run("apid_tosmc")
        m = metrics.evaluate(res, sc.metrics)
        print(
            f"  {motor:24s} {res.status_line():6s} IAE {m['IAE']:.3g} rad s, max |e| after the move "
            f"{m['peak_after_event']:.3g} rad, saturated {100 * m['saturated_share']:.1f} % of samples, "
            f"max |u| commanded {m['u_max']:.3g} A (applied {m['u_applied_max']:.3g} A), TV {m['TV']:.3g} A"
        )
        w = worst.setdefault(gains, {"ok": True, "e": 0.0, "u": 0.0, "sat": 0.0})
        w["ok"] &= res.ok
        w["e"] = max(w["e"], m["peak_after_event"])
        w["u"] = max(w["u"], m["u_max"])
        w["sat"] = max(w["sat"], m["saturated_share"])

g = worst["guide"]
print(
    f"guide's gains, worst of the three motors: max |e| after the move {g['e']:.3g} rad (bound {E_AFTER} rad), "
    f"max |u| commanded {g['u']:.3g} A (limit {U_LIMIT} A), saturated share {g['sat']:.3g}"
)
if not (g["ok"] and g["e"] <= E_AFTER and g["u"] <= U_LIMIT and g["sat"] == 0.0):
    raise SystemExit("the guide's gains miss the stated accuracy within the 2 A limit")
p = worst["paper"]
print(f"paper's gains: saturated up to {100 * p['sat']:.0f} % of the samples, asking for up to {p['u']:.3g} A")
