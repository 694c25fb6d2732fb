"""matplotlib figures of `fsgl compare`: the Figure-1 grid and the convergence plot.

Figures are ``matplotlib.figure.Figure`` objects on an Agg canvas, without pyplot: no
global state, no display needed. fsgl.compare.report saves them.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

from fsgl.compare.results import ComparisonResult, ConvergenceResult, MapComparison
from fsgl.image_io import tonemap
from fsgl.metrics import relative_squared_error

CELL_INCHES = 2.1       # width of one image in the figure
DPI = 150
ERROR_DECADES = 7       # the widest log colour scale of relative errors, in decades
ERROR_PERCENTILE = 99.5  # top of that scale: a few fireflies must not wash out the rest
FONT_SIZE = 8


def _figure(width: float, height: float) -> Figure:
    """A Figure on its own Agg canvas (no pyplot, no display), laid out by matplotlib."""
    figure = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _bare(ax: Axes) -> None:
    """An image cell: a frame, no ticks."""
    ax.set_xticks([])
    ax.set_yticks([])


def _error_images(m: MapComparison, error: str) -> tuple[list[np.ndarray], Normalize, str, str]:
    """Per-sampler error images of a map and the one colour scale they share."""
    if error == "flip":
        return ([s.flip_map for s in m.samplers.values()], Normalize(0.0, 1.0), "magma", "FLIP")
    images = [relative_squared_error(s.image, m.reference) for s in m.samplers.values()]
    # One scale for the row: from a decade below the best sampler's median pixel (so every
    # sampler's typical error shows) to the worst one's top percentile (a few fireflies
    # must not wash out the rest), at most ERROR_DECADES wide.
    top = max(max(float(np.percentile(e, ERROR_PERCENTILE)) for e in images), 1e-12)
    bottom = min(float(np.median(e)) for e in images) / 10.0
    bottom = min(max(bottom, top * 10.0 ** -ERROR_DECADES), top / 10.0)
    # Clip below: LogNorm would leave zero-error pixels blank instead of darkest.
    return ([np.maximum(e, bottom) for e in images], LogNorm(bottom, top, clip=True), "viridis",
            "relative squared error")


def comparison_figure(result: ComparisonResult, exposure: float = 0.0, error: str = "relative") -> Figure:
    """Per map two rows: tonemapped reference and sampler renders; under them the
    environment map and each sampler's false-colour error, one colour bar per map."""
    if error not in ("relative", "flip"):
        raise ValueError(f"error must be 'relative' or 'flip', got {error!r}")
    settings = result.settings
    columns = 1 + len(settings.samplers)
    aspect = settings.height / settings.width
    # Heights: two image rows per map, plus room for a two-line and a one-line title.
    height = len(result.maps) * (2 * CELL_INCHES * aspect + 0.55) + 0.35
    figure = _figure(CELL_INCHES * columns + 0.9, height)
    # The narrow last column holds the colour bars, so both rows of a map line up.
    grid = figure.add_gridspec(2 * len(result.maps), columns + 1, width_ratios=[1.0] * columns + [0.06])
    grid_name = f"{settings.grid[0]}×{settings.grid[1]}"
    # Two lines: the figure may be only two images wide.
    figure.suptitle(f"M = {result.spp} samples per pixel, grid {grid_name}, seed {settings.seed}\n"
                    f"{settings.width}×{settings.height} pixels, reference M = {settings.reference_spp}, "
                    f"exposure {exposure:+g} stops", fontsize=FONT_SIZE + 1)
    for row, m in enumerate(result.maps):
        render_row, error_row = 2 * row, 2 * row + 1
        ax = figure.add_subplot(grid[render_row, 0])
        ax.imshow(tonemap(m.reference, exposure), interpolation="nearest")
        ax.set_title(f"reference\nM = {settings.reference_spp}", fontsize=FONT_SIZE)
        ax.set_ylabel(m.name, fontsize=FONT_SIZE + 1, fontweight="bold")
        _bare(ax)
        ax = figure.add_subplot(grid[error_row, 0])
        ax.imshow(tonemap(m.environment_preview, exposure), interpolation="bilinear")
        ax.set_title("environment map", fontsize=FONT_SIZE)
        _bare(ax)

        errors, norm, cmap, label = _error_images(m, error)
        for col, (s, err) in enumerate(zip(m.samplers.values(), errors), start=1):
            x = s.metrics
            ax = figure.add_subplot(grid[render_row, col])
            ax.imshow(tonemap(s.image, exposure), interpolation="nearest")
            ax.set_title(f"{s.measurement.sampler}\nrelMSE {x.rel_mse:.3g} · FLIP {x.flip:.3f}",
                         fontsize=FONT_SIZE)
            _bare(ax)
            ax = figure.add_subplot(grid[error_row, col])
            image = ax.imshow(err, cmap=cmap, norm=norm, interpolation="nearest")
            ax.set_title(f"render {s.seconds:.2f} s", fontsize=FONT_SIZE - 1)
            _bare(ax)
        colorbar = figure.colorbar(image, cax=figure.add_subplot(grid[error_row, columns]))
        colorbar.set_label(label, fontsize=FONT_SIZE - 1)
        colorbar.ax.tick_params(labelsize=FONT_SIZE - 1)
    return figure


def convergence_figure(result: ConvergenceResult) -> Figure:
    """One log–log panel per map: relative MSE against M, a line per sampler, and a dashed
    slope −1 guide (the rate of an unbiased Monte Carlo estimator) through the lines' start."""
    figure = _figure(4.2 * len(result.maps), 3.6)
    axes = figure.subplots(1, len(result.maps), squeeze=False)[0]
    m_values = np.asarray(result.spp_values, np.float64)
    for ax, m in zip(axes, result.maps):
        starts = []
        for name, curve in m.curves.items():  # registry order: the same colour in every panel
            errors = np.array([point.metrics.rel_mse for point in curve])
            ax.loglog(m_values, errors, marker="o", markersize=3, label=name)
            starts.append(errors[0])
        positive = [e for e in starts if e > 0]
        if positive:
            start = float(np.exp(np.mean(np.log(positive))))  # geometric mean: between the lines
            ax.loglog(m_values, start * m_values[0] / m_values, "k--", linewidth=0.8, label="slope −1")
        ax.set_title(m.name, fontsize=FONT_SIZE + 1)
        ax.set_xlabel("M (samples per pixel)", fontsize=FONT_SIZE)
        ax.set_ylabel("relative MSE", fontsize=FONT_SIZE)
        ax.set_xticks(m_values, [str(int(v)) for v in m_values])
        ax.xaxis.set_minor_locator(NullLocator())  # only the M that were rendered
        ax.tick_params(which="both", labelsize=FONT_SIZE)
        ax.grid(True, which="major", linewidth=0.3)
    # Outside the panels, so that no line hides behind it; one legend for all panels.
    handles, labels = axes[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 4), fontsize=FONT_SIZE)
    settings = result.settings
    figure.suptitle(f"{settings.width}×{settings.height} pixels, grid {settings.grid[0]}×{settings.grid[1]}, "
                    f"reference M = {settings.reference_spp}", fontsize=FONT_SIZE + 1)
    return figure
