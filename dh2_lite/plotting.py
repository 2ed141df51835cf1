"""Learning curves: success rate against wall-clock time or environment steps, one run or several seeds.

In a notebook the functions draw on pyplot's figures, which show inline. A
file written by the library (a run's ``curve.png``, ``table1.png``) is drawn
on an ``offscreen_figure`` instead: a figure of its own, outside pyplot, so
no backend is chosen for the process and no figure appears in a notebook.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

X_LABELS = {
    "wall_seconds": "wall-clock minutes",
    "env_steps": "environment steps",
    "updates": "gradient updates",
    "episodes": "episodes",
}


def label_x(ax, x: str) -> None:
    """The x axis's label; counts of steps or updates in thousands (``120k``), so ticks do not run
    into each other on a narrow panel."""
    from matplotlib.ticker import FuncFormatter

    ax.set_xlabel(X_LABELS.get(x, x))
    if x in ("env_steps", "updates"):
        ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value / 1000:g}k" if value else "0"))


def offscreen_figure(columns: int = 1, figsize: tuple[float, float] = (6, 3.5)):
    """A matplotlib ``Figure`` outside pyplot and its ``columns`` axes (an array of shape (columns,))."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=figsize)
    return figure, np.atleast_1d(figure.subplots(1, columns, squeeze=False)[0])


def figure_png(figure, dpi: int = 100) -> bytes:
    """The PNG bytes of ``figure`` (for an atomic write: ``atomic_files.atomic_write_bytes``)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def plot_learning_curves(
    histories: dict[str, Sequence[dict]],
    x: str = "wall_seconds",
    y: str = "success_rate",
    ax=None,
    title: str | None = None,
):
    """Plot one line per run.

    Args:
        histories: label → the run's evaluation rows (``TrainResult.history``
            or the lines of ``metrics.jsonl``).
        x: ``"wall_seconds"``, ``"env_steps"`` or ``"updates"``.
        y: any logged column, usually ``"success_rate"``.

    Returns:
        The matplotlib Figure.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    for label, rows in histories.items():
        xs = [row[x] / (60.0 if x == "wall_seconds" else 1.0) for row in rows]
        ax.plot(xs, [row[y] for row in rows], marker="o", markersize=3, label=label)
    label_x(ax, x)
    ax.set_ylabel(y.replace("_", " "))
    if y == "success_rate":
        ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title)
    ax.figure.tight_layout()
    return ax.figure


