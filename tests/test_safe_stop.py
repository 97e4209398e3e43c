"""The safe stop of a drop-in plant: default abort interlocks, the ramp after a stop, the rig's heartbeat."""

import contextlib
import json
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

from conftest import REPO, TOLERANT_PACING
from test_rig_bridge import bridge_scenario

DEFAULT = str(REPO / "scenarios" / "default.yaml")
DIVERGING = {  # the generic plant at 40 Hz under the untuned seed controller diverges at about 1.56 s
    "extends": DEFAULT, "stop_time": 3.0,
    "benchmark": {"structure": "intact_without_damper", "command_coupling": "y_gc_held"},
    "fmus": {"plant": {"model": "generic_plant", "parameters": {"frequency": 40, "damping": 0.7}}}}
LIMITS = ("command", "displacement", "force", "tracking")


def rths(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, **kwargs)


def run(tmp_path, name, scenario, *sets):
    (tmp_path / f"{name}.yaml").write_text(json.dumps(scenario))
    out = rths("run", tmp_path / f"{name}.yaml", "--out", tmp_path / name, "--no-plots", "--quiet",
               *[a for s in sets for a in ("--set", s)])
    record = json.loads((tmp_path / name / "run.json").read_text()) if (tmp_path / name / "run.json").exists() else None
    return out, record


def test_default_interlocks_stop_a_diverging_foreign_plant_while_the_command_is_finite(tmp_path):
    unprotected, loose = run(tmp_path, "off", DIVERGING, *[f"benchmark.limits.{k}=false" for k in LIMITS])
    assert loose["status"] == "incomplete" and "interlock" not in loose["reason"], loose["reason"]
    assert "became" in loose["reason"] or "not finite" in loose["reason"]  # left alone, it overflows
    diverged_at = loose["completed_points"] * loose["tau"]
    assert abs(loose["safe_stop"]["from_value"]) > 1e6  # its ramp starts from an absurd command

    out, record = run(tmp_path, "on", DIVERGING)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    labels = [il.get("label", "") for il in record["interlocks"] if il["action"] == "abort"]
    assert [next(k for k in LIMITS if f"benchmark.limits.{k}" in label) for label in labels] == list(LIMITS)
    assert record["reason"].startswith("interlock tripped: |controller.y_gc|"), record["reason"]
    tripped = next(il for il in record["interlocks"] if il["count"])
    assert np.isfinite(tripped["first_value"]) and abs(tripped["first_value"]) >= tripped["limit"] == 0.05
    assert tripped["first_time"] < diverged_at
    # the figures of docs/own-plant.md §6
    assert diverged_at == pytest.approx(1.560, abs=5e-4) and tripped["first_time"] == pytest.approx(1.525, abs=5e-4)
    assert abs(tripped["first_value"]) == pytest.approx(0.062, abs=5e-4)
    log = pd.read_parquet(tmp_path / "on" / "timeseries.parquet")
    assert np.isfinite(log.to_numpy()).all()  # caught while every signal, the command too, is finite
    ramp = pd.read_csv(tmp_path / "on" / "safe_stop.csv")
    assert record["safe_stop"]["command"] == "plant.y_gc" and np.isfinite(ramp.to_numpy()).all()
    # the ramp starts from the command the plant last stepped with (the one that tripped never reached it)
    assert ramp["plant.y_gc"].iloc[0] == log["controller.y_gc"].iloc[-1] and abs(ramp["plant.y_gc"].iloc[0]) < 0.05
    assert "safe stop: plant.y_gc" in out.stdout
    assert abs(ramp["plant.y_gc"].iloc[0]) == pytest.approx(0.048, abs=5e-4) and record["safe_stop"]["steps"] == 2048


def test_a_real_time_run_paces_its_ramp(tmp_path):
    (tmp_path / "rt.yaml").write_text(json.dumps(DIVERGING))
    out = rths("run", tmp_path / "rt.yaml", "--out", tmp_path / "rt", "--no-plots", "--quiet", "--realtime",
               *TOLERANT_PACING)
    record = json.loads((tmp_path / "rt" / "run.json").read_text())
    assert out.returncode != 0 and record["safe_stop"]["paced"] is True and ", paced)" in out.stdout


