"""Who the preview answers: the checks against DNS rebinding and other web pages.

A web page elsewhere can make the browser send requests to the preview; by
DNS rebinding it can even make them same-origin (its own name, resolving to
our address), so the page's `Host` and `Origin` are both the attacker's. The
checks therefore compare with what the server itself knows — the address it
is bound to, its port, the origins it was told to allow, a token it made:

- **loopback** (the default): `Host` must name a loopback address (`localhost`,
  `127.0.0.1`, `[::1]`, the bound address) or an allowed origin's host, and an
  `Origin`, when sent, must be this server's own (`http://localhost:PORT`, …,
  with *its* port) or an allowed origin;
- **off loopback with `--allow-origin`**: the same, where the allowed origins
  are the names other machines use to reach it;
- **off loopback without**: every request must carry the token printed at
  start — in the URL (`/?token=…`, which sets a `SameSite=Strict` cookie so
  the page's own requests carry it) or in that cookie.
"""
from __future__ import annotations

import hmac
import ipaddress
import secrets
from dataclasses import dataclass
from http.cookies import CookieError, SimpleCookie
from typing import Iterable
from urllib.parse import parse_qs, urlsplit

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
WILDCARDS = {"0.0.0.0": "127.0.0.1", "::": "::1"}  # a wildcard bind is reachable here at these
_DEFAULT_PORT = {"http": 80, "https": 443}


class OriginError(ValueError):
    """An --allow-origin value that is not an origin (`http://name:port`)."""


def is_loopback(host: str) -> bool:
    """Whether an address the server binds to is reachable from this machine only."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def parse_origin(text: str) -> tuple[str, str, int]:
    """(scheme, host, port) of an origin such as `http://robot.local:8765`; OriginError otherwise."""
    try:
        parts = urlsplit(text.strip())
        port = parts.port
    except ValueError as e:
        raise OriginError(f"{text!r} is not an origin: {e}") from None
    if parts.scheme not in ("http", "https") or not parts.hostname or parts.path not in ("", "/") \
            or parts.query or parts.fragment or parts.username is not None:
        raise OriginError(f"{text!r} is not an origin: give scheme, name and port, e.g. http://robot.local:8765")
    return parts.scheme, parts.hostname.lower(), port if port is not None else _DEFAULT_PORT[parts.scheme]


def _host_header(value: str) -> tuple[str, int | None] | None:
    """(name, port) of a Host header; None when it does not parse."""
    try:
        parts = urlsplit("//" + value)
        return (parts.hostname or "").lower(), parts.port
    except ValueError:
        return None


@dataclass(frozen=True)
class Access:
    """The checks for one server: built by `for_server` from where it listens."""

    port: int
    loopback: bool  # bound to an address only this machine reaches
    own_names: frozenset[str]  # names of this server's own address (loopback names, the bound address)
    allowed: frozenset[tuple[str, str, int]]  # --allow-origin, parsed
    token: str | None  # required on every request when set

    @staticmethod
    def for_server(host: str, port: int, allow_origins: Iterable[str] = ()) -> "Access":
        """Loopback: no token. Off loopback: a token unless origins are allowed explicitly."""
        allowed = frozenset(parse_origin(o) for o in allow_origins)
        bound = host.strip("[]").lower()
        own = set(LOOPBACK_NAMES) | ({WILDCARDS.get(bound, bound)} if bound else set())
        loopback = is_loopback(bound)
        token = None if loopback or allowed else secrets.token_urlsafe(18)
        return Access(port, loopback, frozenset(own), allowed, token)

    @property
    def cookie_name(self) -> str:
        return f"animotion-preview-{self.port}"  # cookies ignore ports: one per server

    # -- the checks
    def host_ok(self, host_header: str | None) -> bool:
        """The request names this server, not a name that may have been rebound to it."""
        if self.token is not None:
            return True  # the token is the proof, whatever name reached us
        parsed = _host_header(host_header or "")
        if parsed is None:
            return False
        name, port = parsed
        return name in self.own_names or any((name, port or _DEFAULT_PORT[s]) == (h, p) for s, h, p in self.allowed)

    def origin_ok(self, origin: str | None, host_header: str | None) -> bool:
        """A request from this server's own page (browsers send no Origin on a plain GET)."""
        if origin is None:
            return True
        try:
            got = parse_origin(origin)
        except OriginError:
            return False  # "null" (a sandboxed frame, a file:// page) included
        if got in self.allowed:
            return True
        scheme, name, port = got
        if self.token is not None:  # the page was reached by whatever name: it must be that one's
            parsed = _host_header(host_header or "")
            return scheme == "http" and parsed is not None and (name, port) == (parsed[0], parsed[1] or 80)
        return scheme == "http" and name in self.own_names and port == self.port

    def token_ok(self, query: str, cookie_header: str | None) -> bool:
        """The token is in the URL's query or in the cookie set from it (always true without a token)."""
        return self.token is None or self._matches([*parse_qs(query).get("token", []), *self._cookie(cookie_header)])

    def token_in_query(self, query: str) -> bool:
        return self.token is not None and self._matches(parse_qs(query).get("token", []))

    def _matches(self, given: list[str]) -> bool:
        return any(hmac.compare_digest(g.encode(), self.token.encode()) for g in given)

    def set_cookie(self) -> str:
        return f"{self.cookie_name}={self.token}; Path=/; HttpOnly; SameSite=Strict"

    def _cookie(self, header: str | None) -> list[str]:
        if not header:
            return []
        try:
            jar = SimpleCookie(header)
        except CookieError:
            return []
        return [jar[self.cookie_name].value] if self.cookie_name in jar else []

    def url(self, base: str) -> str:
        """The URL to open: `base`, with the token when one is needed."""
        return f"{base}?token={self.token}" if self.token else base
