"""Short summaries of results for a terminal and a notebook: the lines of a repr and a small HTML table.

The results (`Model`, `FitResult`, `SensitivityResult`, `SweepResult`) say what they hold
in a few lines; their data stay behind attributes and conversions (``to_xarray``).
"""

from __future__ import annotations

import html

#: Most names a repr lists before it says how many there are.
SHOWN = 8


def shortened(names, shown: int = SHOWN) -> str:
    """``a, b, c, ... (n in all)``: the first ``shown`` names and their count."""
    names = [str(n) for n in names]
    if len(names) <= shown:
        return ", ".join(names)
    return ", ".join(names[:shown]) + f", ... ({len(names)} in all)"


def with_unit(name: str, unit: str) -> str:
    """``name [unit]``, or the bare name when the unit is unknown."""
    return f"{name} [{unit}]" if unit else name


def parameter_units(ds) -> dict[str, str]:
    """Unit of each parameter of an xarray Dataset with a ``parameter_unit`` coordinate (else empty)."""
    if ds is None or "parameter_unit" not in ds.coords:
        return {}
    return dict(zip(ds["parameter"].values.tolist(), ds["parameter_unit"].values.tolist()))


def html_table(header, rows, caption: str = "", note: str = "") -> str:
    """A small HTML table (every cell escaped), with a caption above and a note below."""
    cell = "<td style='text-align:left'>{}</td>".format
    head = "".join(f"<th style='text-align:left'>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(cell(html.escape(str(v))) for v in row) + "</tr>" for row in rows)
    cap = f"<caption style='text-align:left'>{html.escape(caption)}</caption>" if caption else ""
    tail = f"<p>{html.escape(note)}</p>" if note else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>{tail}"
