"""Report of local sensitivities: ranking tables, heat maps and time histories."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vehicle_eom.runtime.files import atomic_write_text
from vehicle_eom.runtime.reports.plots import save_figure, subplots
from vehicle_eom.runtime.studies.reference import SIGNED


def write_sensitivity_report(out: Path, result, times=None, top: int = 12) -> None:
    """report.md, ranking.json, sensitivities.npz and a figure per output of a `SensitivityResult`, in ``out``.

    Ranked by the largest |S| at ``times`` (s), or by the time-averaged |S|, with signed scores;
    ``top`` parameters per output, and the parameters at zero in a table apart.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    basis = f"max |S| at t = {times} s" if times else "time-averaged |S|"
    lines = [
        "# Local sensitivities",
        "",
        f"S = (p / y) dy/dp, {SIGNED} (y: the output); ranking by {basis},",
        "each score with the sign of S where |S| is largest.",
        f"IDAS forward sensitivities, {result.get('method', 'interpreted')} DAE.",
        "",
    ]
    ref = result.get("reference", {})
    if ref:
        lines += [
            "Parameters at zero are normalised by a reference value instead of p, and ranked apart:",
            "",
            *[f"- {n}: {v:.4g} ({how})" for n, (v, how) in ref.items()],
            "",
        ]
    summary = {"score": f"(p / y) dy/dp, {SIGNED}; ranking by {basis}", "ranking": {}, "at_zero": {},
               "reference": {n: [v, how] for n, (v, how) in ref.items()}}  # fmt: skip
    for o in result["S"]:
        rank, apart = result.ranking(o, times), result.ranking_at_zero(o, times)
        summary["ranking"][o], summary["at_zero"][o] = rank, apart
        lines += [f"## {o}", "", "| rank | parameter | signed score |", "|---|---|---|"]
        lines += [f"| {k + 1} | {n} | {s:.4g} |" for k, (n, s) in enumerate(rank[:top])]
        if apart:
            lines += ["", "At zero, per change of the reference value (not ranked with the above):", "",
                      "| parameter | reference | signed score |", "|---|---|---|"]  # fmt: skip
            lines += [f"| {n} | {ref[n][0]:.4g} ({ref[n][1]}) | {s:.4g} |" for n, s in apart[:top]]
        lines.append("")
        save_figure(sensitivity_figure(result, o, times, top), out / f"sensitivity_{o}.png")
        lines.append(f"![{o}](sensitivity_{o}.png)")
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
    atomic_write_text(out / "ranking.json", json.dumps(summary, indent=1) + "\n")
    np.savez(
        out / "sensitivities.npz",
        t=result["t"],
        names=np.array(result["names"]),
        **{f"S_{o}": v for o, v in result["S"].items()},
        **{f"y_{o}": v for o, v in result["y"].items()},
    )


def sensitivity_figure(result, output: str, times=None, top: int = 12, rank=None):
    """A Figure of one output's normalised sensitivities: a heat map over time of its ``top``
    parameters (ranked by `ranking` with ``times``, s) and their time histories.

    ``result``: a `SensitivityResult`; ``rank``: its ranking of ``output``, where already made.
    """
    ref = result.reference
    rank = result.ranking(output, times) if rank is None else [kv for kv in rank if kv[0] not in ref]
    apart = result.ranking_at_zero(output, times)
    # parameters at zero, normalised by a reference value, ranked apart below the others and marked
    names = [n for n, _ in rank[: max(top - min(len(apart), 3), 1)]] + [n for n, _ in apart[:3]]
    cols = [result["names"].index(n) for n in names]
    labels = [f"{n} (by reference {ref[n][0]:.2g})" if n in ref else n for n in names]
    fig, ax = subplots(1, 2, figsize=(14, 4.8))
    S = result["S"][output][:, cols]
    # the colour scale of the parameters normalised by their own value: one at zero, normalised by a
    # reference value of its own choosing, may be larger and would wash out the physical ones
    plain = [k for k, n in enumerate(names) if n not in ref]
    lim = max(np.abs(S[:, plain] if plain else S).max(), 1e-300)
    im = ax[0].imshow(
        np.clip(S, -lim, lim).T, aspect="auto", cmap="RdBu_r", vmin=-lim, vmax=lim,
        extent=[result["t"][0], result["t"][-1], len(cols) - 0.5, -0.5],
    )  # fmt: skip
    ax[0].set_yticks(range(len(cols)), labels)
    n_plain = sum(1 for n in names if n not in ref)
    if 0 < n_plain < len(names):
        ax[0].axhline(n_plain - 0.5, color="k", lw=1.2)
    ax[0].set(xlabel="t [s]", ylabel="parameter", title=f"normalised sensitivity of {output}")
    fig.colorbar(im, ax=ax[0], label=f"(p/{output}) ∂{output}/∂p [-]")
    for k, (j, n) in enumerate(zip(cols, labels)):
        ax[1].plot(result["t"], result["S"][output][:, j], color=f"C{k % 10}", ls="-" if k < 10 else "--", label=n)
    ax[1].set(xlabel="t [s]", ylabel=f"(p/{output}) ∂{output}/∂p [-]", title="time histories")
    ax[1].grid(alpha=0.3)
    ax[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    fig.tight_layout(w_pad=4.0)
    return fig
