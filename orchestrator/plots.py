"""The run's figures: floor responses, tracking and adaptation, each only where the run logged its signals.

Each figure pairs a whole-run view with a zoom on the peak, and draws differences in their own panel: at the
scale of a 90 s record, two curves that agree to a percent are one line. A long run is drawn from a decimated
view (PlotView): the figures' memory does not grow with the run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import chunked
from .signal_labels import SignalLabels, display_scale, pretty_unit

ZOOM_SECONDS = 1.0
DPI = 110
PLOT_POINTS = 1 << 15  # a whole-run panel draws at most about this many points of a curve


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


class PlotView:
    """What the figures draw of a run's signals (columns of the memory-mapped log): every stride-th point over
    the whole run, at most about PLOT_POINTS (a long run's full rate would cost memory and drawing time for
    detail no pixel shows), and every point of a zoom window on a peak."""

    def __init__(self, time: np.ndarray, signals: dict[str, np.ndarray], points: int = PLOT_POINTS):
        self.time, self.signals = time, signals
        self.stride = max(1, -(-len(time) // points))

    def whole_time(self) -> np.ndarray:
        return self.time[::self.stride]

    def whole(self, ref: str) -> np.ndarray:
        return np.asarray(self.signals[ref][::self.stride], dtype=np.float64)

    def part(self, ref: str, where: slice) -> np.ndarray:
        return np.asarray(self.signals[ref][where], dtype=np.float64)

    def peak(self, ref: str) -> float:
        return chunked.peak(chunked.column(self.signals[ref]), len(self.signals[ref]))

    def zoom(self, ref: str, width: float = ZOOM_SECONDS) -> tuple[tuple[float, float], slice]:
        """The zoom window on the peak of |ref| (zoom_window) and the points inside it."""
        window = zoom_window(self.time, chunked.argmax_abs(self.signals[ref]), width)
        return window, slice(int(np.searchsorted(self.time, window[0])),
                             int(np.searchsorted(self.time, window[1], side="right")))

    def pair(self, where: slice, desired: tuple[str, str], responses: dict[str, str], scale: float):
        """(whole run, zoom) of a desired signal (label, signal) and its responses {label: signal}, each as
        (time, (label, scaled desired), {label: scaled response})."""
        def data(t, values):
            return t, (desired[0], scale * values(desired[1])), {k: scale * values(y) for k, y in responses.items()}
        return data(self.whole_time(), self.whole), data(self.time[where], lambda ref: self.part(ref, where))


def _pair_axes(fig, rows: int):
    """rows x (whole run | zoom) grid; each row a signal panel over a difference panel."""
    outer = fig.add_gridspec(rows, 1, hspace=0.32)
    grids = [outer[r].subgridspec(2, 2, width_ratios=[3, 1], height_ratios=[2, 1], hspace=0.08, wspace=0.15)
             for r in range(rows)]
    return [[[fig.add_subplot(g[k, c]) for c in (0, 1)] for k in (0, 1)] for g in grids]


def _draw_pair(axes, whole, zoomed, window, unit, error_label):
    """One signal panel (desired and responses) and its difference panel, whole run and zoomed (PlotView.pair)."""
    (full, zoom), (full_error, zoom_error) = axes
    for ax, (t, desired, responses) in ((full, whole), (zoom, zoomed)):
        ax.plot(t, desired[1], "k-", lw=1.2, label=desired[0])
        for i, (label, y) in enumerate(responses.items()):
            ax.plot(t, y, f"C{i + 1}--", lw=0.9, label=label)
    for ax, (t, desired, responses) in ((full_error, whole), (zoom_error, zoomed)):
        for i, (label, y) in enumerate(responses.items()):
            ax.plot(t, y - desired[1], f"C{i + 1}-", lw=0.7)
        ax.axhline(0.0, color="0.6", lw=0.5)
    full.axvspan(*window, facecolor="0.88", edgecolor="0.5", lw=0.6, zorder=0)
    full.set_ylabel(unit)
    full_error.set_ylabel(error_label, fontsize=8)
    zoom.set_title("zoom on the peak", fontsize=8)
    for ax in (full, zoom):
        ax.tick_params(labelbottom=False)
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
        window, where = view.zoom(r)
        _draw_pair(row, *view.pair(where, ("reference", r), {"RTHS": d}, k), window,
                   f"{labels.symbol(d)} ({pretty_unit(unit)})", f"RTHS − ref. ({pretty_unit(unit)})")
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
        window, where = view.zoom(desired)
        _draw_pair(row, *view.pair(where, (desired_label, desired), responses, k), window, pretty_unit(unit),
                   f"error ({pretty_unit(unit)})")
        row[0][0].set_title(title, fontsize=9, loc="left")
    fig.suptitle("Tracking: response against the desired signal, and the error (response − desired)")
    fig.subplots_adjust(left=0.08, right=0.98, top=1 - 0.6 / fig.get_figheight(), bottom=0.35 / fig.get_figheight())
    return fig


def adaptation(view: PlotView, adaptive, truths, note, labels: SignalLabels):
    """Each estimate (and boundary layer) over time, with its true value where the scenario has one."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(adaptive), 1, sharex=True, figsize=(10, 2.0 * len(adaptive) + 0.9), squeeze=False)
    t = view.whole_time()
    for ax, ref in zip(axes[:, 0], adaptive):
        ax.plot(t, view.whole(ref), "C0-", lw=1.0, label=f"estimate {labels.symbol(ref)}")
        if truths.get(ref) in view.signals:
            ax.plot(t, view.whole(truths[ref]), "k--", lw=0.9, label=f"true {labels.symbol(truths[ref])}")
            ax.legend(loc="upper right", fontsize=7)
        ax.set_ylabel(labels.axis(ref))
        ax.set_title((labels.description(ref) or ref).capitalize() + f" ({ref})", fontsize=9, loc="left")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle("Adaptation: estimates and boundary layer")
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, ha="left", va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.04 if note else 0, 1, 1))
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
    return out


def plot_run(folder: Path, result, scenario) -> list[str]:
    """Saves the run's figures in its folder; returns their file names."""
    plt = _pyplot()
    made = []
    for name, fig in figures_for(result, scenario).items():
        fig.savefig(folder / name, dpi=DPI)
        plt.close(fig)
        made.append(name)
    return made
