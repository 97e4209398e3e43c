"""A live monitor in the browser: ``rths run --monitor`` watches a run as it goes, ``rths monitor RUN_DIR``
replays a stored one. The page is served from this process; the FMUs step in another (or in this one's main
thread), so the monitor only ever reads what the run has logged."""

from __future__ import annotations

import sys
from pathlib import Path

from .. import recover, stop
from .feed import LiveFeed, ReplayFeed, groups_for
from .server import MonitorServer

__all__ = ["LiveMonitor", "replay_server"]


class LiveMonitor:
    """Serves the page before the run starts; the runner attaches the log and the stop when the FMUs step."""

    def __init__(self, scenario, host: str = "127.0.0.1", port: int = 8765):
        system = scenario.system
        self.feed = LiveFeed(system, groups_for(list(system.log), scenario.output.get("monitor")))
        title = scenario.data.get("description") or (scenario.path.stem if scenario.path else "scenario")
        self.server = MonitorServer(self.feed, title, host, port)
        self.state = recover.state_block()  # the run's outcome and stop flag, shared with the FMU process

    def start(self) -> "LiveMonitor":
        self.server.start()
        print(f"monitor: {self.server.url()}  (the Stop button needs this token; view only: "
              f"{self.server.url(with_token=False)})", file=sys.stderr, flush=True)
        return self

    def attach(self, log) -> None:
        """The run's log ring (log_ring.py), filled as the run goes; Stop sets the run's stop flag."""
        control = self.state[recover.OUTCOME_SLOTS:]
        self.feed.control = control
        self.feed.attach(log, self.state[:recover.OUTCOME_SLOTS], lambda: stop.request_stop(control, stop.OPERATOR))

    def finish(self, status: str, reason: str) -> None:
        self.feed.state, self.feed.reason = status, reason
        self.server.close()


def replay_server(folder: Path, host: str = "127.0.0.1", port: int = 8765) -> MonitorServer:
    feed = ReplayFeed(folder)
    return MonitorServer(feed, f"replay of {Path(folder).name}", host, port, replay=True)
