"""Runs far beyond normal size (issue #12, S9): said before they start (the FMU steps, the FMU making them),
and the progress says the time left, at least once a minute when not on a terminal."""

import glob
import io
import signal
import subprocess
import sys

import pytest

from conftest import REPO
from orchestrator import progress
from orchestrator.runner import load_scenario

HUGE = "benchmark: {excitation: chirp_0.1_40}\nstop_time: 0.25\nfmus: {plant: {rate: 1000000}}\n"


def test_a_run_far_beyond_normal_is_announced_with_its_fmu_steps(tmp_path):
    (tmp_path / "huge.yaml").write_text(HUGE)
    system = load_scenario(tmp_path / "huge.yaml").system
    points = round(0.25 * 4096) + 1  # the oracle: every FMU steps once per point, the plant 1e6 times
    assert progress.fmu_steps(system) == {n: points * (1_000_000 if n == "plant" else 1) for n in system.fmus}
    total = points * (1_000_000 + len(system.fmus) - 1)
    notice = progress.long_run_notice(system)
    def written(n):  # 3 significant digits, e9 rather than e+09
        return f"{n:.3g}".replace("e+0", "e")
    assert notice.startswith(f"this run makes {written(total)} FMU steps (plant: {written(points * 1_000_000)}, "
                             f"1,000,000 per communication point)")
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(tmp_path / "huge.yaml"), "--out",
                             str(tmp_path / "run"), "--quiet", "--no-plots"], cwd=REPO, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # said before the run starts: then stopped, as a user would
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=300)
    assert first == f"rths: note: {notice}\n" and proc.returncode == 130, rest


def test_no_built_in_scenario_is_announced_as_long():
    totals = []
    for path in sorted(glob.glob(str(REPO / "scenarios" / "*.yaml"))):
        system = load_scenario(path).system
        counts = progress.fmu_steps(system)
        assert all(counts[n] == system.n_points * system.rates.get(n, 1) for n in counts if n not in system.steps)
        assert progress.long_run_notice(system) is None
        totals.append(sum(counts.values()))
    assert len(totals) >= 5  # the figures in progress.py and docs/reliability.md: 6.6e4 to 1.5e6
    assert min(totals) == pytest.approx(6.6e4, rel=0.01) and max(totals) == pytest.approx(1.5e6, rel=0.02)


@pytest.fixture
def clock(monkeypatch):
    now = [0.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    return now


def test_progress_lines_say_the_time_left_and_come_at_least_once_a_minute(clock):
    stream = io.StringIO()  # not a terminal: lines
    update = progress.progress_display("huge", stream=stream)
    for t, done in [(1.0, 200), (10.0, 200), (30.0, 250), (80.0, 300), (100.0, 310), (400.0, 1000)]:
        clock[0] = t
        update(done, 2000)
    # oracle: the time so far times the rest over the done; a line each tenth, or a minute after the last line
    assert stream.getvalue().splitlines() == [
        f"huge: 10 % (200 of 2000 steps, about {10 * 1800 / 200 / 60:.0f} min left)",  # 1.0 s: under the delay
        f"huge: 15 % (300 of 2000 steps, about {80 * 1700 / 300 / 60:.0f} min left)",  # 80 s: 70 s after the last
        f"huge: 50 % (1000 of 2000 steps, about {400 * 1000 / 1000 / 60:.0f} min left)"]


class Terminal(io.StringIO):
    def isatty(self):
        return True


class ManualTimer:
    """threading.Timer that fires when the test says (no waiting in the test)."""
    made = []

    def __init__(self, delay, action):
        self.delay, self.action, self.cancelled, self.daemon = delay, action, False, False
        ManualTimer.made.append(self)

    def start(self):
        pass

    def cancel(self):
        self.cancelled = True

    def fire(self):
        if not self.cancelled:
            self.action()


def test_a_long_load_or_preparation_is_said_on_a_terminal_and_only_there(monkeypatch):
    monkeypatch.setattr(progress.threading, "Timer", ManualTimer)
    terminal, log = Terminal(), io.StringIO()
    with progress.saying("loading and checking s.yaml", stream=terminal):
        ManualTimer.made[-1].fire()  # it took longer than the delay
    with progress.saying("loading and checking s.yaml", stream=log):
        pass  # not a terminal: no timer, nothing said
    assert len(ManualTimer.made) == 1 and ManualTimer.made[0].delay == 2.0
    with progress.saying("quick", stream=terminal):
        pass
    ManualTimer.made[-1].fire()  # over before the delay: cancelled, nothing said
    update = progress.progress_display("s", stream=terminal)  # the run: preparing until the first update
    ManualTimer.made[-1].fire()
    update(0, 10)
    assert terminal.getvalue().splitlines()[:2] == [
        "rths: loading and checking s.yaml ...",
        "rths: s: preparing the run (the FMUs, the excitations, the compiled loop) ..."]
    assert log.getvalue() == ""