@pytest.mark.parametrize("law", ["zero", "hold"])
def test_the_ramp_after_an_abort_follows_its_law(tmp_path, law):
    """The built-in plant stopped by an abort interlock, then stepped alone for 0.25 s: the logged command is
    c0 (1 - (t - t_stop) / T) or c0 (numpy), c0 the adjusted command u it last stepped with."""
    scenario = {"extends": DEFAULT, "stop_time": 4.0, "benchmark": {"structure": "intact_without_damper"},
                "interlocks": [{"signal": "controller.y_gc", "limit": 2e-4}],
                "safe_stop": {"command": "plant.u", "ramp": law, "time": 0.25}}
    out, record = run(tmp_path, law, scenario)
    assert out.returncode == 1 and record["reason"].startswith("interlock tripped"), out.stderr
    meta, ramp = record["safe_stop"], pd.read_csv(tmp_path / law / "safe_stop.csv")
    log = pd.read_parquet(tmp_path / law / "timeseries.parquet")
    tau, stop_k = record["tau"], record["completed_points"]
    assert meta["from_time"] == stop_k * tau and meta["steps"] == round(0.25 / tau) and meta["file"] == "safe_stop.csv"
    assert len(ramp) == meta["steps"] + 1
    np.testing.assert_allclose(ramp["time"], stop_k * tau + np.arange(len(ramp)) * tau, rtol=0, atol=1e-12)
    c0 = log["controller.u"].iloc[-1]
    expected = np.full(len(ramp), c0) if law == "hold" else c0 * np.maximum(0.0, 1 - (ramp["time"] - stop_k * tau) / 0.25)
    np.testing.assert_allclose(ramp["plant.u"], expected, rtol=1e-12, atol=1e-15)
    assert np.isfinite(ramp["plant.x_m"]).all() and ramp["plant.x_m"].iloc[0] != ramp["plant.x_m"].iloc[-1]


def test_no_ramp_after_a_complete_run_and_none_switches_it_off(tmp_path):
    scenario = dict(DIVERGING, stop_time=0.25)
    out, record = run(tmp_path, "complete", scenario)
    assert out.returncode == 0 and "safe_stop" not in record and record["scenario"]["safe_stop"]["ramp"] == "zero"
    out, record = run(tmp_path, "none", DIVERGING, "safe_stop.ramp=none")
    assert record["status"] == "incomplete" and "safe_stop" not in record
    assert not (tmp_path / "none" / "safe_stop.csv").exists()


@pytest.mark.parametrize("fragment, where", [
    ({"safe_stop": {"command": "plant.u", "ramp": "fast"}}, "safe_stop.ramp"),
    ({"safe_stop": {"command": "plant.u", "time": 0}}, "safe_stop.time"),
    ({"safe_stop": {"command": "plant.u", "time": 1e9}}, "safe_stop.time"),  # more steps than any run may have
    ({"safe_stop": {"command": "plant.u", "time": 2e5}}, "safe_stop.time"),  # a log beyond the memory limit
    ({"safe_stop": {"ramp": "zero"}}, "safe_stop"),
    ({"safe_stop": {"command": "plnt.u"}}, "safe_stop.command"),
    ({"safe_stop": {"command": "plant.x_m"}}, "safe_stop.command"),
    ({"interlocks": [{"signal": "plant.x", "limit": 1, "for": -1}]}, "interlocks[0].for"),
    ({"benchmark": {"limits": {"command": -1}}}, "benchmark.limits.command"),
    ({"benchmark": {"limits": {"speed": 1}}}, "benchmark.limits"),
    ({"benchmark": {"limits": {"tracking_for": "long"}}}, "benchmark.limits.tracking_for"),
])
def test_bad_safe_stop_keys_are_one_line_each(tmp_path, fragment, where):
    scenario = {"extends": DEFAULT, **fragment}
    out, record = run(tmp_path, "bad", scenario)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and f": {where}" in lines[0], out.stderr
    assert "Traceback" not in out.stderr and record is None and not (tmp_path / "bad").exists()


