"""The preview server: a Runtime stepping in real time, served to a web page.

Three threads share one `Runtime` under one lock:

* the **runtime thread** steps it on absolute deadlines (``t0 + k / rate``,
  so it cannot drift) and publishes each frame it streams as one JSON line;
* the **HTTP server** (stdlib `ThreadingHTTPServer`, one thread per
  connection) serves the page, ``/plan.json``, the ``/frames`` event stream
  (``/frames?history=1`` starts with the last HISTORY seconds, which the
  session keeps, so a tab opened late draws the curves from the start) and
  ``POST /command``;
* the caller's thread, which starts and stops both.

Bad requests get a 4xx with a JSON ``{"error": ...}`` and never a traceback.
The server binds to loopback by default; `access.Access` decides which
requests it answers (no DNS rebinding, no other web page puppeteering it, a
token off loopback), and non-JSON POSTs are refused.
"""
from __future__ import annotations

import itertools
import json
import math
import socket
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any, Iterable
from urllib.parse import parse_qs, urlsplit

import numpy as np

from animotion.diagnostics import CommandError
from animotion.runtime import commands as C
from animotion.runtime.commands import BUILTIN_RANGES, CommandRejected, parse_command  # noqa: F401 - the one JSON parser
from animotion.runtime.engine import Runtime
from animotion.runtime.plan import KIND_NAMES, Plan
from animotion.runtime.puppet import PuppetMap
from animotion.runtime.status import DRIVE, GAZE, RuntimeStatus, inputs_read

from .access import WILDCARDS, Access, OriginError

STATIC = Path(__file__).with_name("static")
PAGES = {  # URL path -> (file in static/, content type); nothing else is served from disk
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/preview.js": ("preview.js", "text/javascript; charset=utf-8"),
    "/preview.css": ("preview.css", "text/css; charset=utf-8"),
}
MAX_BODY = 4096  # bytes of a POST /command body; a command is a few dozen
MAX_STREAM_RATE = 60.0  # events per second on /frames; above it every n-th frame is sent
MAX_RATE = 1000.0  # Hz the runtime thread can keep up with in Python
MAX_CLIENTS = 32  # concurrent /frames streams (each holds a thread)
HISTORY = 10.0  # seconds of curves the page keeps (and the server, for a tab opened later)
KEEPALIVE = 5.0  # seconds between comments on an idle stream (detects closed tabs)
MAX_LAG = 0.25  # seconds behind schedule after which the clock resyncs instead of bursting
REQUEST_TIMEOUT = 10.0  # seconds a client may take to send a request / read a write
SECURITY_HEADERS = {
    # everything is served from here: no CDN, no inline script
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
}


def slider_range(name: str, default: float) -> tuple[float, float]:
    """A slider's span: the built-in inputs' own ranges; a declared input (which has no
    declared range) 0..1, widened to hold its default."""
    if name in BUILTIN_RANGES:
        return BUILTIN_RANGES[name]
    return min(0.0, default), max(1.0, default)


@dataclass(frozen=True, slots=True)
class Record:
    """Start (True) or stop (False) recording a take: not a runtime command, the session's."""

    on: bool


def parse_page_command(obj: Any, plan: Plan) -> "C.Command | Record":
    """A POST /command body: a runtime command (runtime/commands.py, the one parser) or
    `{"record": true|false}`, the session's own (start / stop a take)."""
    if isinstance(obj, dict) and "record" in obj:
        if len(obj) != 1 or not isinstance(obj["record"], bool):
            raise CommandRejected(f'record takes true (start) or false (stop) alone, like {{"record": true}}, not {json.dumps(obj)}')
        return Record(obj["record"])
    return parse_command(obj, plan)


# ---------------------------------------------------------------- the plan, for the page


