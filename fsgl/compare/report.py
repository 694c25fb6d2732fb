"""The outputs of `fsgl compare`: JSON, the printed table and the PNG figures.

The figures are drawn by fsgl.compare.plots, which imports matplotlib (the optional
`compare` extra): it is imported when a figure is written, so that `fsgl render` and
the JSON and table work without matplotlib.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from fsgl.atomic import write_atomically
from fsgl.compare.extras import extra
from fsgl.compare.results import REFERENCE, ComparisonResult, ConvergenceResult


def write_json(result: ComparisonResult | ConvergenceResult, path: Path) -> None:
    """Settings and every Measurement (no images) as indented JSON."""
    text = json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n"
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_figure(result: ComparisonResult, path: Path, exposure: float = 0.0,
                 error: str = "relative") -> None:
    """The Figure-1 style PNG: per map a row of tonemapped renders (reference first) and
    under it their false-colour error images, ``error`` = "relative" (squared error, log
    scale) or "flip" (HDR-FLIP, 0..1); ``exposure`` in stops."""
    extra("matplotlib")  # a one-line error without it
    from fsgl.compare.plots import comparison_figure  # matplotlib: only when a figure is wanted

    figure = comparison_figure(result, exposure, error)
    write_atomically(path, lambda tmp: figure.savefig(tmp, format="png"))


def plot_convergence(result: ConvergenceResult, path: Path) -> None:
    """relMSE against M, log–log, one line per sampler, one panel per map, as PNG."""
    extra("matplotlib")
    from fsgl.compare.plots import convergence_figure  # matplotlib: only when a figure is wanted

    figure = convergence_figure(result)
    write_atomically(path, lambda tmp: figure.savefig(tmp, format="png"))


def _number(value: float, spec: str) -> str:
    return format(value, spec) if math.isfinite(value) else "n/a"


def format_table(result: ComparisonResult) -> str:
    """One row per (map, sampler) and one per map's reference (its time only)."""
    headers = ["map", "sampler", "M", "relMSE", "relMSE obj", "RMSE", "FLIP", "FLIP obj", "seconds"]
    rows = []
    for m in result.maps:
        rows.append([m.name, REFERENCE, str(result.settings.reference_spp), *["-"] * 5,
                     f"{m.reference_seconds:.3f}"])
        for s in m.samplers.values():
            x = s.metrics
            rows.append([m.name, s.measurement.sampler, str(s.measurement.spp),
                         _number(x.rel_mse, ".3e"), _number(x.rel_mse_object, ".3e"),
                         _number(x.rmse, ".3e"), _number(x.flip, ".4f"), _number(x.flip_object, ".4f"),
                         f"{s.seconds:.3f}"])
    widths = [max(len(row[i]) for row in [headers, *rows]) for i in range(len(headers))]
    left = 2  # the name columns are left-aligned, the numbers right-aligned

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i < left else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([line(headers), line(["-" * w for w in widths]), *map(line, rows)])
