"""The live monitor (rths run --monitor) and its replay (rths monitor RUN_DIR): the page in headless
Chromium, the Stop button through the run's stop path, a stalled client that only loses frames."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import TOLERANT_PACING
from orchestrator.monitor.feed import POINTS, envelope

REPO = Path(__file__).resolve().parents[1]
ELCENTRO = REPO / "scenarios" / "elcentro_case4_damaged.yaml"


def test_envelope_keeps_every_peak_of_every_signal():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(100_003, 2))
    x[77_777, 1] = 25.0  # a spike a stride would step over
    rows, values = envelope(np.ascontiguousarray(x.T), 1000)
    values = values.T
    assert len(values) <= POINTS + 1 and values.shape[1] == 2
    assert np.all(np.diff(rows) > 0) and rows[0] == 1000 and rows[-1] == 1000 + len(x) - 1
    stride = int(np.ceil(2 * len(x) / POINTS))
    blocks = x[:len(x) // stride * stride].reshape(-1, stride, 2)
    pairs = np.sort(values[:-1].reshape(-1, 2, 2), axis=1)  # bucket, (min, max), signal
    np.testing.assert_array_equal(pairs[:, 0], blocks.min(axis=1))
    np.testing.assert_array_equal(pairs[:, 1], blocks.max(axis=1))
    assert values[:, 1].max() == 25.0
    k = 77_777 // stride  # within its bucket the spike comes second when the minimum came first
    order = np.argmin(blocks[k, :, 1]) < np.argmax(blocks[k, :, 1])
    assert values[2 * k + int(order), 1] == 25.0


def _decode(b64: str, dtype) -> np.ndarray:
    import base64
    return np.frombuffer(base64.b64decode(b64), dtype=dtype)


def _chromium():
    try:
        import selenium  # noqa: F401
    except ImportError:
        return None, "selenium is not installed"
    for browser, driver in (("/usr/bin/chromium", "/usr/bin/chromedriver"),):
        if Path(browser).exists() and Path(driver).exists():
            return (browser, driver), ""
    return None, "Debian's chromium and chromium-driver are not installed"


def _browser(tmp_path):
    found, why = _chromium()
    if not found:
        pytest.skip(f"no headless browser: {why}")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = found[0]
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 f"--user-data-dir={tmp_path / 'chromium'}", "--window-size=1400,1400"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(found[1]), options=options)


def _wait(condition, what: str, seconds: float = 60.0):
    """Polls an event (the page has data, the process ended); the bound only keeps a broken run from hanging."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


CHART_POINTS = "const d = Bokeh.documents; if (!d.length) return 0; const s = d[d.length-1].get_model_by_name('chart0');" \
               " return s ? s.data.t.length : 0;"


def _monitor_url(proc) -> str:
    for line in proc.stderr:
        if line.startswith("monitor: "):
            return line.split()[1]
    raise AssertionError(f"no monitor URL; exit code {proc.wait()}")


def test_live_page_shows_data_and_stop_ends_the_run_cleanly(tmp_path):
    driver = _browser(tmp_path)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(ELCENTRO), "--out", str(out),
                             "--monitor", "--port", "0", "--realtime", *TOLERANT_PACING, "--no-plots"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = _monitor_url(proc)
        driver.get(url)
        _wait(lambda: driver.execute_script(CHART_POINTS) > 10, "the strip charts to show data")
        _wait(lambda: float(driver.find_element("id", "time").text) > 0.5, "the run to pass 0.5 s")
        driver.save_screenshot(str(tmp_path / "monitor.png"))
        assert (tmp_path / "monitor.png").stat().st_size > 20_000  # a rendered page, not a blank one
        assert driver.find_element("id", "state").text == "running"
        driver.find_element("id", "stop").click()
        code = proc.wait(timeout=60)
    finally:
        driver.quit()
        if proc.poll() is None:
            proc.kill()
    assert code == 130
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "incomplete"
    assert "the monitor's Stop button" in run["reason"]
    assert 0 < run["completed_points"] < run["points"]
    assert (out / run["timeseries"]).is_file()


def test_view_only_page_without_the_token_cannot_stop(tmp_path):
    import urllib.error
    import urllib.request
    from orchestrator.monitor import LiveMonitor
    from orchestrator.runner import load_scenario
    monitor = LiveMonitor(load_scenario(ELCENTRO, ["stop_time=1"]), port=0).start()
    try:
        page = urllib.request.urlopen(monitor.server.url(with_token=False)).read().decode()
        assert 'id="stop"' not in page and "Bokeh.embed.embed_item" in page
        assert 'id="stop"' in urllib.request.urlopen(monitor.server.url()).read().decode()
        request = urllib.request.Request(monitor.server.url(with_token=False) + "stop", method="POST",
                                         headers={"X-Stop-Token": "guess"})
        with pytest.raises(urllib.error.HTTPError, match="403"):
            urllib.request.urlopen(request)
    finally:
        monitor.finish("complete", "")


