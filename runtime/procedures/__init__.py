"""Standard vehicle-dynamics test procedures on the closed-loop model (``ve.procedures``).

Each is a function returning a `ProcedureResult` (``.kpis``, ``.save(folder)``); the
command ``vehicle-eom procedure NAME`` runs them by their standard names.
"""

from vehicle_eom.runtime.procedures.avoidance import double_lane_change, sine_with_dwell, sine_with_dwell_gradient
from vehicle_eom.runtime.procedures.common import ProcedureResult, SingleTrack, published_vehicle, single_track, vehicle
from vehicle_eom.runtime.procedures.handling import (
    frequency_response,
    steady_state_circular,
    steady_state_circular_gradient,
    step_steer,
    step_steer_gradient,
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

#: procedure -> the function giving its KPI's gradient from its result
GRADIENTS = {
    "step-steer": step_steer_gradient,
    "steady-state-circular": steady_state_circular_gradient,
    "braking": braking_gradient,
    "sine-with-dwell": sine_with_dwell_gradient,
}
#: procedure -> the KPI its gradient function differentiates
GRADIENT_KPIS = {
    "step-steer": "yaw_rate_gain",
    "steady-state-circular": "understeer_gradient_deg_per_g",
    "braking": "stopping_distance",
    "sine-with-dwell": "yaw_rate_ratio_1s",
}


def save_kpi_gradient(grad: dict, folder) -> list:
    """kpi_gradients.json and kpi_gradients.png (ranked normalised gradient) in ``folder``."""
    import json
    from pathlib import Path

    from vehicle_eom.runtime.files import atomic_write_text
    from vehicle_eom.runtime.reports.plots import save_figure, subplots

    folder = Path(folder)
    path = folder / "kpi_gradients.json"
    atomic_write_text(path, json.dumps({grad["kpi"]: grad}, indent=2) + "\n")
    ranked = sorted(grad["normalised"].items(), key=lambda kv: -abs(kv[1]))[:15][::-1]
    fig, ax = subplots(1, 1, figsize=(6.5, 5.5))
    ref = grad.get("reference_values", {})
    bars = ax.barh([k + (" *" if k in ref else "") for k, _ in ranked], [v for _, v in ranked],
                   color=["tab:red" if v < 0 else "tab:blue" for _, v in ranked])  # fmt: skip
    for bar, (k, _) in zip(bars, ranked):
        if k in ref:
            bar.set_hatch("//")
            bar.set_alpha(0.6)
    if ref:
        fig.text(0.5, 0.01, "* hatched: parameter at 0, normalised by a reference value", ha="center", fontsize=8)
    ax.axvline(0, color="0.3", lw=0.8)
    ax.set_xlabel(f"normalised gradient (p/g) dg/dp of {grad['kpi']} [-]")
    ax.set_title(f"{grad['kpi']} = {grad['value']:.4g}", fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return [path, save_figure(fig, folder / "kpi_gradients.png")]


__all__ = [
    "GRADIENTS",
    "GRADIENT_KPIS",
    "braking_gradient",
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
