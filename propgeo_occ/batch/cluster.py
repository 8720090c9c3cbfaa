"""Reaching a Dask scheduler with a stated time limit, or saying in one line why not: an address
that is not one, a port that refuses, a server that accepts and never answers, a server that
answers but is not a Dask scheduler (an HTTP server once made the Dask client allocate 3 EiB)."""

from __future__ import annotations

import re
import socket
import sys
import threading

from ..errors import PropgeoError

CONNECT_S = 10.0  # the scheduler must answer within this
SCHEMES = ("tcp", "tls")
_ADDRESS = re.compile(r"(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[^:/\s]+):(?P<port>\d+)/?")
# what a Dask scheduler's handshake, sent first on every connection, holds (msgpack keys)
HANDSHAKE_WORDS = (b"compression", b"pickle-protocol")


def parse_address(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a scheduler address (``tcp://host:8786``, ``host:8786``)."""
    m = _ADDRESS.fullmatch(address.strip())
    scheme = (m.group("scheme") or "tcp").lower() if m else ""
    if not m or scheme not in SCHEMES or not 0 < int(m.group("port")) < 65536:
        raise PropgeoError(f"--scheduler {address}: not a Dask scheduler address (give tcp://host:port or "
                           "tls://host:port)")
    return scheme, m.group("host").strip("[]"), int(m.group("port"))


def probe(address: str, limit: float | None = None) -> None:
    """Check that a Dask scheduler answers at ``address`` within ``limit`` seconds (default
    :data:`CONNECT_S`), saying on stderr what is waited for; else a :class:`PropgeoError`
    that says what was found. (tls: the TLS handshake comes first; only the connection is
    checked here, the client's own time limit does the rest.)"""
    limit = CONNECT_S if limit is None else limit
    scheme, host, port = parse_address(address)
    print(f"propgeo: connecting to the Dask scheduler at {address} (waiting up to {limit:g} s)", file=sys.stderr)
    try:
        sock = socket.create_connection((host, port), timeout=limit)
    except socket.timeout:
        raise PropgeoError(f"--scheduler {address}: no connection within {limit:g} s") from None
    except ConnectionRefusedError:
        raise PropgeoError(f"--scheduler {address}: connection refused (is the scheduler running there?)") from None
    except OSError as exc:
        raise PropgeoError(f"--scheduler {address}: cannot connect ({exc.strerror or exc})") from None
    with sock:
        if scheme != "tcp":
            return
        sock.settimeout(limit)
        try:
            first = sock.recv(256)
        except socket.timeout:
            raise PropgeoError(f"--scheduler {address}: it accepts connections but did not answer as a Dask scheduler "
                               f"within {limit:g} s") from None
        except OSError as exc:
            raise PropgeoError(f"--scheduler {address}: the connection failed ({exc.strerror or exc})") from None
    if not all(w in first for w in HANDSHAKE_WORDS):
        shown = first[:40].decode("ascii", "replace").encode("unicode_escape").decode()
        raise PropgeoError(f"--scheduler {address}: something answers there, but not a Dask scheduler (it said "
                           f"{shown!r})")


def connect(address: str, limit: float | None = None):
    """A ``distributed.Client`` on the scheduler at ``address``, once :func:`probe` found it,
    created within the same stated limit (the client retries on its own; a thread keeps our
    time)."""
    limit = CONNECT_S if limit is None else limit
    probe(address, limit)
    from distributed import Client

    box: dict = {}

    def make():
        try:
            box["client"] = Client(address, timeout=f"{limit:g}s")
        except BaseException as exc:  # noqa: BLE001 - said below, in one line
            box["error"] = exc

    th = threading.Thread(target=make, daemon=True)
    th.start()
    th.join(2 * limit + 5)
    if "client" in box:
        return box["client"]
    why = box.get("error")
    if why is None:
        raise PropgeoError(f"--scheduler {address}: the Dask client did not connect within {2 * limit + 5:g} s")
    raise PropgeoError(f"--scheduler {address}: the Dask client could not connect ({type(why).__name__}: "
                       f"{str(why)[:200]})")
