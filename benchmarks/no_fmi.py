"""(d) No FMI: the closed loop of quadcosim/components/ called in process, in the order the FMUs compute it.

Per step, as our Gauss-Seidel master on the three FMUs: the controller's outputs from the body's
outputs of t_k, the motors' models and speeds over the step, the body over the step with the new
speeds (and the previous ones for the rotor reaction), then the body's outputs of t_k+1 (Euler
angles with psi unwrapped, Euler rates). The same floating-point operations as the FMUs, so the
end state must equal the co-simulation's.
"""

from __future__ import annotations

from time import perf_counter, process_time

from quadcosim.components.parameters import load_parameters
from quadcosim.components.rigid_body import euler_angles, euler_rates, unwrap
from quadcosim.fmus.interface.table import UnknownVariable
from quadcosim.verification.reference import INTERFACES

from .workload import STEP, STEPS, prepared, start_values


def _configured(values: dict[str, dict[str, object]]) -> dict[str, object]:
    """instance -> the configure step of its FMU (quadcosim/fmus/interface) on the run's start values."""
    base = load_parameters()
    setups = {}
    for instance, interface in INTERFACES.items():
        try:
            setups[instance] = interface.configured(values[instance], base)
        except UnknownVariable as error:
            raise ValueError(f"the no-FMI loop does not model {instance}.{error.name}") from None
    return setups


def run_no_fmi() -> dict:
    """One 10 s run; {'loop_s': wall time of the loop, 'final': body outputs at the end}."""
    p = prepared()
    values = start_values(p)
    setups = _configured(values)
    body, motors, control = setups["body"].body, setups["propulsion"].propulsion, setups["controller"]
    law, refs, s, w = control.controller, control.references, setups["body"].state, setups["propulsion"].w0
    V_max = motors.V_max
    models = motors.initial_models(w, int(p.checked.infos["propulsion"].variables["phase"].start))
    angles = euler_angles(s)
    rates = euler_rates(s, angles)
    phi, theta, psi = angles
    psi = unwrap(psi, values["body"].get("psi0", 0.0))
    h = STEP
    outputs, select, advance, step = law.outputs, motors.select, motors.advance, body.advance
    began, cpu = perf_counter(), process_time()
    for _ in range(STEPS):
        out = outputs(phi, theta, psi, *rates, *refs)
        models, K, a = select(w, out[8], models)
        w_new = advance(w, out[:4], K, a, h, V_max)
        s = step(s, w_new, h, w_prev=w)
        w = w_new
        angles = euler_angles(s)
        rates = euler_rates(s, angles)
        phi, theta, psi_new = angles
        psi = unwrap(psi_new, psi)
    loop, cpu = perf_counter() - began, process_time() - cpu
    final = dict(zip(("x", "y", "z", "vx", "vy", "vz"), s[:6]))
    final.update(phi=phi, theta=theta, psi=psi, p=s[10], q=s[11], r=s[12])
    return {"loop_s": loop, "cpu_s": cpu, "final": final}
