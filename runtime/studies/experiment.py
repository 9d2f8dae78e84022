"""The paper's experiment: both engine approaches under identical conditions.

Writes approach1.csv and approach2.csv (output vocabulary), fig3.png (Approach 2's
torque and cyclic fuel delivery, as the paper's Fig. 3), fig4.png (trajectories and
speeds, as Fig. 4), summary.json, and returns the comparison table and the checks
against what the paper reports.
"""

from __future__ import annotations

import json
from pathlib import Path

from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.reports import plots
from vehicle_eom.runtime.run import simulate_scenario

PAPER = {"v_initial": 5.0, "v_final": {"1": 13.0, "2": 15.0}, "tolerance": 0.5}
#: (label, summary key, format) of the comparison table: fixed decimals per row, so both
#: columns show the same digits (13.00 and 15.00, not 13 and 15.01)
ROWS = (
    ("final speed [m/s]", "v_final", ".2f"),
    ("lateral displacement [m]", "lateral_displacement", ".2f"),
    ("peak |sideslip| [rad]", "peak_abs_sideslip", ".5f"),
    ("peak |yaw rate| [rad/s]", "peak_abs_yaw_rate", ".4f"),
    ("min N_i [N]", "min_normal_load", ".0f"),
    ("min number of DOF", "min_n_dof", "d"),
    ("mode switches", "n_switches", "d"),
)


def run_comparison(
    out: Path, *, scenario="paper", param_files=(), model_dir=None, compiled=True, tyre=None, dof="smooth", tir=None,
    vehicle=None,
):
    """Run both approaches, write the files, and return (solutions, summaries, checks).

    ``dof="variable"`` runs the variable-DOF variants and also writes modes.png;
    ``compiled=False`` the interpreted model; ``tir``: tyre property files, ``vehicle``: a
    car of the vehicle library (`choice.ModelChoice`).
    """
    from vehicle_eom.runtime.files import output_path

    out = output_path(out)
    out.mkdir(parents=True, exist_ok=True)
    sols, summaries = {}, {}
    for a in ("1", "2"):
        sol = simulate_scenario(
            scenario,
            approach=a,
            tyre=tyre,
            param_files=param_files,
            model_dir=model_dir,
            compiled=compiled,
            throw=False,
            dof=dof,
            tir=tir,
            vehicle=vehicle,
        )
        sol.to_csv(out / f"approach{a}.csv")
        sols[a] = sol
        summaries[a] = sol.summary()
    if sols["2"].success:
        plots.figure3(sols["2"], out / "fig3.png")
    plots.figure4({f"Approach {a}": s for a, s in sols.items()}, out / "fig4.png")
    if dof == "variable":
        plots.modes({f"Approach {a}": s for a, s in sols.items()}, out / "modes.png")
    checks = paper_checks(summaries)
    atomic_write_text(out / "summary.json", json.dumps({"approaches": summaries, "checks": checks}, indent=2) + "\n")
    return sols, summaries, checks


def paper_checks(summaries: dict) -> list[tuple[str, bool]]:
    """What the paper reports, checked against the two runs."""
    tol = PAPER["tolerance"]
    s1, s2 = summaries["1"], summaries["2"]
    checks = [("both runs completed", s1["status"] == 0 and s2["status"] == 0)]
    if s1["status"] == 0 and s2["status"] == 0:
        for a, s in summaries.items():
            target = PAPER["v_final"][a]
            checks.append(
                (
                    f"Approach {a}: {s['v_initial']:.2f} -> {s['v_final']:.2f} m/s "
                    f"(paper: about 5 -> {target:.0f}, within {tol})",
                    abs(s["v_initial"] - 5.0) <= tol and abs(s["v_final"] - target) <= tol,
                )
            )
        checks.append(
            ("Approach 2 has the larger lateral displacement", s2["lateral_displacement"] > s1["lateral_displacement"])
        )
        checks.append(
            (
                "both stable: |sideslip| < 0.1 rad and all wheels on the road",
                all(s["peak_abs_sideslip"] < 0.1 and s["min_normal_load"] > 0 for s in (s1, s2)),
            )
        )
    return checks


def format_table(summaries: dict) -> str:
    lines = [f"{'':28s}{'Approach 1':>14s}{'Approach 2':>14s}"]
    for label, key, spec in ROWS:
        vals = [summaries[a].get(key) for a in ("1", "2")]
        if all(v is None for v in vals):
            continue
        cells = "".join(f"{v:>14{spec}}" if isinstance(v, (int, float)) else f"{'-':>14s}" for v in vals)
        lines.append(f"{label:28s}{cells}")
    return "\n".join(lines)
