"""The rig bridge and the rig emulator on loopback: the same criteria as the built-in plant with u held, and a
clean stop when the rig goes away."""

import json
import subprocess
import sys

import pytest

from conftest import REPO

STOP = 20.0  # the chirp of the default scenario, through the damage at 14 s


@pytest.fixture
def emulator():
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "rig-emulator", "--port", "0"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert "rig emulator:" in line, proc.stderr.read()
    port = int(line.split("udp 127.0.0.1:")[1].split(";")[0])
    yield proc, port
    proc.kill()
    proc.wait()


def bridge_scenario(tmp_path, port, timeout=0.5, stop_time=STOP):
    path = tmp_path / "bridge.yaml"
    path.write_text(json.dumps({
        "extends": str(REPO / "scenarios" / "default.yaml"), "stop_time": stop_time,
        "benchmark": {"command_coupling": "u_held"},
        "fmus": {"plant": {"model": "rig_bridge", "parameters": {"port": port, "command_input": 1,
                                                                  "timeout": timeout}}}}))
    return path


def rths(*args):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], capture_output=True, text=True, cwd=REPO)


def test_bridge_and_emulator_give_the_built_in_plants_criteria(tmp_path, emulator):
    _, port = emulator
    bridged = rths("run", str(bridge_scenario(tmp_path, port)), "--out", str(tmp_path / "bridged"), "--no-plots",
                   "--quiet")
    assert bridged.returncode == 0, bridged.stderr
    built_in = rths("run", str(REPO / "scenarios" / "default.yaml"), "--set", f"stop_time={STOP}", "--set",
                    "benchmark.command_coupling=u_held", "--out", str(tmp_path / "built_in"), "--no-plots", "--quiet")
    assert built_in.returncode == 0, built_in.stderr
    a = json.loads((tmp_path / "bridged" / "criteria.json").read_text())
    b = json.loads((tmp_path / "built_in" / "criteria.json").read_text())
    unrounded_a, unrounded_b = a.pop("unrounded"), b.pop("unrounded")
    assert a == b  # the criteria as the benchmark rounds them: exactly equal
    for choice, values in unrounded_b.items():  # unrounded: within 1e-4 relative (measured: 1e-5, J2 of x_m)
        for n, value in values.items():
            assert unrounded_a[choice][n] == pytest.approx(value, rel=1e-4, abs=1e-9), (choice, n)
    run = json.loads((tmp_path / "bridged" / "run.json").read_text())
    assert run["fmus"]["plant"]["path"].endswith("rig_bridge.fmu")


ANSWERED = 3000  # commands the rig answers before it goes away: a stop mid-run decided by a count, not a clock


@pytest.fixture
def rig_that_goes_away():
    """The emulator in a thread of this process: it answers ANSWERED commands, then closes its socket."""
    import threading

    from orchestrator.rig import Emulator
    from orchestrator.runner import load_scenario
    plant = load_scenario(REPO / "scenarios" / "default.yaml").system.fmus["plant"]
    emulator = Emulator(plant[0], {k: v for k, v in plant[1].items() if k != "command_input"}, 0)

    def serve():
        try:
            emulator.serve(ANSWERED)
        finally:
            emulator.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield emulator.port
    thread.join(timeout=60)


def test_a_rig_that_goes_away_mid_run_stops_cleanly_with_partial_results(tmp_path, rig_that_goes_away):
    # the whole 90 s chirp: far more steps than the rig answers
    run = rths("run", str(bridge_scenario(tmp_path, rig_that_goes_away, 0.2, stop_time=90.0)),
               "--out", str(tmp_path / "killed"), "--no-plots", "--quiet")
    assert run.returncode == 1 and "Traceback" not in run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "FMU 'plant'" in lines[0] and ("no reply from the rig" in lines[0]
                                                             or "nothing listens there" in lines[0]), run.stderr
    assert f"step {ANSWERED}" in lines[0], lines[0]  # the first unanswered command
    record = json.loads((tmp_path / "killed" / "run.json").read_text())
    assert record["status"] == "incomplete"
    assert record["completed_points"] == ANSWERED, record["completed_points"]  # exactly the answered steps
    assert (tmp_path / "killed" / "timeseries.parquet").exists()


def test_no_rig_listening_is_one_line(tmp_path):
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # a port nobody listens on
    out = rths("run", str(bridge_scenario(tmp_path, port, 0.2)), "--out", str(tmp_path / "none"), "--no-plots",
               "--quiet")
    assert out.returncode == 1 and len(out.stderr.strip().splitlines()) == 1
    assert "step 0" in out.stderr