def plan_info(plan: Plan, *, source: str = "", rate: float = 30.0, stream_rate: float | None = None, seed: int = 0,
              behaviour: str | None = None, scene: str | None = None, filter: str | None = None) -> dict:
    """What /plan.json says: the page builds its drawing and controls from this."""
    puppet = PuppetMap(plan)
    groups = list(plan.group_names)
    read = inputs_read(plan)
    return {
        "robot": plan.robot,
        "source": source,
        "rate": rate,
        "stream_rate": stream_rate if stream_rate is not None else rate,
        "seed": seed,
        "playing": {"behaviour": behaviour, "scene": scene},
        "history": HISTORY,
        "dofs": [
            {"name": n, "kind": KIND_NAMES[int(plan.dof_kind[i])], "lo": float(plan.dof_lo[i]),
             "hi": float(plan.dof_hi[i]), "rest": float(plan.dof_rest[i])}
            for i, n in enumerate(plan.dof_names)
        ],
        "groups": groups,
        "behaviours": [
            {"name": n, "group": groups[int(plan.behaviour_group[b])] if int(plan.behaviour_group[b]) >= 0 else None}
            for b, n in enumerate(plan.behaviour_names)
        ],
        "puppet": {"faces": puppet.faces, "moods": puppet.moods, "more": puppet.more},
        # a pad only for a robot whose motion follows it (some program reads gaze.* / drive.*)
        "pads": {"gaze": any(n in read for n in GAZE), "drive": any(n in read for n in DRIVE)},
        # derived channels (`gaze.x~0.4s`, lagged copies) are not settable: leave them out;
        # `pad`: the pad that sets it (else the page gives it a slider over `range`)
        "inputs": [
            {"name": n, "default": float(plan.input_default[i]), "follow": float(plan.input_follow[i]),
             "pad": "gaze" if n in GAZE else "drive" if n in DRIVE else None,
             "range": list(slider_range(n, float(plan.input_default[i])))}
            for i, n in enumerate(plan.input_names) if int(plan.input_source[i]) < 0
        ],
        "filters": list(plan.filter_names),
        "filter": filter,
        "scenes": list(plan.scene_names),
    }


def _rounded(a: np.ndarray, digits: int = 5) -> list:
    # JSON has no NaN / Infinity: a non-finite value (a bug upstream) goes out as null
    return [round(float(v), digits) if math.isfinite(v) else None for v in a]


# ---------------------------------------------------------------- the live session


