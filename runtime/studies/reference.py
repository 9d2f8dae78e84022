"""Each parameter's reference value: the seed size and normaliser of sensitivities and gradients.

A parameter's relative change p_j dy/dp_j needs p_j != 0; a parameter at zero is normalised by
a reference value instead (`reference_scales`), which `studies.sensitivity` and
`studies.gradient` both report. Its normalised score is the effect of a change of that
size, not of a relative change, so rankings list parameters at zero apart (`ranked_apart`):
a coefficient at zero never leads a ranking of the parameters normalised by their own value.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from vehicle_eom.runtime.inputs.params import bound_value

#: How the ranking header states the sign convention of every normalised score.
SIGNED = "signed: + means the result rises with p"


def _map_groups() -> dict[str, tuple[str, ...]]:
    """Each engine-map coefficient -> the coefficients of its map (eq 14, 15, 16; `studies.mapfit`)."""
    from vehicle_eom.runtime.studies.mapfit import MAPS

    return {n: spec["names"] for spec in MAPS.values() for n in spec["names"]}


def reference_scales(sim, plan, speed, p, idx) -> tuple[np.ndarray, list[str]]:
    """Each parameter's reference value (seed size and normaliser) and how it was chosen.

    |p_j| ("nominal"); for a parameter at zero:

    - half its allowed range where that is finite ("half range");
    - for a coefficient of an engine map (eq 14, 15, 16: q_c = sum_k b_k phi_k(omega_p, h)),
      the change that moves the map by its own value at the trimmed start: |map| / |phi_j|
      ("map scale"; b4 of eq 16: q_c / omega_p^2). The residual's derivatives give it
      without naming the map's inputs: each coefficient's column is g phi_k with one factor
      g = d(residual)/d(map), so |sum_k J_k b_k| / |J_j| = |map| / |phi_j|;
    - else the change that moves no row of the DAE residual at the trimmed start more than
      the largest change of that row under any other parameter's relative change ("natural
      scale"; all of the model's parameters, so it does not depend on the subset).

    A unit instead can be absurd: 1 kg s^2/rad^2 of the omega^2 term of the fuel map is 9e4 kg
    per stroke; the sensitivity states then reach 1e8 and IDAS's initialisation fails, and
    the normalised sensitivity is meaningless.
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
    signed = np.vstack([np.array(jac["dode_dp"]), np.array(jac["dalg_dp"])])
    J = np.abs(signed)
    typical = (J * np.abs(p)).max(axis=1)  # over every parameter, not only the chosen ones
    groups = _map_groups()
    names = m.parameter_names
    for k in np.flatnonzero(zero):
        j = idx[k]
        group = [names.index(n) for n in groups.get(names[j], ()) if n in names]
        if group:
            value = np.abs(signed[:, group] @ p[group])  # g * (the map's value), per row
            rows = (J[:, j] > 0) & (value > 0)
            if rows.any():
                r = int(np.argmax(np.where(rows, J[:, j], -1.0)))  # the row the term moves most
                scale[k], how[k] = value[r] / J[r, j], "map scale"
                continue
        rows = (J[:, j] > 0) & (typical > 0)
        scale[k], how[k] = (np.min(typical[rows] / J[rows, j]), "natural scale") if rows.any() else (1.0, "unit")
    return scale, how


def ranked_apart(scores: Mapping[str, float], reference) -> tuple[list[tuple[str, float]], list[tuple[str, float]]]:
    """Two rankings by |score|, largest first, of signed normalised scores {parameter: score}.

    The first holds the parameters normalised by their own value; the second those at zero
    (the names in ``reference``), normalised by a reference value. A reference value is a
    choice of scale, so their scores are listed apart and never outrank the others.
    """
    ordered = sorted(scores.items(), key=lambda kv: -abs(kv[1]))
    return [kv for kv in ordered if kv[0] not in reference], [kv for kv in ordered if kv[0] in reference]


def bar_rows(scores: Mapping[str, float], reference, top: int = 15) -> tuple[list[tuple[str, float]], int]:
    """The bars of a ranked chart, top to bottom: the ``top`` largest parameters normalised by
    their own value, then (below a line) up to five parameters at zero; and how many of the
    first kind there are."""
    ranked, apart = ranked_apart(scores, reference)
    ranked = ranked[: max(top - min(len(apart), 5), 1)]
    return ranked + apart[:5], len(ranked)


def draw_bars(ax, scores: Mapping[str, float], reference, top: int = 15) -> bool:
    """Draw `bar_rows` as horizontal bars on ``ax``: red below 0; parameters at zero marked " *",
    hatched, below a line. True where any parameter at zero is drawn."""
    rows, n_plain = bar_rows(scores, reference, top)
    rows = rows[::-1]  # barh draws bottom up
    bars = ax.barh([k + (" *" if k in reference else "") for k, _ in rows], [v for _, v in rows],
                   color=["tab:red" if v < 0 else "tab:blue" for _, v in rows])  # fmt: skip
    for bar, (k, _) in zip(bars, rows):
        if k in reference:
            bar.set_hatch("//")
            bar.set_alpha(0.6)
    n_apart = len(rows) - n_plain
    if n_apart:
        ax.axhline(n_apart - 0.5, color="k", lw=1.0)
        # the axis of the parameters normalised by their own value: a bar at zero beyond it is cut, its value written
        plain = [abs(v) for k, v in rows if k not in reference]
        lim = 1.15 * max(plain + [1e-300]) if plain else None
        if lim:
            ax.set_xlim(min(-lim * 0.05, *[v * 1.15 for k, v in rows if k not in reference]),
                        max(lim * 0.05, *[v * 1.15 for k, v in rows if k not in reference]))  # fmt: skip
            lo, hi = ax.get_xlim()
            for y, (k, v) in enumerate(rows):
                if k in reference and not lo <= v <= hi:
                    ax.text(hi if v > 0 else lo, y, f"{v:.3g} ", ha="right" if v > 0 else "left", va="center",
                            fontsize=8)  # fmt: skip
    ax.axvline(0, color="0.3", lw=0.8)
    return bool(n_apart)
