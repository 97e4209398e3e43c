"""The rig bridge and the rig emulator on loopback: the same criteria as the built-in plant with u held, and a
clean stop when the rig goes away."""

import json
import subprocess
import sys
import time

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
    for choice in ("estimated", "measured", "true"):
        for n, value in b[choice].items():
            assert abs(a[choice][n] - value) <= 0.05, (choice, n, a[choice][n], value)
    run = json.loads((tmp_path / "bridged" / "run.json").read_text())
    assert run["fmus"]["plant"]["path"].endswith("rig_bridge.fmu")


def test_killing_the_rig_mid_run_stops_cleanly_with_partial_results(tmp_path, emulator):
    proc, port = emulator
    # the whole 90 s chirp: far longer than the second after which the rig goes away
    run = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run",
                            str(bridge_scenario(tmp_path, port, 0.2, stop_time=90.0)),
                            "--out", str(tmp_path / "killed"), "--no-plots", "--quiet"], cwd=REPO,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    started = time.monotonic()
    while not (tmp_path / "killed" / "run.json").exists() and time.monotonic() - started < 60:
        time.sleep(0.05)  # run.json appears when the run starts stepping
    time.sleep(1.0)
    proc.kill()
    out, err = run.communicate(timeout=60)
    assert run.returncode == 1 and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "FMU 'plant'" in lines[0] and ("no reply from the rig" in lines[0]
                                                             or "nothing listens there" in lines[0]), err
    record = json.loads((tmp_path / "killed" / "run.json").read_text())
    assert record["status"] == "incomplete" and 0 < record["completed_points"] < record["points"]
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