class PreviewSession:
    """A Runtime stepped in real time by its own thread; frames fan out to streams."""

    def __init__(self, plan: Plan, *, rate: float = 30.0, seed: int = 0, behaviour: str | None = None,
                 scene: str | None = None, filter: str | None = None, record: tuple[str, str] | None = None,
                 heap=None):
        if not 0 < rate <= MAX_RATE:
            raise CommandError(f"the preview runs at up to {MAX_RATE:g} Hz, not {rate:g}")
        self.plan = plan
        self.rate = float(rate)
        self.runtime = Runtime(plan, rate=rate, seed=seed, behaviour=behaviour, scene=scene, filter=filter, idle=True)
        self.runtime.prime()  # fill the filter's look-ahead before the real-time thread starts
        self.lock = threading.Lock()  # the Runtime is not thread-safe: step, command and inspection take it
        self.stride = max(1, math.ceil(self.rate / MAX_STREAM_RATE - 1e-9))
        self.stream_rate = self.rate / self.stride
        self._cond = threading.Condition()
        # the last HISTORY seconds of streamed frames (+1 s): a tab opened later is sent
        # them on connect, so its curves start where the session did; slow readers catch up
        self._frames: deque[tuple[int, bytes]] = deque(maxlen=max(8, math.ceil((HISTORY + 1.0) * self.stream_rate)))
        self._seq = 0
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="animotion-preview-runtime", daemon=True)
        self.clients = 0
        self._clients_lock = threading.Lock()
        self.failure: str | None = None  # set if the runtime thread died
        self.overruns = 0
        self.seed = seed
        self.record_to = record  # (take path, what it imports): where the page's Record button writes
        self.recorder = None
        self.heap = heap  # a `realtime.LiveHeap` (the CLI's): its collections run between frames

    # -- lifecycle
    def start(self) -> None:
        self._publish()  # frame 0 is there before the first client connects
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._stopping.set()
        with self._cond:
            self._cond.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout)
        with self.lock:
            if self.recorder is not None:  # a take still recording is kept
                self._record(False)

    @property
    def stopping(self) -> bool:
        return self._stopping.is_set()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # -- the runtime thread
    def _loop(self) -> None:
        period = 1.0 / self.rate
        t0 = time.perf_counter()
        k = 1  # frame 0 was published by start()
        try:
            while True:
                delay = t0 + k * period - time.perf_counter()
                if delay > 0:
                    if self._stopping.wait(delay):
                        break
                elif self._stopping.is_set():
                    break
                elif delay < -MAX_LAG:
                    # far behind (a suspended laptop, a starved CPU): resync rather than burst
                    self.overruns += 1
                    t0 = time.perf_counter() - k * period
                t = time.perf_counter()
                self._publish()
                if self.heap is not None:
                    self.heap.idle(time.perf_counter() - t)
                k += 1
        except Exception as e:  # a bug: report it once, the CLI notices the thread ended
            self.failure = f"{type(e).__name__}: {e}"
        finally:
            with self._cond:
                self._cond.notify_all()

    def _publish(self) -> None:
        with self.lock:
            rt = self.runtime
            values = rt.step()
            n = rt.frame - 1
            if n % self.stride:
                return
            status = rt.status()
        act = np.array([b.level for b in status.behaviours])
        current = [b.name for b in status.active()]
        drives = {k: round(v, 4) for k, v in status.drives.items()}
        payload = {"t": round(status.time, 6), "frame": n, "values": _rounded(values), "activations": _rounded(act),
                   "behaviours": current, "drives": drives, **_intent(status)}
        data = json.dumps(payload, separators=(",", ":")).encode()
        with self._cond:
            self._seq += 1
            self._frames.append((self._seq, data))
            self._cond.notify_all()

    # -- for the HTTP side
    @property
    def latest(self) -> int:
        with self._cond:
            return self._seq

    def frames_after(self, seq: int, timeout: float) -> list[tuple[int, bytes]]:
        """Frames published after `seq` (waiting up to `timeout` for one); [] on timeout or stop."""
        with self._cond:
            self._cond.wait_for(lambda: self._seq > seq or self._stopping.is_set() or not self._thread.is_alive(), timeout)
            frames = self._frames
            if not frames:
                return []
            skip = max(0, seq - frames[0][0] + 1)  # sequence numbers are consecutive
            return list(itertools.islice(frames, skip, None))

    @property
    def oldest(self) -> int:
        """The sequence number before the oldest frame kept (stream from it: the whole history)."""
        with self._cond:
            return self._frames[0][0] - 1 if self._frames else self._seq

    def command(self, cmd: C.Command | Record) -> dict:
        """Apply a command now; CommandError for a name the plan lacks."""
        with self.lock:
            if isinstance(cmd, Record):
                return self._record(cmd.on)
            self.runtime.command(cmd)
            return {"ok": True, "t": round(self.runtime.time, 6)}

    def _record(self, on: bool) -> dict:
        """Start a take from now (the state now is its start), or stop and write it."""
        from animotion.runtime.recorder import Recorder, state_events

        rt = self.runtime
        if self.record_to is None:
            raise CommandRejected("this preview records nowhere: start it with --record TAKE.act")
        if on and self.recorder is None:
            path, imports = self.record_to
            self.recorder = Recorder(self.plan, self.rate, path, imports, initial=state_events(rt), seed=self.seed,
                                     origin=rt.frame - 1 if rt.frame else 0)
            rt.listeners.append(self.recorder.note)
        elif not on and self.recorder is not None:
            rt.listeners.remove(self.recorder.note)
            self.recorder.save(rt.frame)
            self.recorder = None
        return {"ok": True, "t": round(rt.time, 6), "recording": self.recorder is not None, "take": self.record_to[0]}

    def join_stream(self) -> bool:
        with self._clients_lock:
            if self.clients >= MAX_CLIENTS:
                return False
            self.clients += 1
            return True

    def leave_stream(self) -> None:
        with self._clients_lock:
            self.clients -= 1


def _intent(status: RuntimeStatus) -> dict:
    """What the puppeteer or the scene last asked for: behaviour targets, the global
    filter, gaze, drive and every input. The page toggles buttons, places the pads'
    dots and sets the sliders from it."""
    out: dict = {"targets": [round(b.target, 4) for b in status.behaviours], "filter": status.filter,
                 "inputs": {k: round(v, 4) for k, v in status.inputs.items()}}
    if status.gaze is not None:
        out["gaze"] = [round(v, 4) for v in status.gaze]
    if status.drive is not None:
        out["drive"] = [round(v, 4) for v in status.drive]
    return out


# ---------------------------------------------------------------- HTTP


