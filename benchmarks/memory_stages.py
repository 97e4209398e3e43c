"""`rths run` with the parent's anonymous memory sampled per stage (benchmarks/long_run.py runs this).

    python benchmarks/memory_stages.py STAGES_JSON rths-run-arguments...

The stages are the functions the run goes through after loading: the loop (the forked FMU process and the
log writer), the criteria, the time history, the validity verdict, the plots, the report. A thread reads
/proc/self/status every 5 ms; each stage's peak RssAnon (MB) and the RssAnon when it began go to STAGES_JSON.
"""

import json
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestrator import cli, results, runner  # noqa: E402

STAGES = [(runner, "load_scenario", "load"), (runner, "run_isolated", "loop"), (runner, "_criteria", "criteria"),
          (results, "write_timeseries", "timeseries"), (results, "verdict", "validity"),
          (results, "plot_run", "plots"), (results, "write_report", "report")]


def anon_MB() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("RssAnon:"):
            return int(line.split()[1]) // 1024
    return 0


class Sampler:
    def __init__(self):
        self.stage, self.peaks, self.starts = "start", {}, {}

    def enter(self, stage: str) -> None:
        self.stage = stage
        self.starts.setdefault(stage, anon_MB())

    def sample(self) -> None:
        value = anon_MB()
        self.peaks[self.stage] = max(self.peaks.get(self.stage, 0), value)

    def watch(self) -> None:
        while True:
            self.sample()
            time.sleep(0.005)

    def wrap(self, module, name: str, stage: str) -> None:
        inner = getattr(module, name)

        def staged(*args, **kwargs):
            previous = self.stage
            self.enter(stage)
            try:
                return inner(*args, **kwargs)
            finally:
                self.sample()
                self.stage = previous
        setattr(module, name, staged)


def main() -> None:
    out, arguments = Path(sys.argv[1]), sys.argv[2:]
    sampler = Sampler()
    for module, name, stage in STAGES:
        sampler.wrap(module, name, stage)
    threading.Thread(target=sampler.watch, daemon=True).start()
    try:
        code = cli.main(arguments)
    finally:
        sampler.sample()
        out.write_text(json.dumps({stage: {"start_MB": sampler.starts.get(stage), "peak_MB": peak}
                                   for stage, peak in sampler.peaks.items()}))
    sys.exit(code)


if __name__ == "__main__":
    main()