def _stalled_websocket(url: str) -> socket.socket:
    """A client that opens the WebSocket and then never reads a byte."""
    host, port = url.split("//")[1].split("/")[0].rsplit(":", 1)
    sock = socket.create_connection((host, int(port)))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.sendall((f"GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    return sock


def test_a_client_that_never_reads_only_loses_frames(tmp_path):
    from orchestrator.monitor import LiveMonitor
    from orchestrator.runner import load_scenario, run_scenario
    scenario = load_scenario(ELCENTRO, ["stop_time=8"])
    plain, plain_criteria = run_scenario(scenario, tmp_path / "plain", isolate=True)
    scenario = load_scenario(ELCENTRO, ["stop_time=8"])
    monitor = LiveMonitor(scenario, port=0).start()
    sock = _stalled_websocket(monitor.server.url())
    try:
        _wait(lambda: monitor.server.clients, "the stalled client to connect", 10)
        watched, watched_criteria = run_scenario(scenario, tmp_path / "watched", isolate=True, monitor=monitor)
    finally:
        monitor.finish("complete", "")
        sock.close()
    assert watched["completed_points"] == plain["completed_points"] == scenario.system.n_points
    assert watched_criteria == plain_criteria
    assert monitor.server.sent >= 1  # it was sent frames, and never more than one was waiting for it


def test_replay_serves_a_stored_run_at_the_time_asked(tmp_path):
    import asyncio
    import urllib.request
    from tornado.websocket import websocket_connect
    from orchestrator.monitor import replay_server
    from orchestrator.runner import load_scenario, run_scenario
    run_scenario(load_scenario(ELCENTRO, ["stop_time=6"]), tmp_path / "run", isolate=False)
    server = replay_server(tmp_path / "run", port=0).start()
    try:
        page = urllib.request.urlopen(server.url()).read().decode()
        assert 'id="stop"' not in page and 'id="slider"' in page

        async def ask(t_end):
            ws = await websocket_connect(server.url().replace("http", "ws") + "ws")
            await ws.write_message(json.dumps({"t_end": t_end}))
            frame = json.loads(await ws.read_message())
            ws.close()
            return frame
        frame = asyncio.run(ask(5.5))
    finally:
        server.close()
    assert frame["state"] == "complete"
    assert abs(frame["t"] - 5.5) < frame["dt"]
    t = _decode(frame["charts"]["chart0"]["t"], "<f8")
    assert 0 < len(t) <= POINTS + 1 and t[-1] == pytest.approx(frame["t"]) and t[0] >= 5.5 - 10.0


@pytest.mark.parametrize("args, message", [
    (["monitor", "no/such/run"], "not a run folder"),
    (["run", str(ELCENTRO), "--monitor", "--bind", "203.0.113.1"], "cannot listen"),
])
def test_monitor_bad_input(tmp_path, args, message):
    """One line, with Python's warnings on too (no socket or event loop left unclosed)."""
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", *args, "--out", str(tmp_path / "x")]
                         if args[0] == "run" else [sys.executable, "-m", "orchestrator.cli", *args],
                         capture_output=True, text=True, cwd=tmp_path, env=dict(os.environ, PYTHONWARNINGS="default"))
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_a_server_thread_that_fails_in_any_way_ends_start_and_close(monkeypatch):
    """Not only OSError: an exception of any kind while the thread sets up (e.g. the idna codec's UnicodeError
    for a name that is not one) comes back from start() as one OSError, never a wait for ever; a server whose
    loop has ended (the thread gone) still closes."""
    import tornado.web

    from orchestrator.monitor.server import MonitorServer

    def fail(*args, **kwargs):
        raise UnicodeError("encoding with 'idna' codec failed")
    with monkeypatch.context() as patch:
        patch.setattr(tornado.web.Application, "listen", fail)
        with pytest.raises(OSError, match="the monitor cannot listen on 127.0.0.1:0: encoding with 'idna'"):
            MonitorServer(None, "t", "127.0.0.1", 0).start()
    server = MonitorServer(None, "t", "127.0.0.1", 0).start()
    server._loop.add_callback(server._loop.stop)  # the thread's loop ends on its own
    server._thread.join()
    assert not server._thread.is_alive()
    server.close()
    assert server._loop is None