class _HTTPServer(ThreadingHTTPServer):
    daemon_threads = True  # a stuck client never keeps the process alive
    preview: "PreviewServer"

    def handle_error(self, request, client_address) -> None:
        # the default prints a traceback; a client that went away is not an error at all
        exc = sys.exc_info()[1]
        if isinstance(exc, (ConnectionError, TimeoutError, socket.timeout)):
            return
        print(f"animotion preview: error serving {client_address[0]}: {type(exc).__name__}: {exc}", file=sys.stderr)


class _HTTP6Server(_HTTPServer):
    address_family = socket.AF_INET6


class _Handler(BaseHTTPRequestHandler):
    server: _HTTPServer
    server_version = "animotion-preview"
    sys_version = ""
    protocol_version = "HTTP/1.1"  # keep-alive: a dragged pad POSTs ~20 times a second
    timeout = REQUEST_TIMEOUT  # a slow or silent client cannot hold a thread forever

    def log_message(self, format: str, *args) -> None:  # noqa: A002 - the stdlib's signature
        if self.server.preview.verbose:
            sys.stderr.write(f"preview: {self.address_string()} {format % args}\n")

    # -- responses
    def _send(self, status: int, body: bytes, content_type: str, extra: dict | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        for k, v in {**SECURITY_HEADERS, **(extra or {})}.items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(body)

    def _json(self, status: int, obj: Any, extra: dict | None = None) -> None:
        self._send(status, json.dumps(obj).encode(), "application/json", extra)

    def _error(self, status: int, message: str, extra: dict | None = None) -> None:
        self._json(status, {"error": message}, extra)

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        # malformed request lines, unsupported methods: JSON like every other error
        try:
            self.close_connection = True
            self._error(code, message or "bad request")
        except OSError:
            pass

    # -- guards
    def _refusal(self, query: str) -> str | None:
        """Why this request is not answered (403), or None."""
        preview = self.server.preview
        access = preview.access
        if not access.host_ok(self.headers.get("Host")):
            if preview.loopback:
                return "this preview answers to localhost only"
            return "this preview answers only to the names of its --allow-origin"
        if not access.token_ok(query, self.headers.get("Cookie")):
            return "this preview needs the token it printed at start: open the URL it printed (…/?token=…)"
        return None

    # -- GET
    def do_GET(self) -> None:  # noqa: N802 - the stdlib's name
        url = urlsplit(self.path)
        path = url.path
        refused = self._refusal(url.query)
        if refused:
            return self._error(403, refused)
        preview = self.server.preview
        if path in PAGES:
            name, ctype = PAGES[path]
            if preview.access.token_in_query(url.query) and name == "index.html":
                # keep the token in a cookie the page's own requests carry, and out of the address bar
                return self._send(303, b"", ctype, {"Location": path, "Set-Cookie": preview.access.set_cookie()})
            return self._send(200, preview.static(name), ctype)
        if path == "/plan.json":
            return self._json(200, preview.info)
        if path == "/frames":  # ?history=1: the kept history first (the page's curves from the start)
            return self._stream(history=parse_qs(url.query).get("history") == ["1"])
        if path == "/command":
            return self._error(405, "POST a JSON command to /command", {"Allow": "POST"})
        return self._error(404, f"no such page: {path}")

    def _stream(self, history: bool = False) -> None:
        session = self.server.preview.session
        if not session.join_stream():
            return self._error(503, f"too many open streams (at most {MAX_CLIENTS})")
        try:
            self.close_connection = True  # the stream ends with the connection
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.send_header("Connection", "close")
            for k, v in SECURITY_HEADERS.items():
                self.send_header(k, v)
            self.end_headers()
            self.wfile.write(b"retry: 1000\n\n")
            # with the history: curves from the session's start (or HISTORY ago); else the newest frame
            seq = session.oldest if history else session.latest - 1
            while not session.stopping and session.alive:
                items = session.frames_after(seq, KEEPALIVE)
                if items:
                    seq = items[-1][0]
                    self.wfile.write(b"".join(b"data: " + data + b"\n\n" for _, data in items))
                elif not session.stopping:
                    self.wfile.write(b": keepalive\n\n")
        except (ConnectionError, TimeoutError, socket.timeout, ValueError):
            pass  # the tab closed (ValueError: write to a closed file at shutdown)
        finally:
            session.leave_stream()

    # -- POST
    def do_POST(self) -> None:  # noqa: N802
        url = urlsplit(self.path)
        path = url.path
        refused = self._refusal(url.query)
        if refused:
            return self._error(403, refused)
        if path != "/command":
            return self._error(404, f"no such endpoint: POST {path}")
        if not self.server.preview.access.origin_ok(self.headers.get("Origin"), self.headers.get("Host")):
            return self._error(403, "commands from other web pages are refused")
        ctype = self.headers.get("Content-Type", "").split(";")[0].strip().lower()
        if ctype != "application/json":
            # also what makes a cross-site form post impossible (JSON needs a CORS preflight)
            return self._error(415, "send the command as Content-Type: application/json")
        length = self.headers.get("Content-Length")
        if length is None:
            self.close_connection = True
            return self._error(411, "a command needs a Content-Length")
        try:
            n = int(length)
            if n < 0:
                raise ValueError
        except ValueError:
            self.close_connection = True
            return self._error(400, f"bad Content-Length: {length!r}")
        if n > MAX_BODY:
            self.close_connection = True  # do not read it
            return self._error(413, f"a command is at most {MAX_BODY} bytes, this one is {n}")
        body = self.rfile.read(n)
        if len(body) < n:
            self.close_connection = True
            return self._error(400, "the body ended before its Content-Length")
        try:
            obj = json.loads(body.decode("utf-8"), parse_constant=C.reject_constant)
            cmd = parse_page_command(obj, self.server.preview.session.plan)
            result = self.server.preview.session.command(cmd)
        except (CommandRejected, CommandError) as e:
            return self._error(400, str(e))
        except (ValueError, RecursionError) as e:  # not UTF-8, not JSON, nested too deep
            return self._error(400, f"the body is not a JSON command: {str(e)[:200]}")
        return self._json(200, result)


# ---------------------------------------------------------------- the server


class PreviewServer:
    """The preview: a live session and its HTTP server. Use as a context manager,
    or `start()` … `stop()`; `url` is where the page is."""

    def __init__(self, plan: Plan, *, source: str = "", rate: float = 30.0, seed: int = 0,
                 behaviour: str | None = None, scene: str | None = None, filter: str | None = None,
                 host: str = "127.0.0.1", port: int = 0, allow_origins: Iterable[str] = (), verbose: bool = False,
                 record: tuple[str, str] | None = None, heap=None):
        self.session = PreviewSession(plan, rate=rate, seed=seed, behaviour=behaviour, scene=scene, filter=filter,
                                      record=record, heap=heap)
        self.info = plan_info(plan, source=source, rate=self.session.rate, stream_rate=self.session.stream_rate,
                              seed=seed, behaviour=behaviour, scene=scene, filter=filter)
        self.info["record"] = record[0] if record else None  # the page shows its Record button only then
        self.verbose = verbose
        self.host = host
        cls = _HTTP6Server if ":" in host else _HTTPServer
        self.httpd = cls((host, port), _Handler)  # OSError if the port is taken
        self.httpd.preview = self
        self.port = int(self.httpd.server_address[1])
        try:
            self.access = Access.for_server(host, self.port, allow_origins)
        except OriginError:
            self.httpd.server_close()
            raise
        self._static: dict[str, bytes] = {}
        self._thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.2},
                                        name="animotion-preview-http", daemon=True)

    @property
    def url(self) -> str:
        host = WILDCARDS.get(self.host, self.host)
        return f"http://[{host}]:{self.port}/" if ":" in host else f"http://{host}:{self.port}/"

    @property
    def loopback(self) -> bool:
        return self.access.loopback

    @property
    def page_url(self) -> str:
        """The URL to open in a browser: `url`, with the token when one is needed."""
        return self.access.url(self.url)

    def static(self, name: str) -> bytes:
        if name not in self._static:
            self._static[name] = (STATIC / name).read_bytes()
        return self._static[name]

    @property
    def alive(self) -> bool:
        return self.session.alive and self._thread.is_alive()

    def start(self) -> "PreviewServer":
        self.session.start()
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the runtime thread, end open streams, close the socket."""
        self.session.stop()
        if self._thread.is_alive():
            self.httpd.shutdown()
            self._thread.join(2.0)
        self.httpd.server_close()

    def __enter__(self) -> "PreviewServer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
