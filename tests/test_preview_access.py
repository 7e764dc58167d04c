"""Who `animotion preview` answers: DNS rebinding and other web pages, through the real CLI.

The traffic stays on 127.0.0.0/8. To try the off-loopback rules without leaving
loopback, the CLI runs in a launcher that tells `animotion.preview.access` only
127.0.0.1 is loopback, and the preview binds to 127.0.0.2 (which Linux serves
on `lo` like every 127/8 address). A rebinding request is one whose Host and
Origin both name the attacker's domain: that is what a browser sends once
evil.example resolves to the preview's address.
"""
from __future__ import annotations

import http.client
import json
import socket
import subprocess
import sys
from urllib.parse import urlsplit

import pytest

from animotion.preview.access import Access, OriginError, parse_origin

AS_IF_OFF_LOOPBACK = ("import animotion.preview.access as a; a.is_loopback = lambda host: host == '127.0.0.1'; "
                      "from animotion.cli import main; main()")
REST = json.dumps({"rest": True}).encode()


class Preview:
    """`animotion preview` as a process, and raw HTTP requests to it with any Host and Origin."""

    def __init__(self, *args: str, off_loopback: bool = False):
        code = AS_IF_OFF_LOOPBACK if off_loopback else "from animotion.cli import main; main()"
        self.proc = subprocess.Popen([sys.executable, "-c", code, "preview", "pet.act", "--no-open", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.line = self.proc.stdout.readline()
        assert " at http://" in self.line, (self.line, self.proc.stderr.read() if self.proc.poll() is not None else "")
        self.url = self.line.split(" at ")[1].split()[0]
        parts = urlsplit(self.url)
        self.addr, self.port, self.query = parts.hostname, parts.port, parts.query

    def request(self, method: str, path: str, *, host: str | None = None, origin: str | None = None,
                cookie: str | None = None) -> http.client.HTTPResponse:
        conn = http.client.HTTPConnection(self.addr, self.port, timeout=5)
        headers = {"Host": host or f"{self.addr}:{self.port}"}
        if origin:
            headers["Origin"] = origin
        if cookie:
            headers["Cookie"] = cookie
        body = None
        if method == "POST":
            body, headers["Content-Type"] = REST, "application/json"
        conn.request(method, path, body=body, headers=headers)
        r = conn.getresponse()
        r.body = r.read()
        conn.close()
        return r

    def status(self, method: str, path: str, **kw) -> int:
        return self.request(method, path, **kw).status

    def stop(self) -> str:
        self.proc.terminate()
        _, err = self.proc.communicate(timeout=10)
        assert self.proc.returncode == 130 and "Traceback" not in err, err  # SIGTERM stops it like Ctrl-C
        return err


@pytest.fixture
def preview(request):
    made: list[Preview] = []

    def start(*args: str, off_loopback: bool = False) -> Preview:
        made.append(Preview(*args, off_loopback=off_loopback))
        return made[-1]

    yield start
    for p in made:
        if p.proc.poll() is None:
            p.proc.kill()
            p.proc.communicate()


def free_port(addr: str) -> int:
    with socket.socket() as s:
        s.bind((addr, 0))
        return s.getsockname()[1]


def test_off_loopback_a_rebinding_page_gets_nothing_without_the_token(preview):
    p = preview("--host", "127.0.0.2", off_loopback=True)
    assert p.addr == "127.0.0.2" and p.query.startswith("token=")
    evil = f"evil.example:{p.port}"
    assert p.status("GET", "/plan.json", host=evil) == 403
    assert p.status("POST", "/command", host=evil, origin=f"http://{evil}") == 403
    assert p.status("GET", "/plan.json") == 403  # the right address is not enough either
    assert p.status("GET", "/plan.json?token=wrong") == 403
    # the printed URL: the page, then a cookie its own requests carry
    r = p.request("GET", "/?" + p.query)
    assert r.status == 303 and r.headers["Location"] == "/"
    cookie = r.headers["Set-Cookie"].split(";")[0]
    assert "HttpOnly" in r.headers["Set-Cookie"] and "SameSite=Strict" in r.headers["Set-Cookie"]
    assert p.status("GET", "/", cookie=cookie) == 200
    assert json.loads(p.request("GET", "/plan.json", cookie=cookie).body)["robot"] == "pet"
    assert p.status("POST", "/command", cookie=cookie, origin=f"http://127.0.0.2:{p.port}") == 200
    assert p.status("POST", "/command", cookie=cookie, origin="http://evil.example") == 403
    assert p.status("GET", "/plan.json?" + p.query, host=evil) == 200  # the token, whatever the name
    assert "needs the token" in p.stop()


def test_off_loopback_allowed_origins_are_the_only_names_answered(preview):
    port = free_port("127.0.0.2")
    robot = f"robot.example:{port}"
    p = preview("--host", "127.0.0.2", "--http-port", str(port), "--allow-origin", f"http://{robot}", off_loopback=True)
    assert p.query == ""  # an allowed origin instead of a token
    assert p.status("POST", "/command", host=robot, origin=f"http://{robot}") == 200
    assert p.status("GET", "/plan.json", host=robot) == 200
    evil = f"evil.example:{port}"
    assert p.status("GET", "/plan.json", host=evil) == 403
    r = p.request("POST", "/command", host=evil, origin=f"http://{evil}")
    assert r.status == 403 and "--allow-origin" in json.loads(r.body)["error"]
    assert p.status("POST", "/command", host=robot, origin=f"http://{evil}") == 403  # another page, same name
    assert "robot.example" in p.stop()


def test_on_loopback_the_origin_must_be_this_server_not_the_host_header(preview):
    p = preview()
    own = [f"http://localhost:{p.port}", f"http://127.0.0.1:{p.port}", f"http://[::1]:{p.port}"]
    for origin in own:
        assert p.status("POST", "/command", origin=origin) == 200, origin
    # another local page (another port) is refused, even when the Host header agrees with it
    assert p.status("POST", "/command", origin=f"http://127.0.0.1:{p.port + 1}") == 403
    assert p.status("POST", "/command", host="localhost", origin="http://localhost") == 403
    assert p.status("GET", "/plan.json", host=f"evil.example:{p.port}") == 403
    p.stop()


@pytest.mark.parametrize("origin", ["robot.local", "ftp://robot.local", "http://robot.local/page", "http://:80"])
def test_a_bad_allowed_origin_is_a_usage_error(origin):
    r = subprocess.run([sys.executable, "-m", "animotion", "preview", "pet.act", "--no-open", "--allow-origin", origin],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "is not an origin" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_access_rules_from_the_bound_address():
    assert Access.for_server("127.0.0.1", 8000).token is None
    assert Access.for_server("::1", 8000).token is None
    wild = Access.for_server("0.0.0.0", 8000)
    assert wild.token and not wild.loopback and wild.url("http://127.0.0.1:8000/").endswith("?token=" + wild.token)
    assert Access.for_server("0.0.0.0", 8000, ["http://robot.local:8000"]).token is None
    assert parse_origin("HTTP://Robot.Local") == ("http", "robot.local", 80)
    with pytest.raises(OriginError):
        parse_origin("null")
