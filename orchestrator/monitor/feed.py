"""What the monitor shows: decimated windows of the logged signals, of a run going on or a stored one.

A feed is read-only: the live feed reads the log ring the stepping process fills (``log_ring.py``) and the
shared count of points it has done, so nothing the monitor does can slow the loop down or stop it (except
Stop).
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path

import numpy as np

from ..yamlio import not_a_run_folder

WINDOW_S = 10.0      # the strip charts show the last WINDOW_S seconds
POINTS = 400         # per signal and frame: min/max pairs of POINTS/2 buckets (peaks stay visible)


def groups_for(signals: list[str], requested: dict | None) -> dict[str, list[str]]:
    """The strip charts: the scenario's log.monitor groups (label: [signal or 'a - b']) whose signals are
    logged; without them, one chart per FMU (and one for the excitations)."""
    def available(ref: str) -> bool:
        return all(part.strip() in signals for part in ref.split(" - "))
    if requested:
        chosen = {label: [r for r in refs if available(r)] for label, refs in requested.items()}
        return {label: refs for label, refs in chosen.items() if refs}
    by_fmu: dict[str, list[str]] = {}
    for ref in signals:
        by_fmu.setdefault(ref.partition(".")[0] if "." in ref else "excitations", []).append(ref)
    return by_fmu


def envelope(block: np.ndarray, start: int, points: int = POINTS) -> tuple[np.ndarray, np.ndarray]:
    """A min/max envelope of the rows ``start ...`` of ``block`` (signals x rows): points/2 buckets, each giving
    its minimum and maximum in the order they occur, so that a spike is never stepped over. Returns the row
    of each point (shared by the signals: a bucket's first row and its middle) and the values."""
    n = block.shape[1]
    stride = max(1, math.ceil(2 * n / points))
    if stride == 1:
        return np.arange(start, start + n), block
    buckets = n // stride
    blocks = block[:, :buckets * stride].reshape(len(block), buckets, stride)
    lo, hi = blocks.argmin(axis=2), blocks.argmax(axis=2)
    low, high = np.take_along_axis(blocks, lo[..., None], 2)[..., 0], np.take_along_axis(blocks, hi[..., None], 2)[..., 0]
    values = np.stack([np.where(lo <= hi, low, high), np.where(lo <= hi, high, low)], axis=2).reshape(len(block), -1)
    rows = (start + np.arange(buckets)[:, None] * stride + np.array([0, stride // 2])).ravel()
    if buckets * stride < n:  # the newest row, before its bucket is whole
        rows, values = np.append(rows, start + n - 1), np.hstack([values, block[:, -1:]])
    return rows, values


def _b64(x: np.ndarray, dtype) -> str:
    """Typed-array payload for BokehJS (a tenth of the cost of JSON numbers; NaN stays a gap)."""
    return base64.b64encode(np.ascontiguousarray(x, dtype=dtype).tobytes()).decode()


class Feed:
    """Common part: signals by name, rows of dt seconds; subclasses say how many rows exist and read them."""

    def __init__(self, signals: list[str], dt: float, n_rows: int, groups: dict[str, list[str]],
                 interlocks: list[dict]):
        self.signals, self.dt, self.n_rows = signals, dt, n_rows
        self.groups = groups
        self.interlocks = interlocks  # {signal, minus, limit, action}
        self.state, self.reason = "running", ""
        self.stop = None  # set by a live run: asks the run to stop

    def rows_done(self) -> int:
        raise NotImplementedError

    def first_row(self, done: int) -> int:
        """The oldest row still readable when ``done`` rows are logged."""
        return 0

    def column(self, ref: str, start: int, stop: int) -> np.ndarray:
        raise NotImplementedError

    def signal(self, ref: str, start: int, stop: int) -> np.ndarray:
        parts = [p.strip() for p in ref.split(" - ")]
        out = np.array(self.column(parts[0], start, stop), dtype=float)
        for p in parts[1:]:
            out -= self.column(p, start, stop)
        return out

    def frame(self, t_end: float | None = None, window: float = WINDOW_S) -> dict:
        """Everything the page shows at time t_end (None: the newest row)."""
        done = self.rows_done()
        end = done if t_end is None else min(done, int(round(t_end / self.dt)) + 1)
        begin = max(self.first_row(done), end - max(1, int(round(window / self.dt))))
        end = max(begin, end)
        charts = {}
        for k, refs in enumerate(self.groups.values()):
            block = np.vstack([self.signal(ref, begin, end) for ref in refs])
            rows, values = envelope(block, begin)
            charts[f"chart{k}"] = {"t": _b64(rows * self.dt, "<f8"),
                                   **{f"y{j}": _b64(values[j], "<f4") for j in range(len(refs))}}
        return {"t": max(end - 1, 0) * self.dt, "dt": self.dt, "rows": end, "n_rows": self.n_rows, "state": self.state,
                "reason": self.reason, "charts": charts, "interlocks": self._interlock_values(end),
                "realtime": self.realtime()}

    def _interlock_values(self, end: int) -> list[dict]:
        out = []
        for il in self.interlocks:
            refs = [il["signal"]] + ([il["minus"]] if il.get("minus") else [])
            name = " - ".join(refs)
            value = None
            if end > 0 and all(r in self.signals for r in refs):
                value = float(abs(self.signal(name, end - 1, end)[0]))
            out.append({"signal": name, "limit": il["limit"], "action": il["action"],
                        "value": value if value is None or math.isfinite(value) else None})
        return out

    def realtime(self) -> dict | None:
        return None


class LiveFeed(Feed):
    """A run going on: the stepping process logs into memory shared with this one and keeps the number of
    communication points done in ``progress[0]``; until the runner attaches them, the run has not started."""

    def __init__(self, system, groups: dict):
        super().__init__(list(system.log), system.tau * system.log_every,
                         (system.n_points - 1) // system.log_every + 1, groups,
                         [{"signal": il.signal, "minus": il.minus, "limit": il.limit, "action": il.action}
                          for il in system.interlocks])
        self.system = system
        self.columns = {ref: j for j, ref in enumerate(system.log)}  # the log ring's columns (wiring.log_table)
        self.progress = self.log = self.control = None

    def attach(self, ring: np.ndarray, progress: np.ndarray, stop) -> None:
        """ring: the log ring (rows x logged FMU signals; row r in slot r % len(ring))."""
        self.log, self.progress, self.stop = ring, progress, stop

    def rows_done(self) -> int:
        if self.progress is None:
            return 0
        every = self.system.log_every
        return min(self.n_rows, (int(self.progress[0]) + every - 1) // every)

    def first_row(self, done: int) -> int:
        # the loop may be writing row `done` into the slot of row done - R
        return 0 if self.log is None else max(0, done - len(self.log) + 1)

    def realtime(self) -> dict | None:
        """What the pacing keeps current in the control block: the consecutive misses and the last lateness."""
        from .. import realtime as rt
        if self.control is None or not self.control[rt.PACED]:
            return None
        return {"consecutive_misses": int(self.control[rt.CONSECUTIVE]),
                "last_lateness_us": self.control[rt.LAST_LATE_NS] / 1e3}

    def column(self, ref: str, start: int, stop: int) -> np.ndarray:
        if self.log is None:
            return np.zeros(stop - start)
        return self.log[np.arange(start, stop) % len(self.log), self.columns[ref]]


class ReplayFeed(Feed):
    """A stored run folder (complete or interrupted): its time histories and run.json."""

    def __init__(self, folder: Path):
        folder = Path(folder)
        problem = not_a_run_folder(folder, "rths monitor replays the folder a run wrote (run.json, its time histories)")
        if problem:
            raise ValueError(problem)
        try:
            run = json.loads((folder / "run.json").read_text())
        except (OSError, ValueError) as e:
            raise ValueError(f"{folder}: not a run folder (no readable run.json: {e})") from None
        name = run.get("timeseries")
        if not name or not (folder / name).is_file():
            raise ValueError(f"{folder}: the run has no time histories to replay (run.json status "
                             f"'{run.get('status')}'; `rths recover` rebuilds them from an interrupted run's log)")
        self.data = _read_timeseries(folder / name)
        time = self.data.pop("time")
        dt = float(time[1] - time[0]) if len(time) > 1 else float(run.get("tau", 1.0))
        scenario = run.get("scenario") or {}
        interlocks = [{"signal": il.get("signal"), "minus": il.get("minus"), "limit": il.get("limit"),
                       "action": il.get("action", "abort")} for il in scenario.get("interlocks") or []
                      if isinstance(il, dict)]
        signals = list(self.data)
        super().__init__(signals, dt, len(time), groups_for(signals, (scenario.get("log") or {}).get("monitor")),
                         interlocks)
        self.state, self.reason, self.run = run.get("status", "unknown"), run.get("reason", ""), run

    def rows_done(self) -> int:
        return self.n_rows

    def column(self, ref: str, start: int, stop: int) -> np.ndarray:
        return self.data[ref][start:stop]

    def realtime(self) -> dict | None:
        rt = (self.run.get("timings") or {}).get("realtime")
        return _realtime_summary(rt) if rt else None


def _realtime_summary(rt: dict) -> dict:
    late = rt.get("lateness_us") or {}
    return {"missed": rt.get("missed"), "steps": rt.get("steps"), "lateness_p50_us": late.get("p50"),
            "lateness_p99_us": late.get("p99"), "lateness_max_us": late.get("max")}


def _read_timeseries(path: Path) -> dict[str, np.ndarray]:
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        return {name: table.column(name).to_numpy() for name in table.column_names}
    with open(path) as f:
        names = f.readline().strip().split(",")
    values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: values[:, j] for j, name in enumerate(names)}