def mean_and_band(
    runs: Sequence[Sequence[dict]], x: str, y: str = "success_rate", points: int = 100, band: str = "minmax"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The mean curve of several runs (one per seed) and the band of their spread.

    Each run's ``y`` is interpolated linearly onto one grid of ``points`` values of ``x``,
    from the latest first point to the latest last point of the runs; a run that ended
    before the grid does (it reached its target and stopped) keeps its last value.

    Args:
        runs: the runs' evaluation rows, e.g. ``[result.history for result in results]``.
        x, y: the columns to read (``x`` increasing within a run).
        band: ``"minmax"`` (lowest to highest seed at each x: honest with 3 seeds) or
            ``"std"`` (mean ± one standard deviation over seeds).

    Returns:
        ``(grid, mean, low, high)``, each of shape (points,).
    """
    if not runs or any(len(rows) == 0 for rows in runs):
        raise ValueError("mean_and_band needs one or more runs, each with at least one row")
    if band not in ("minmax", "std"):
        raise ValueError(f"band must be 'minmax' or 'std', got {band!r}")
    xs = [np.asarray([row[x] for row in rows], dtype=float) for rows in runs]
    ys = [np.asarray([row[y] for row in rows], dtype=float) for rows in runs]
    grid = np.linspace(max(v[0] for v in xs), max(v[-1] for v in xs), points)
    values = np.stack([np.interp(grid, run_x, run_y) for run_x, run_y in zip(xs, ys)])  # (seeds, points)
    mean = values.mean(axis=0)
    if band == "minmax":
        low, high = values.min(axis=0), values.max(axis=0)
    else:
        spread = values.std(axis=0)
        low, high = mean - spread, mean + spread
    return grid, mean, low, high


def plot_mean_with_band(
    runs_by_label: dict[str, Sequence[Sequence[dict]]],
    x: str = "wall_seconds",
    y: str = "success_rate",
    ax=None,
    title: str | None = None,
    band: str = "minmax",
    colours: dict[str, str] | None = None,
):
    """One mean line per label, over its seeds, with the seeds' spread shaded (``mean_and_band``).

    Args:
        runs_by_label: label → one list of evaluation rows per seed.
        x, y, band: as for ``mean_and_band``; ``wall_seconds`` is drawn in minutes.
        colours: label → matplotlib colour, so that a label keeps its colour across panels
            (labels not in it take the next of the cycle).

    Returns:
        The matplotlib Figure.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    scale = 60.0 if x == "wall_seconds" else 1.0
    what = "lowest to highest seed" if band == "minmax" else "± one std"
    for label, runs in runs_by_label.items():
        grid, mean, low, high = mean_and_band(runs, x, y, band=band)
        colour = (colours or {}).get(label)
        seeds = f"mean of {len(runs)} seeds" if len(runs) > 1 else "one seed"
        (line,) = ax.plot(grid / scale, mean, label=f"{label} ({seeds})", color=colour)
        ax.fill_between(grid / scale, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
    label_x(ax, x)
    ax.set_ylabel(y.replace("_", " ") + f"\n(band: {what})")
    if y == "success_rate":
        ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    if runs_by_label:  # a panel with no runs yet has nothing to label
        ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    ax.figure.tight_layout()
    return ax.figure


ALGORITHM_COLOURS = {"ddpg_her": "C1", "dh2": "C0", "dh2_bc": "C2", "ddpg": "C3"}
"""One colour per algorithm in every final-success plot, so the paper's line matches its runs."""


def draw_paper_lines(ax, paper: dict[str, float]) -> None:
    """The paper's numbers (algorithm → its Table 1 success rate) as dashed lines in each
    algorithm's colour, named in the legend, so the paper's line matches its runs."""
    for algo, value in paper.items():
        colour = ALGORITHM_COLOURS.get(algo, "C2")
        ax.axhline(value, color=colour, ls="--", lw=1, label=f"paper {algo}: {value:.2f}")
    if paper:
        ax.legend(fontsize=7)


def plot_final_success(
    cells: Sequence, paper: dict[str, float] | None = None, ax=None, title: str | None = None
):
    """One column per cell: every seed's final success a dot, the mean a bar, ± one std a line.

    With three seeds a box plot or a confidence interval says little; every
    seed drawn shows the spread as it is. The paper's values (its Table 1, one
    per algorithm) are dashed lines in the algorithm's colour.

    Args:
        cells: ``dh2_lite.lessons.results.SeedRuns``, in the order to draw them (e.g. one
            task's ``ddpg_her`` and ``dh2`` under one budget).
        paper: algorithm → the paper's success rate, or None.

    Returns:
        The matplotlib Figure.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(1.6 + 1.3 * max(1, len(cells)), 3.5))
    for column, cell in enumerate(cells):
        colour = ALGORITHM_COLOURS.get(cell.algo, "C2")
        ax.bar(
            column,
            cell.mean,
            width=0.6,
            color=colour,
            alpha=0.25,
            hatch="//" if cell.preset == "paper" else None,
        )
        ax.errorbar(column, cell.mean, yerr=cell.std, color=colour, capsize=5, lw=1.5)
        offsets = np.linspace(-0.15, 0.15, len(cell.success_rates)) if len(cell.success_rates) > 1 else [0.0]
        ax.scatter(column + np.asarray(offsets), cell.success_rates, color=colour, s=20, zorder=3)
    draw_paper_lines(ax, paper or {})
    ax.set_xticks(
        range(len(cells)),
        [f"{cell.algo}\n{cell.preset}, {cell.budget_seconds:.0f} s" for cell in cells],
        fontsize=8,
    )
    if not cells:
        ax.text(0.5, 0.5, "no measured runs", transform=ax.transAxes, ha="center", va="center")
    ax.set_xlim(-0.6, max(1, len(cells)) - 0.4)
    ax.set_ylim(-0.02, 1.05)
    ax.set_ylabel("success on fresh episodes\n(dots: seeds; bar: mean ± std)")
    ax.grid(alpha=0.3, axis="y")
    if title:
        ax.set_title(title)
    ax.figure.tight_layout()
    return ax.figure
