"""The monitor's web server: tornado (Bokeh's own server stack) in a thread of the process that watches the
run; frames of decimated data at RATE per second over a WebSocket.

A client that does not keep up loses frames: a frame goes to a client only when the previous one has been
written to it, so a slow or stalled browser costs neither memory nor time to anyone else.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import secrets
import socket
import threading

import tornado.ioloop
import tornado.web
import tornado.websocket

RATE = 30  # frames per second


def listen_problem(host: str, port: int) -> str | None:
    """Why the monitor could not listen on host:port (one line naming --bind / --port), or None: the address
    must resolve to one of this machine's and the port be free (a socket is bound there and closed again)."""
    if not host.strip():
        return f"--bind '{host}': give an address, e.g. 127.0.0.1 (this machine only) or 0.0.0.0 (every interface)"
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM,
                                                             flags=socket.AI_PASSIVE)[0]
    except (OSError, UnicodeError) as e:  # an unknown name, or one that is not even a name (idna)
        return f"--bind {host}: not an address or host name this machine resolves ({getattr(e, 'strerror', None) or e})"
    try:
        with socket.socket(family, kind, proto) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server's own socket
            probe.bind(address)
    except OSError as e:
        return f"--bind {host} --port {port}: the monitor cannot listen there ({e.strerror or e})"
    return None


class MonitorServer:
    def __init__(self, feed, title: str, host: str = "127.0.0.1", port: int = 8765, replay: bool = False):
        self.feed, self.title, self.host, self.port, self.replay = feed, title, host, port, replay
        self.token = None if replay else secrets.token_urlsafe(12)
        self.clients: dict = {}  # handler -> [pending write future or None, requested t_end]
        self.sent = self.dropped = 0
        self.stop_requests = 0
        self._loop = self._thread = None
        self._page = {}

    # ---- lifecycle (called from the watching thread) ---------------------------------------------------
    def start(self) -> "MonitorServer":
        ready, failure = threading.Event(), []
        self._thread = threading.Thread(target=self._serve, args=(ready, failure), name="rths-monitor", daemon=True)
        self._thread.start()
        ready.wait()
        if failure:
            raise OSError(f"the monitor cannot listen on {self.host}:{self.port}: {failure[0]}")
        return self

    def url(self, with_token: bool = True) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/" + (f"?token={self.token}" if with_token and self.token else "")

    def close(self, timeout: float = 1.0) -> None:
        """Send the last frame to every client (the final status), then stop serving."""
        if self._loop is None:
            return
        done = threading.Event()

        async def finish():
            self._tick(force=True)
            pending = [p for p, _ in self.clients.values() if p is not None]
            if pending:
                await asyncio.wait([asyncio.ensure_future(p) for p in pending], timeout=timeout)
            done.set()
        self._loop.add_callback(finish)
        done.wait(timeout + 1.0)
        self._loop.add_callback(self._loop.stop)
        self._thread.join(timeout + 1.0)
        self._loop = None

    # ---- inside the server thread ----------------------------------------------------------------------
    def _serve(self, ready: threading.Event, failure: list) -> None:
        asyncio.set_event_loop(asyncio.new_event_loop())
        server = self
        from bokeh.util.paths import bokehjs_path
        app = tornado.web.Application([(r"/", _Page, {"server": server}), (r"/ws", _Socket, {"server": server}),
                                       (r"/stop", _Stop, {"server": server}),
                                       (r"/static/(.*)", tornado.web.StaticFileHandler, {"path": str(bokehjs_path())})])
        try:
            http = app.listen(self.port, address=self.host)
        except Exception as e:  # any failure here (e.g. an address that is not one) must end start()'s wait
            failure.append(getattr(e, "strerror", None) or str(e))
            _close_sockets_of(e)
            asyncio.get_event_loop().close()
            ready.set()
            return
        if self.port == 0:
            self.port = next(iter(http._sockets.values())).getsockname()[1]
        self._loop = tornado.ioloop.IOLoop.current()
        tornado.ioloop.PeriodicCallback(self._tick, 1000 / RATE).start()
        ready.set()
        self._loop.start()
        http.stop()
        tornado.ioloop.IOLoop.current().close()

    def page(self, token: str | None) -> str:
        from .page import render
        allowed = self.token is not None and token is not None and hmac.compare_digest(token, self.token)
        key = bool(allowed)
        if key not in self._page:
            self._page[key] = render(self.title, self.feed.groups, self.token if allowed else None, self.replay)
        return self._page[key]

    def _tick(self, force: bool = False) -> None:
        shared = None
        for client, (pending, t_end) in list(self.clients.items()):
            if pending is not None and not pending.done() and not force:
                self.dropped += 1  # still writing the last one: this client loses the frame
                continue
            if self.replay and t_end is None:
                continue  # a replay client asks for the time it wants to see
            if self.replay:
                text = json.dumps(self.feed.frame(t_end))
                self.clients[client][1] = None
            else:
                shared = shared or json.dumps(self.feed.frame())
                text = shared
            try:
                self.clients[client][0] = client.write_message(text)
                self.sent += 1
            except Exception:  # closed meanwhile (tornado raises WebSocketClosedError)
                self.clients.pop(client, None)


class _Page(tornado.web.RequestHandler):
    def initialize(self, server):
        self.server = server

    def get(self):
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.write(self.server.page(self.get_argument("token", None)))


class _Socket(tornado.websocket.WebSocketHandler):
    def initialize(self, server):
        self.server = server

    def open(self):
        self.server.clients[self] = [None, None]

    def on_message(self, message):
        try:
            t_end = float(json.loads(message)["t_end"])
        except (ValueError, KeyError, TypeError):
            return
        if self in self.server.clients:
            self.server.clients[self][1] = t_end

    def on_close(self):
        self.server.clients.pop(self, None)


class _Stop(tornado.web.RequestHandler):
    """POST with the run's token (header X-Stop-Token): asks the run to stop, as Ctrl-C does."""

    def initialize(self, server):
        self.server = server

    def post(self):
        token, expected = self.request.headers.get("X-Stop-Token", ""), self.server.token
        if not expected or not hmac.compare_digest(token, expected):
            self.set_status(403)
            self.write("a stop needs the run's token (printed on the terminal that started it)\n")
            return
        stop = self.server.feed.stop
        if stop is None or self.server.feed.state != "running":
            self.set_status(409)
            self.write("the run is not running\n")
            return
        self.server.stop_requests += 1
        stop()
        self.write("stop requested\n")


def _close_sockets_of(error: Exception) -> None:
    """Close the socket tornado's bind_sockets leaves open when its bind fails (found in the failing frames)."""
    import socket
    import traceback
    for frame, _ in traceback.walk_tb(error.__traceback__):
        for value in list(frame.f_locals.values()):
            if isinstance(value, socket.socket):
                value.close()
