"""Standard vehicle-dynamics test procedures on the closed-loop model (``ve.procedures``).

Each is a function returning a `ProcedureResult` (``.kpis``, ``.save(folder)``); the
command ``vehicle-eom procedure NAME`` runs them by their standard names.
"""

from vehicle_eom.runtime.procedures.avoidance import double_lane_change, sine_with_dwell, sine_with_dwell_gradient
from vehicle_eom.runtime.procedures.common import ProcedureResult, SingleTrack, published_vehicle, single_track, vehicle
from vehicle_eom.runtime.procedures.handling import (
    frequency_response,
    frequency_response_gradients,
    steady_state_circular,
    steady_state_circular_gradient,
    step_steer,
    step_steer_gradient,
    step_steer_time_gradients,
)
from vehicle_eom.runtime.procedures.longitudinal import acceleration, braking, braking_gradient

#: command-line name -> function
PROCEDURES = {
    "steady-state-circular": steady_state_circular,
    "step-steer": step_steer,
    "frequency-response": frequency_response,
    "double-lane-change": double_lane_change,
    "sine-with-dwell": sine_with_dwell,
    "braking": braking,
    "acceleration": acceleration,
}


def step_steer_gradients(res, free=None, kpis=None) -> dict:
    """{kpi: gradient} of the step steer: yaw_rate_gain (`step_steer_gradient`) and the
    threshold crossings and overshoot (`step_steer_time_gradients`); ``kpis`` picks some."""
    want = set(kpis or GRADIENT_KPIS["step-steer"])
    out = {"yaw_rate_gain": step_steer_gradient(res, free)} if "yaw_rate_gain" in want else {}
    if want - {"yaw_rate_gain"}:
        out.update({k: g for k, g in step_steer_time_gradients(res, free).items() if k in want})
    return out


def _one(fn):
    def gradient(res, free=None, kpis=None) -> dict:
        g = fn(res, free)
        return {g["kpi"]: g}

    gradient.__doc__ = f"{{kpi: gradient}} of `{fn.__name__}`."
    return gradient


#: procedure -> the function (result, free=None, kpis=None) -> {kpi: gradient} of its KPIs
GRADIENTS = {
    "step-steer": step_steer_gradients,
    "steady-state-circular": _one(steady_state_circular_gradient),
    "braking": _one(braking_gradient),
    "sine-with-dwell": _one(sine_with_dwell_gradient),
    "frequency-response": lambda res, free=None, kpis=None: {
        k: g for k, g in frequency_response_gradients(res, free).items() if kpis is None or k in kpis
    },
}
#: procedure -> the KPIs its gradient function differentiates
GRADIENT_KPIS = {
    "step-steer": [
        "yaw_rate_gain",
        "yaw_rate_response_time_s",
        "yaw_rate_overshoot",
        "lateral_acceleration_response_time_s",
    ],  # fmt: skip
    "steady-state-circular": ["understeer_gradient_deg_per_g"],
    "braking": ["stopping_distance"],
    "sine-with-dwell": ["yaw_rate_ratio_1s"],
    "frequency-response": ["yaw_rate_gain_1hz_ratio", "yaw_rate_phase_1hz_deg"],
}


def save_kpi_gradient(grads: dict, folder) -> list:
    """kpi_gradients.json and kpi_gradients.png (ranked normalised gradients, a panel per KPI) in
    ``folder``; ``grads`` is {kpi: gradient} (or one gradient)."""
    import json
    from pathlib import Path

    from vehicle_eom.runtime.files import atomic_write_text
    from vehicle_eom.runtime.reports.plots import save_figure, subplots

    folder = Path(folder)
    if "kpi" in grads:
        grads = {grads["kpi"]: grads}
    path = folder / "kpi_gradients.json"
    atomic_write_text(path, json.dumps(grads, indent=2) + "\n")
    n = len(grads)
    cols = min(n, 2)
    rows = (n + cols - 1) // cols
    fig, axes = subplots(rows, cols, figsize=(6.5 * cols, 5.5 * rows), squeeze=False)
    hatched = False
    for ax, grad in zip(axes.ravel(), grads.values()):
        ranked = sorted(grad["normalised"].items(), key=lambda kv: -abs(kv[1]))[:15][::-1]
        ref = grad.get("reference_values", {})
        bars = ax.barh([k + (" *" if k in ref else "") for k, _ in ranked], [v for _, v in ranked],
                       color=["tab:red" if v < 0 else "tab:blue" for _, v in ranked])  # fmt: skip
        for bar, (k, _) in zip(bars, ranked):
            if k in ref:
                bar.set_hatch("//")
                bar.set_alpha(0.6)
                hatched = True
        ax.axvline(0, color="0.3", lw=0.8)
        ax.set_xlabel(f"normalised gradient (p/g) dg/dp of {grad['kpi']} [-]")
        ax.set_title(f"{grad['kpi']} = {grad['value']:.4g}", fontsize=10)
        ax.grid(axis="x", alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    if hatched:
        fig.text(0.5, 0.01, "* hatched: parameter at 0, normalised by a reference value", ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.04 / rows, 1, 1))
    return [path, save_figure(fig, folder / "kpi_gradients.png")]


__all__ = [
    "GRADIENTS",
    "GRADIENT_KPIS",
    "braking_gradient",
    "step_steer_gradients",
    "frequency_response_gradients",
    "step_steer_time_gradients",
    "sine_with_dwell_gradient",
    "acceleration",
    "braking",
    "PROCEDURES",
    "ProcedureResult",
    "SingleTrack",
    "double_lane_change",
    "published_vehicle",
    "save_kpi_gradient",
    "sine_with_dwell",
    "frequency_response",
    "single_track",
    "steady_state_circular",
    "step_steer",
    "step_steer_gradient",
    "steady_state_circular_gradient",
    "vehicle",
]
