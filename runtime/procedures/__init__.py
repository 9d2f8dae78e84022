"""Standard vehicle-dynamics test procedures on the closed-loop model (``ve.procedures``).

Each is a function returning a `ProcedureResult` (``.kpis``, ``.save(folder)``); the
command ``vehicle-eom procedure NAME`` runs them by their standard names. `PROCEDURES`
(record.py) holds one record per procedure: its function, KPI gradients, KPIs with units,
options, and why a KPI is not differentiated.
"""

from importlib import import_module

from vehicle_eom.runtime.procedures.record import PROCEDURES, Procedure

#: name -> module of this package holding it; imported at first use, so that the command
#: line reads `PROCEDURES` (record.py) without importing the model's numerics
_LAZY = {
    "double_lane_change": "avoidance",
    "sine_with_dwell": "avoidance",
    "sine_with_dwell_gradient": "avoidance",
    "ProcedureResult": "common",
    "SingleTrack": "common",
    "published_vehicle": "common",
    "single_track": "common",
    "vehicle": "common",
    "frequency_response": "handling",
    "frequency_response_gradients": "handling",
    "steady_state_circular": "handling",
    "steady_state_circular_gradient": "handling",
    "step_steer": "handling",
    "step_steer_gradient": "handling",
    "step_steer_gradients": "handling",
    "step_steer_time_gradients": "handling",
    "acceleration": "longitudinal",
    "braking": "longitudinal",
    "braking_gradient": "longitudinal",
    "split_mu_braking": "split_mu",
    "fishhook": "rollover",
    "obstacle_avoidance": "obstacle",
    "ride": "comfort",
    "bump": "comfort",
    "ride_gradient": "comfort",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


def save_kpi_gradient(grads: dict, folder) -> list:
    """kpi_gradients.json and kpi_gradients.png (ranked normalised gradients, a panel per KPI, each
    titled with the KPI's value and unit) in ``folder``; ``grads`` is {kpi: gradient} (or one
    gradient), as `Procedure.gradients` gives them."""
    import json
    from pathlib import Path

    from vehicle_eom.runtime.files import atomic_write_text
    from vehicle_eom.runtime.reports.plots import save_figure, subplots
    from vehicle_eom.runtime.studies.reference import draw_bars

    folder = Path(folder)
    if "kpi" in grads:
        grads = {grads["kpi"]: grads}
    path = folder / "kpi_gradients.json"
    atomic_write_text(path, json.dumps(grads, indent=2) + "\n")
    n = len(grads)
    cols = min(n, 2)
    rows = (n + cols - 1) // cols
    height = 5.5 * rows  # inches
    fig, axes = subplots(rows, cols, figsize=(6.5 * cols, height), squeeze=False)
    hatched = False
    for ax, grad in zip(axes.ravel(), grads.values()):
        hatched |= draw_bars(ax, grad["normalised"], grad.get("reference_values", {}))
        unit = grad.get("unit", "")
        shown = f" {unit}" if unit not in ("", "-") else ""
        ax.set_xlabel(
            f"normalised gradient (p / KPI) dKPI/dp [-], + : KPI rises with p\nKPI: {grad['kpi']} [{unit or '-'}]"
        )
        ax.set_title(f"{grad['kpi']} = {grad['value']:.4g}{shown}", fontsize=10)
        ax.grid(axis="x", alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    if hatched:
        fig.text(
            0.5,
            0.08 / height,  # inches from the bottom, below the last row's axis labels whatever the rows
            "* hatched, below the line: parameters at 0, normalised by a reference value and ranked apart",
            ha="center",
            fontsize=8,
        )
    fig.tight_layout(rect=(0, 0.3 / height, 1, 1))
    return [path, save_figure(fig, folder / "kpi_gradients.png")]


__all__ = ["PROCEDURES", "Procedure", "save_kpi_gradient", *_LAZY]
