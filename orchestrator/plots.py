"""The run's figures: floor responses, tracking and adaptation, each only where the run logged its signals.

Each figure pairs a whole-run view with a zoom on the peak, and draws differences in their own panel: at the
scale of a 90 s record, two curves that agree to a percent are one line. A long run's whole-run panels draw
its envelope (PlotView): the figures' memory does not grow with the run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import chunked
from .signal_labels import SignalLabels, display_scale, pretty_unit

ZOOM_SECONDS = 1.0
DPI = 110
PLOT_POINTS = 1 << 14  # a whole-run curve has at most this many points: every sample, or the envelope
AGG_CHUNK = 1000  # Agg renders a path in pieces of this many vertices: an envelope's tall strokes then cost
# a few MB instead of tens (a long run's envelope spans the whole band at every stretch)


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def zoom_window(t: np.ndarray, peak: int, width: float = ZOOM_SECONDS) -> tuple[float, float]:
    """[start, end] of ``width`` seconds centred on t[peak], inside the run."""
    if len(t) < 2:
        return (0.0, 1.0)
    width = min(width, t[-1] - t[0])
    start = min(max(t[peak] - width / 2, t[0]), t[-1] - width)
    return start, start + width


def envelope(segment: chunked.Segment, n: int, points: int = PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(indices, values) of the samples a whole-run curve draws: all of them, or, for more than ``points``,
    the least and the greatest of each of points/2 equal stretches, in time order (what a pixel column shows,
    the peaks included), read in chunks."""
    if n <= points:
        return np.arange(n), segment(0, n)
    stride = -(-n // (points // 2))
    indices, values = [], []
    for lo, hi in chunked.spans(n, stride * max(1, chunked.CHUNK_ROWS // stride)):
        chunk = segment(lo, hi)
        picked = _extremes(chunk, stride)
        indices.append(lo + picked)
        values.append(chunk[picked])
    return np.concatenate(indices), np.concatenate(values)


def _extremes(values: np.ndarray, stride: int) -> np.ndarray:
    """Indices of the least and the greatest value of each stretch of ``stride`` values, in order."""
    whole = len(values) // stride * stride
    stretches = [values[:whole].reshape(-1, stride)] + ([values[whole:][None, :]] if whole < len(values) else [])
    out = []
    for first, block in zip((0, whole), stretches):
        starts = first + np.arange(len(block)) * block.shape[1]
        low, high = starts + np.argmin(block, axis=1), starts + np.argmax(block, axis=1)
        out.append(np.column_stack([np.minimum(low, high), np.maximum(low, high)]).ravel())
    return np.concatenate(out)


class PlotView:
    """What the figures draw of a run's signals (columns of the memory-mapped log): over the whole run, every
    sample or the envelope (``envelope``: a long run's full rate would cost memory and drawing time for detail
    no pixel shows), and every sample of a zoom window on a peak."""

    def __init__(self, time: np.ndarray, signals: dict[str, np.ndarray], points: int = PLOT_POINTS):
        self.time, self.signals, self.points = time, signals, points

    def curve(self, ref: str, minus: str | None = None, scale: float = 1.0, where: slice | None = None):
        """(time, scale * (ref - minus)): over the whole run (where None) or at every point of ``where``."""
        def values(lo, hi):
            y = chunked.column(self.signals[ref])(lo, hi)
            return scale * (y - chunked.column(self.signals[minus])(lo, hi) if minus else y)
        if where is not None:
            return self.time[where], values(where.start, where.stop)
        picked, y = envelope(values, len(self.time), self.points)
        return self.time[picked], y

    def peak(self, ref: str) -> float:
        return chunked.peak(chunked.column(self.signals[ref]), len(self.signals[ref]))

    def zoom(self, ref: str, width: float = ZOOM_SECONDS) -> tuple[tuple[float, float], slice]:
        """The zoom window on the peak of |ref| (zoom_window) and the points inside it."""
        window = zoom_window(self.time, chunked.argmax_abs(self.signals[ref]), width)
        return window, slice(int(np.searchsorted(self.time, window[0])),
                             int(np.searchsorted(self.time, window[1], side="right")))


def _pair_axes(fig, rows: int):
    """rows x (whole run | zoom) grid; each row a signal panel over a difference panel."""
    outer = fig.add_gridspec(rows, 1, hspace=0.32)
    grids = [outer[r].subgridspec(2, 2, width_ratios=[3, 1], height_ratios=[2, 1], hspace=0.08, wspace=0.15)
             for r in range(rows)]
    return [[[fig.add_subplot(g[k, c]) for c in (0, 1)] for k in (0, 1)] for g in grids]


def _draw_pair(axes, view: PlotView, zoom_on, desired, responses, scale, unit, error_label):
    """One signal panel (desired and responses) and its difference panel, whole run and zoomed on the peak of
    ``zoom_on``. desired: (label, signal); responses: {label: signal}; drawn times ``scale``."""
    (full, zoom), (full_error, zoom_error) = axes
    window, inside = view.zoom(zoom_on)
    for ax, where in ((full, None), (zoom, inside)):
        ax.plot(*view.curve(desired[1], scale=scale, where=where), "k-", lw=1.2, label=desired[0])
        for i, (label, y) in enumerate(responses.items()):
            ax.plot(*view.curve(y, scale=scale, where=where), f"C{i + 1}--", lw=0.9, label=label)
    for ax, where in ((full_error, None), (zoom_error, inside)):
        for i, y in enumerate(responses.values()):
            ax.plot(*view.curve(y, minus=desired[1], scale=scale, where=where), f"C{i + 1}-", lw=0.7)
        ax.axhline(0.0, color="0.6", lw=0.5)
    full.axvspan(*window, facecolor="0.88", edgecolor="0.5", lw=0.6, zorder=0)
    full.set_ylabel(unit)
    full_error.set_ylabel(error_label, fontsize=8)
    zoom.set_title("zoom on the peak", fontsize=8)
    for ax in (full, zoom):
        ax.tick_params(labelbottom=False)
    for ax in (zoom, zoom_error):
        ax.locator_params(axis="x", nbins=4)  # the zoom's times of a long run are long numbers
    full_error.set_xlabel("time (s)", fontsize=8, labelpad=1)
    zoom_error.set_xlabel("time (s)", fontsize=8, labelpad=1)
    full.legend(loc="upper left", fontsize=7, ncol=len(responses) + 1)


def floors(view: PlotView, evaluation, labels: SignalLabels):
    """RTHS (numerical substructure) against the reference structure, floor by floor, with the difference."""
    designated, reference = evaluation["designated"], evaluation["reference"]
    plt = _pyplot()
    fig = plt.figure(figsize=(10, 2.6 * len(designated) + 0.6))
    axes = _pair_axes(fig, len(designated))
    for row, (d, r) in zip(axes, list(zip(designated, reference))[::-1]):  # the top floor on top
        unit, k = display_scale(labels.unit(d), view.peak(r))
        _draw_pair(row, view, r, ("reference", r), {"RTHS": d}, k, f"{labels.symbol(d)} ({pretty_unit(unit)})",
                   f"RTHS − ref. ({pretty_unit(unit)})")
        row[0][0].set_title(f"{labels.symbol(d)}: {d} (RTHS) against {r} (reference)", fontsize=9, loc="left")
    fig.suptitle("Floor displacements: hybrid test (RTHS) against the reference structure")
    fig.subplots_adjust(left=0.08, right=0.98, top=1 - 0.6 / fig.get_figheight(), bottom=0.35 / fig.get_figheight())
    return fig


def tracking(view: PlotView, groups, labels: SignalLabels):
    """Each group: the desired signal and its responses, and response − desired over time."""
    plt = _pyplot()
    fig = plt.figure(figsize=(10, 3.2 * len(groups) + 0.6))
    for row, (title, desired_label, desired, responses) in zip(_pair_axes(fig, len(groups)), groups):
        first = next(iter(responses.values()))
        unit, k = display_scale(labels.unit(first) or labels.unit(desired), view.peak(desired))
        _draw_pair(row, view, desired, (desired_label, desired), responses, k, pretty_unit(unit),
                   f"error ({pretty_unit(unit)})")
        row[0][0].set_title(title, fontsize=9, loc="left")
    fig.suptitle("Tracking: response against the desired signal, and the error (response − desired)")
    fig.subplots_adjust(left=0.08, right=0.98, top=1 - 0.6 / fig.get_figheight(), bottom=0.35 / fig.get_figheight())
    return fig


def adaptation(view: PlotView, adaptive, truths, note, labels: SignalLabels):
    """Each estimate (and boundary layer) over time, with its true value where the scenario has one."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(adaptive), 1, sharex=True, figsize=(10, 2.0 * len(adaptive) + 0.9), squeeze=False)
    for ax, ref in zip(axes[:, 0], adaptive):
        ax.plot(*view.curve(ref), "C0-", lw=1.0, label=f"estimate {labels.symbol(ref)}")
        if truths.get(ref) in view.signals:
            ax.plot(*view.curve(truths[ref]), "k--", lw=0.9, label=f"true {labels.symbol(truths[ref])}")
            ax.legend(loc="upper right", fontsize=7)
        ax.set_ylabel(labels.axis(ref))
        ax.set_title((labels.description(ref) or ref).capitalize() + f" ({ref})", fontsize=9, loc="left")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle("Adaptation: estimates and boundary layer")
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, ha="left", va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.04 if note else 0, 1, 1))
    return fig


SIGNALS_SHOWN = 8  # a run without a figure of its own (a plain FMU's): its first logged signals, one panel each


def logged_signals(view: PlotView, refs: list[str], labels: SignalLabels, more: int):
    """The first logged signals over time: the figure of a run whose signals fit none of the others."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(refs), 1, sharex=True, figsize=(10, 1.7 * len(refs) + 0.9), squeeze=False)
    for ax, ref in zip(axes[:, 0], refs):
        ax.plot(*view.curve(ref), "C0-", lw=1.0)
        ax.set_ylabel(labels.axis(ref))
        described = labels.description(ref)
        ax.set_title(f"{described.capitalize()} ({ref})" if described else ref, fontsize=9, loc="left")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle("Logged signals" + (f" (the first {len(refs)}; {more} more in the time histories)" if more else ""))
    fig.tight_layout()
    return fig


def adaptive_signals(names) -> list[str]:
    """Parameter estimates (``*_hat``, ``*_hat1``...; the kinematic state estimates x̂, v̂, â belong to the
    tracking) and a sliding-mode controller's boundary layer Φ, in logged order."""
    import re
    estimates = [n for n in names if re.search(r"\.(?!(x|v|a)_hat$)\w+_hat\d*$", n)]
    return estimates + [n for n in names if n.endswith(".Phi")]


def figures_for(result, scenario) -> dict:
    """file name -> figure, for the figures this run's signals allow."""
    from .benchmark import figures
    s, ev = result.signals, scenario.evaluation
    if not len(result.time):
        return {}
    view, labels, out = PlotView(result.time, s), SignalLabels(scenario), {}
    if ev.get("designated") and ev.get("reference") and all(k in s for k in ev["designated"] + ev["reference"]):
        out["floors.png"] = floors(view, ev, labels)
    groups = figures.tracking_groups(ev) + [(label.capitalize(), labels.symbol(desired), desired, {labels.symbol(y): y})
                                            for label, (y, desired) in (ev.get("tracking") or {}).items()]
    groups = [(title, dl, d, {k: y for k, y in r.items() if y in s}) for title, dl, d, r in groups if d in s]
    groups = [g for g in groups if g[3]]
    if groups:
        out["tracking.png"] = tracking(view, groups, labels)
    adaptive = adaptive_signals(s)
    if adaptive:
        note = figures.figure_note(scenario.data, lambda ref: pretty_unit(labels.unit(ref)))
        out["adaptation.png"] = adaptation(view, adaptive, figures.true_values(scenario.data), note, labels)
    if not out and s:
        refs = list(s)[:SIGNALS_SHOWN]
        out["signals.png"] = logged_signals(view, refs, labels, len(s) - len(refs))
    return out


def plot_run(folder: Path, result, scenario) -> list[str]:
    """Saves the run's figures in its folder; returns their file names."""
    plt = _pyplot()
    made = []
    for name, fig in figures_for(result, scenario).items():
        with plt.rc_context({"agg.path.chunksize": AGG_CHUNK}):
            fig.savefig(folder / name, dpi=DPI)
        plt.close(fig)
        made.append(name)
    return made
