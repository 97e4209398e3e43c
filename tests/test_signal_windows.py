"""Signals outside the loop (issue #12): before the run SIGTERM / SIGHUP end rths as Ctrl-C does (one line,
143 / 129, nothing written); after the loop has finished a signal stops nothing: the results are written
complete and the exit code is the run's, also while rths prints its summary or the interpreter exits.

Each case sends the signal from inside rths at that moment (a wrapper around the function that runs then),
so the window is hit every time, not by chance."""

import json
import signal
import subprocess
import sys

import pytest

from conftest import REPO

SCRIPT = """
import atexit, os, signal, sys
from orchestrator import cli, cli_run, results, runner
where, sig = sys.argv[1], getattr(signal, sys.argv[2])

def signalled_before(module, name):
    original = getattr(module, name)
    def wrapper(*args, **kwargs):
        os.kill(os.getpid(), sig)
        return original(*args, **kwargs)
    setattr(module, name, wrapper)

if where == "loading":
    signalled_before(runner, "load_scenario")
elif where == "writing the results":
    signalled_before(results, "write")
elif where == "printing the summary":
    signalled_before(cli_run, "_exit_code")
elif where == "exiting":
    atexit.register(lambda: os.kill(os.getpid(), sig))
sys.argv = ["rths", "run", "default", "--set", "stop_time=0.25", "--out", sys.argv[3], "--quiet", "--no-plots",
            *sys.argv[4:]]
sys.exit(cli.main())
"""


def rths_signalled(tmp_path, where, sig, *args):
    return subprocess.run([sys.executable, "-c", SCRIPT, where, sig.name, str(tmp_path / "run"), *args],
                          capture_output=True, text=True, cwd=REPO)


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129)], ids=["SIGTERM", "SIGHUP"])
def test_a_signal_before_the_run_ends_rths_as_ctrl_c_does(tmp_path, sig, code):
    out = rths_signalled(tmp_path, "loading", sig)
    assert out.returncode == code and out.stderr.strip() == f"rths: stopped by {sig.name}", out.stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("where", ["writing the results", "printing the summary", "exiting"])
@pytest.mark.parametrize("mode", [[], ["--in-process"]], ids=["child", "in process"])
def test_a_signal_after_the_loop_finished_stops_nothing(tmp_path, where, mode):
    out = rths_signalled(tmp_path, where, signal.SIGTERM, *mode)
    assert out.returncode == 0 and out.stderr == "", out.stderr
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["status"] == "complete" and record["completed_points"] == record["points"]
    assert "valid: yes" in out.stdout and (tmp_path / "run" / "criteria.json").exists()
