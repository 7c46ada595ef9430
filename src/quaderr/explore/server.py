"""Serve the explorer page with Panel's Bokeh server (the ``explore`` extra).

:func:`make_server` binds the port (``0`` picks a free one) and returns the server without
starting it, so that the caller can print the address first; :func:`run` starts it and blocks
until interrupted.
"""

from __future__ import annotations

import errno
import socket
import webbrowser
from typing import Any

from quaderr._errors import InputError
from quaderr.explore.app import ExplorerConfig, create_page

__all__ = ["free_port", "make_server", "page_url", "run"]


def free_port(address: str = "127.0.0.1") -> int:
    """A port that is free on ``address`` right now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((address, 0))
        return int(probe.getsockname()[1])


def _check_free(address: str, port: int) -> int:
    """``port`` if it can be bound on ``address`` now; InputError naming it otherwise."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((address, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise InputError(f"--port {port} is already in use; choose another or pass "
                                 "--port 0") from None
            raise InputError(f"cannot listen on {address}:{port}: {exc.strerror}") from None
    return port


def page_url(port: int) -> str:
    """The address of the page: ``http://localhost:PORT/``."""
    return f"http://localhost:{port}/"


def make_server(config: ExplorerConfig, *, port: int = 5006,
                address: str = "127.0.0.1") -> Any:
    """A Bokeh server for the explorer, bound to ``address:port`` but not started.

    Parameters
    ----------
    config : ExplorerConfig
        Presets and recordings offered to every session.
    port : int
        TCP port; ``0`` picks a free one (read it back from ``server.port``).
    address : str
        Interface to listen on (default the loopback interface only).

    Raises
    ------
    InputError
        If the port is out of range or already in use.
    """
    import panel as pn

    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"--port must be an integer in [0, 65535], got {port!r}")
    chosen = free_port(address) if port == 0 else _check_free(address, port)
    origins = [f"localhost:{chosen}", f"127.0.0.1:{chosen}"]

    def factory() -> Any:
        return create_page(config)

    try:
        return pn.serve(factory, port=chosen, address=address, websocket_origin=origins,
                        show=False, start=False, title="quaderr explorer", threaded=False,
                        verbose=False)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise InputError(f"--port {chosen} is already in use; choose another or pass "
                             "--port 0") from None
        raise InputError(f"cannot listen on {address}:{chosen}: {exc.strerror}") from None


def run(server: Any, *, open_browser: bool = True) -> None:
    """Start ``server`` (from :func:`make_server`) and block until interrupted (Ctrl-C)."""
    server.start()
    if open_browser:
        server.io_loop.add_callback(webbrowser.open, page_url(server.port))
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
