"""The HTTP transport of the hosted backends: it bounds each exchange's whole time and its body's size.

The provider SDKs' timeouts bound each socket read, not the exchange: a server that drips a byte every
half second, or sends a body without end, keeps a call alive past any run deadline (and, for the endless
body, grows the process's memory until it is killed). This transport takes the request's timeout (the SDKs
put it in the request's `timeout` extension; the backends cut it to the run's time left) as the budget of
the whole exchange, from connecting to the last body byte. At the budget a watchdog shuts the socket down,
which wakes a read blocked on it; the exchange then ends as an `httpx2.ReadTimeout`, which both SDKs
report as a timeout. A body over `max_body_bytes` ends as `BodyTooLarge`.

Connections are not kept alive: the watchdog needs the socket of each exchange, and httpcore names it
only when it connects. A fresh connection per LLM call costs a TCP (and TLS) handshake against calls
that take seconds.
"""

from __future__ import annotations

import math
import socket
import threading
from typing import Any, Iterator
from urllib.parse import urlsplit

import httpx2

from llmtamp.errors import ConfigError

MAX_BODY_BYTES = 32 * 1024 * 1024  # far above any chat completion; an answer is kilobytes
MAX_TIMEOUT_S = 7 * 24 * 3600.0  # a week: above any run; the watchdog's timer cannot wait an infinite time


def check_endpoint(provider: str, base_url: str | None, timeout_s: float) -> None:
    """Refuse a timeout or base URL no exchange can use, up front: otherwise each call fails the same way and
    is retried as a network error (a bad URL), or the watchdog thread dies on an infinite wait."""
    if not (isinstance(timeout_s, (int, float)) and 0 < timeout_s <= MAX_TIMEOUT_S and math.isfinite(timeout_s)):
        raise ConfigError(f"{provider}: timeout must be a number of seconds above 0 and at most {MAX_TIMEOUT_S:g}, "
                          f"got {timeout_s!r}")
    if base_url is not None:
        url = urlsplit(base_url)
        if url.scheme not in ("http", "https") or not url.netloc:
            raise ConfigError(f"{provider}: base URL {base_url!r} is not an http:// or https:// address")


class BodyTooLarge(httpx2.ReadError):
    """The server sent more than the transport's body cap."""


class _Watchdog:
    """Shuts the exchange's socket down when its budget is spent."""

    def __init__(self, budget_s: float | None):
        self.budget_s = budget_s
        self.fired = False
        self._socket: socket.socket | None = None
        self._lock = threading.Lock()
        self._timer: threading.Timer | None = None
        if budget_s is not None and budget_s < threading.TIMEOUT_MAX:  # a longer wait is no wait (and refused)
            self._timer = threading.Timer(max(0.0, budget_s), self._fire)
            self._timer.daemon = True
            self._timer.start()

    def trace(self, event: str, info: dict[str, Any]) -> None:
        """httpcore's `trace` extension: remember the socket once the connection is made."""
        if event in ("connection.connect_tcp.complete", "connection.start_tls.complete"):
            stream = info.get("return_value")
            sock = stream.get_extra_info("socket") if stream is not None else None
            with self._lock:
                self._socket = sock
                if self.fired:
                    _shutdown(sock)

    def _fire(self) -> None:
        with self._lock:
            self.fired = True
            _shutdown(self._socket)

    def stop(self) -> None:
        if self._timer is not None:
            self._timer.cancel()

    def timeout_error(self, request: httpx2.Request) -> httpx2.ReadTimeout:
        return httpx2.ReadTimeout(f"the exchange took longer than its {self.budget_s:.1f} s budget", request=request)


def _shutdown(sock: socket.socket | None) -> None:
    if sock is None:
        return
    try:
        sock.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass  # already closed


def _budget(request: httpx2.Request) -> float | None:
    """The request's timeout, as the SDKs set it; the largest phase timeout when they differ."""
    timeouts = request.extensions.get("timeout") or {}
    values = [v for v in timeouts.values() if v is not None]
    return max(values) if values else None


class _BoundedBody(httpx2.SyncByteStream):
    def __init__(self, inner: Any, watchdog: _Watchdog, request: httpx2.Request, max_bytes: int):
        self._inner, self._watchdog, self._request, self._max_bytes = inner, watchdog, request, max_bytes

    def __iter__(self) -> Iterator[bytes]:
        received = 0
        try:
            for chunk in self._inner:
                if self._watchdog.fired:
                    raise self._watchdog.timeout_error(self._request)
                received += len(chunk)
                if received > self._max_bytes:
                    raise BodyTooLarge(f"response body over {self._max_bytes} bytes", request=self._request)
                yield chunk
            if self._watchdog.fired:  # the shut-down socket ended the body early: it is not whole
                raise self._watchdog.timeout_error(self._request)
        except httpx2.TransportError as exc:
            if self._watchdog.fired and not isinstance(exc, httpx2.TimeoutException):
                raise self._watchdog.timeout_error(self._request) from None
            raise
        finally:
            self._watchdog.stop()

    def close(self) -> None:
        self._watchdog.stop()
        self._inner.close()


class BoundedTransport(httpx2.BaseTransport):
    """An `httpx2.HTTPTransport` whose exchanges end at their timeout in total and at a body size cap."""

    def __init__(self, max_body_bytes: int = MAX_BODY_BYTES):
        self.max_body_bytes = max_body_bytes
        self._inner = httpx2.HTTPTransport(limits=httpx2.Limits(max_keepalive_connections=0))

    def handle_request(self, request: httpx2.Request) -> httpx2.Response:
        watchdog = _Watchdog(_budget(request))
        outer_trace = request.extensions.get("trace")

        def trace(event: str, info: dict[str, Any]) -> None:
            watchdog.trace(event, info)
            if outer_trace is not None:
                outer_trace(event, info)

        request.extensions = {**request.extensions, "trace": trace}
        try:
            response = self._inner.handle_request(request)
        except httpx2.TransportError as exc:
            watchdog.stop()
            if watchdog.fired and not isinstance(exc, httpx2.TimeoutException):
                raise watchdog.timeout_error(request) from None
            raise
        except BaseException:
            watchdog.stop()
            raise
        return httpx2.Response(
            status_code=response.status_code,
            headers=response.headers,
            stream=_BoundedBody(response.stream, watchdog, request, self.max_body_bytes),
            extensions=response.extensions,
            request=request,
        )

    def close(self) -> None:
        self._inner.close()


def bounded_client(**client_args: Any) -> httpx2.Client:
    """An httpx2 client on a BoundedTransport, for an SDK that takes one."""
    return httpx2.Client(transport=BoundedTransport(), **client_args)
