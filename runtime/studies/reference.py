"""Each parameter's reference value: the seed size and normaliser of sensitivities and gradients.

A parameter's relative change p_j dy/dp_j needs p_j != 0; a parameter at zero is normalised by
a reference value instead (the module docstring of runtime/studies/sensitivity.py), which
`studies.sensitivity` and `studies.gradient` both report.
"""

from __future__ import annotations

import numpy as np

from vehicle_eom.runtime.inputs.params import bound_value


def reference_scales(sim, plan, speed, p, idx) -> tuple[np.ndarray, list[str]]:
    """Each parameter's reference value (seed size and normaliser) and how it was chosen.

    |p_j| ("nominal"); for a parameter at zero, half its allowed range where that is finite
    ("half range"), else the change that moves no row of the DAE residual at the trimmed
    start more than the largest change of that row under any other parameter's relative
    change ("natural scale"; all of the model's parameters, so it does not depend on the
    subset). A unit instead can be absurd: 1 kg s^2/rad^2 of the omega^2 term of the fuel
    map is 9e4 kg per stroke; the sensitivity states then reach 1e8 and IDAS's
    initialisation fails, and the normalised sensitivity is meaningless.
    """
    theta = p[idx]
    scale = np.abs(theta)
    how = ["nominal"] * len(idx)
    entries = {e["name"]: e for e in sim.model.manifest["parameters"]}
    zero = theta == 0
    for k in np.flatnonzero(zero):
        e = entries[sim.model.parameter_names[idx[k]]]
        low, high = bound_value(e["low"]), bound_value(e["high"])
        if np.isfinite(low) and np.isfinite(high) and high > low:
            scale[k], how[k] = (high - low) / 2, "half range"
            zero[k] = False
    if not zero.any():
        return scale, how
    m = sim.model
    u0 = plan.inputs_at(plan.t0)[:, 0]
    x0, z0 = sim.trim(p, u0, speed, plan.gear0())
    jac = m.jac_dae(t=0.0, x=x0, z=z0, u=u0, p=p)  # the generated Jacobians
    J = np.abs(np.vstack([np.array(jac["dode_dp"]), np.array(jac["dalg_dp"])]))
    typical = (J * np.abs(p)).max(axis=1)  # over every parameter, not only the chosen ones
    for k in np.flatnonzero(zero):
        j = idx[k]
        rows = (J[:, j] > 0) & (typical > 0)
        scale[k], how[k] = (np.min(typical[rows] / J[rows, j]), "natural scale") if rows.any() else (1.0, "unit")
    return scale, how