def test_the_rig_emulator_refuses_a_bad_heartbeat():
    out = rths("rig-emulator", "--heartbeat", "0")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1 and "--heartbeat" in out.stderr


# ---- the heartbeat of the rig protocol (models/rig_bridge/readme.md) ---------------------------------------

H = 1 / 4096
COMMAND, REPLY = "<IIIddd", "<IIdddd"


def test_the_emulator_ramps_down_alone_when_the_commands_stop(tmp_path):
    """Speak the protocol to the emulator, then fall silent: after the heartbeat (0.5 s: longer than any pause of this test under load) it ramps the command from the
    last one to zero, c0 (1 - i / n), and a later command of that run is not answered; an END ends the next run."""
    import struct
    from orchestrator.rig import END, Emulator
    from orchestrator.runner import load_scenario
    plant = load_scenario(REPO / "scenarios" / "default.yaml").system.fmus["plant"]
    emulator = Emulator(plant[0], {k: v for k, v in plant[1].items() if k != "command_input"}, 0, heartbeat=0.5,
                        ramp_time=0.05)
    server = threading.Thread(target=emulator.serve, daemon=True)
    server.start()
    link = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    link.connect(("127.0.0.1", emulator.port))
    link.settimeout(30)

    def step(k, command):
        link.send(struct.pack(COMMAND, 0x53485452, k, 0, k * H, H, command))
        return struct.unpack(REPLY, link.recv(64))

    replies = [step(k, 1e-3 * min(1.0, k / 100)) for k in range(400)]
    assert [r[1] for r in replies] == list(range(400)) and replies[-1][2] > 0  # x_m follows the command
    deadline = time.monotonic() + 30
    while not emulator.ramps and time.monotonic() < deadline:
        time.sleep(0.05)
    ramp = emulator.ramps[0]
    n = round(0.05 / H)
    assert ramp["steps"] == n and "no command for 0.5 s after step 399" in ramp["why"]
    np.testing.assert_allclose(ramp["commands"], 1e-3 * (1 - np.arange(n + 1) / n), rtol=0, atol=1e-18)
    link.send(struct.pack(COMMAND, 0x53485452, 400, 0, 400 * H, H, 1e-3))
    with pytest.raises(socket.timeout, match="timed out"):
        link.settimeout(0.3)
        link.recv(64)  # the run is over: not answered
    link.settimeout(30)
    for k in range(10):
        step(k, 2e-4)
    link.send(struct.pack(COMMAND, 0x53485452, 10, END, 10 * H, 0.0, 2e-4))
    while len(emulator.ramps) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert "ended after 10 steps" in emulator.ramps[1]["why"] and emulator.ramps[1]["commands"][-1] == 0.0
    link.close()


@contextlib.contextmanager
def rig_emulator(*options):
    """``rths rig-emulator`` on a free port: (process, port)."""
    emulator = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "rig-emulator", "--port", "0", *options],
                                cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        yield emulator, int(emulator.stdout.readline().split("udp 127.0.0.1:")[1].split(";")[0])
    finally:
        emulator.kill()
        emulator.wait()


def bridged_run(tmp_path, port, **popen):
    """``rths run`` of the default chirp (90 s) through the rig bridge, started in the background."""
    return subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(bridge_scenario(tmp_path, port, 5.0, 90.0)),
                             "--out", str(tmp_path / "run"), "--no-plots", "--quiet"], cwd=REPO, **popen)


def _lines_until(stream, text, seconds):
    """Lines of a child's stdout until one containing text (or the time is up)."""
    lines, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        ready, _, _ = select.select([stream], [], [], 0.5)
        if ready:
            line = stream.readline()
            lines.append(line)
            if text in line or not line:
                break
    return lines


