"""A non-blocking UDP endpoint, and the loopback-by-default address rule.

:class:`UdpEndpoint` never blocks: :meth:`~UdpEndpoint.poll` drains at most
``max_datagrams`` waiting datagrams and returns at once. It reads with a buffer one byte
longer than :data:`~flexteleop.runtime.devices.crtk.MAX_DATAGRAM_BYTES`, so an oversized
datagram is seen as such (the kernel truncates it to the buffer) and can be counted.
"""

from __future__ import annotations

import ipaddress
import select
import socket
import warnings
from typing import Any

from flexteleop.errors import ParameterError
from flexteleop.runtime.devices.crtk import MAX_DATAGRAM_BYTES

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "NonLoopbackWarning", "UdpEndpoint", "is_loopback",
           "parse_address"]

DEFAULT_HOST = "127.0.0.1"
#: Default port of ``flexteleop serve``.
DEFAULT_PORT = 47000


class NonLoopbackWarning(UserWarning):
    """The server listens on an address other machines can reach."""


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and the loopback addresses (127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def parse_address(text: str, *, allow_remote: bool = False, name: str = "listen",
                  default_port: int = DEFAULT_PORT) -> tuple[str, int]:
    """``HOST:PORT`` (or ``HOST`` or ``:PORT``) -> ``(host, port)``.

    Parameters
    ----------
    text : str
        The address.
    allow_remote : bool
        A non-loopback host is refused unless this is True; then a
        :class:`NonLoopbackWarning` is issued.
    name : str
        The option's name, for the error.
    default_port : int
        Port when none is given.

    Raises
    ------
    ParameterError
        Malformed address or port, or a non-loopback host without ``allow_remote``.
    """
    host, sep, port_s = str(text).rpartition(":")
    if not sep:
        host, port_s = str(text), str(default_port)
    host = host.strip("[]") or DEFAULT_HOST
    try:
        port = int(port_s)
    except ValueError:
        raise ParameterError(name, f"port {port_s!r} is not an integer") from None
    if not 0 <= port <= 65535:
        raise ParameterError(name, f"port {port} is not in 0..65535")
    if not is_loopback(host):
        if not allow_remote:
            raise ParameterError(
                name, f"{host} is not a loopback address; pass --allow-remote to listen "
                "on it (anyone who can reach it can command the robot)")
        warnings.warn(f"listening on {host}, which is not loopback: other machines can "
                      "send commands", NonLoopbackWarning, stacklevel=2)
    return host, port


class UdpEndpoint:
    """A UDP socket that never blocks.

    Parameters
    ----------
    host, port : str, int
        Address to bind (port 0: an ephemeral port; see :attr:`address`).
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = 0) -> None:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, int(port)))
        except OSError as exc:
            self.sock.close()
            raise ParameterError("listen", f"cannot bind {host}:{port} ({exc.strerror})") from None
        self.sock.setblocking(False)
        self._bufsize = MAX_DATAGRAM_BYTES + 1

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)``."""
        host, port = self.sock.getsockname()[:2]
        return str(host), int(port)

    def poll(self, max_datagrams: int = 64) -> list[tuple[bytes, Any]]:
        """Up to ``max_datagrams`` waiting ``(data, sender)`` pairs; never blocks."""
        out: list[tuple[bytes, Any]] = []
        recv = self.sock.recvfrom
        for _ in range(max_datagrams):
            try:
                out.append(recv(self._bufsize))
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionResetError:  # ICMP port unreachable from an earlier send
                continue
        return out

    def wait(self, timeout_s: float) -> bool:
        """Block up to ``timeout_s`` seconds for a datagram; True if one is waiting."""
        ready, _, _ = select.select([self.sock], [], [], max(0.0, float(timeout_s)))
        return bool(ready)

    def send(self, data: bytes, address: Any) -> bool:
        """Send one datagram; False if the OS refused it (never raises on a full buffer)."""
        try:
            self.sock.sendto(data, address)
            return True
        except OSError:
            return False

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()

    def __enter__(self) -> UdpEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