def test_a_killed_rths_leaves_the_emulator_to_ramp_down_and_say_so(tmp_path):
    with rig_emulator("--heartbeat", "1.0", "--ramp-time", "0.25") as (emulator, port):
        test = bridged_run(tmp_path, port, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        started = _lines_until(emulator.stdout, "run 1 started", 120)
        assert "run 1 started (command u)" in started[-1], started
        time.sleep(1.0)  # a second of steps
        os.killpg(test.pid, signal.SIGKILL)  # rths and its FMU process: nothing says goodbye
        test.wait()
        said = _lines_until(emulator.stdout, "ramped the command", 60)
        assert said and "no command for 1 s after step" in said[-1], said
        assert int(said[-1].split("after step ")[1].split(" ")[0]) > 0
        assert "to 0 over 0.25 s (1024 steps)" in said[-1], said[-1]


def test_the_safe_stop_and_the_default_interlocks_survive_an_ssp_round_trip(tmp_path):
    from orchestrator.runner import load_scenario
    from orchestrator.ssp_export import export_ssp
    (tmp_path / "s.yaml").write_text(json.dumps(DIVERGING))
    original = load_scenario(tmp_path / "s.yaml")
    imported = load_scenario(export_ssp(original, tmp_path / "s.ssp"))
    assert imported.system.safe_stop == original.system.safe_stop and original.system.safe_stop.command == "plant.y_gc"
    assert imported.system.interlocks == original.system.interlocks
    assert [il.window for il in original.system.interlocks if il.minus] == [0.05]


def test_sigterm_ramps_a_bridged_rig_down_through_the_master_then_ends_the_run(tmp_path):
    """rths stopped by SIGTERM mid-run: the master ramps the rig's command through the bridge (the rig answers
    every ramp step: completed points + ramp steps commands in all), then the bridge says the run is over."""
    with rig_emulator("--heartbeat", "5") as (emulator, port):
        test = bridged_run(tmp_path, port, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert "run 1 started" in _lines_until(emulator.stdout, "run 1 started", 120)[-1]
        time.sleep(1.0)
        test.send_signal(signal.SIGTERM)
        out, err = test.communicate(timeout=120)
        ended = _lines_until(emulator.stdout, "ended by the bridge", 60)
        record = json.loads((tmp_path / "run" / "run.json").read_text())
        assert test.returncode == 143 and record["stopped_by"] == "SIGTERM", err
        meta, ramp = record["safe_stop"], pd.read_csv(tmp_path / "run" / "safe_stop.csv")
        assert meta["command"] == "plant.u" and meta["steps"] == 2048 and "failed" not in meta, meta
        assert ramp["plant.u"].iloc[-1] == 0.0 and np.isfinite(ramp["plant.x_m"]).all()
        answered = record["completed_points"] + meta["steps"]
        assert f"run 1 ended by the bridge after {answered} steps" in ended[-1], ended


def test_the_default_limits_come_from_the_plants_declared_range(tmp_path):
    """A drop-in FMU that declares its stroke (y_gc in [-0.03, 0.04] m) and capacity (|F_m| <= 5 kN): the command
    and force interlocks take the smaller magnitude of each range; x_m declares none: the 0.05 m fallback."""
    import zipfile
    from fmus.build import fmu_path
    from orchestrator.runner import load_scenario
    declared = tmp_path / "declared_plant.fmu"
    with zipfile.ZipFile(fmu_path("generic_plant")) as src, zipfile.ZipFile(declared, "w") as out:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.decode().replace('description="actuator command"><Real unit="m" start="0.0"/>',
                                             'description="actuator command"><Real unit="m" start="0.0" min="-0.03" '
                                             'max="0.04"/>').replace(
                    'description="measured force (load cell)"><Real unit="N"/>',
                    'description="measured force (load cell)"><Real unit="N" min="-5000" max="5000"/>').encode()
            out.writestr(item, data)

    def limits(*sets):
        scenario = load_scenario(dict(DIVERGING, fmus={"plant": {"fmu": str(declared)}}), sets)
        return {il.label.rsplit(".", 1)[1]: il.limit for il in scenario.system.interlocks if il.label}

    assert limits() == {"command": 0.03, "displacement": 0.05, "force": 5000.0, "tracking": 2e-3}
    assert limits("benchmark.limits.command=0.01", "benchmark.limits.tracking=false") == \
        {"command": 0.01, "displacement": 0.05, "force": 5000.0}
