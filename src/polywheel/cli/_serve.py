"""`polywheel serve`: the read-only web application over a results store.

Binds 127.0.0.1 unless ``--host`` says otherwise (with a warning for any
address that is not loopback): the pages have no login.
"""

from __future__ import annotations

import ipaddress

import typer

from polywheel.cli._common import fail, guarded

__all__ = ["register", "serve_command", "is_loopback"]


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine (``localhost``, 127.x, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@guarded
def serve_command(
    store: str | None = typer.Option(
        None,
        "--store",
        help="Results store: sqlite:///file.db, postgresql://user:pw@host/db or a file path [env POLYWHEEL_STORE].",
    ),
    host: str = typer.Option(
        "127.0.0.1", "--host", help="Address to listen on (0.0.0.0: every interface; no login!)."
    ),
    port: int = typer.Option(8050, "--port", help="TCP port (0: any free port)."),
    open_browser: bool = typer.Option(False, "--open", help="Open the fleet page in a browser."),
    severity: str = typer.Option(
        "high", "--severity", help="Class whose start is the re-profiling threshold."
    ),
) -> None:
    """Serve the fleet, wheel and runs pages and their JSON API, read-only, over the store."""
    from polywheel.cli._fleet import _store_target

    if not 0 <= port <= 65535:
        fail(f"--port must be 0-65535, was {port}")
    if not host.strip():
        fail("--host must be an address, was ''")
    try:
        import uvicorn

        from polywheel.web.app import create_app
    except ImportError as exc:
        raise ImportError(
            f"polywheel serve needs the web extra (pip install 'polywheel[web]'): {exc}"
        ) from None
    app = create_app(_store_target(store), severity=severity)
    shown = f"[{host}]" if ":" in host else host
    if is_loopback(host):
        typer.echo(
            f"serving {app.state.store.url} on http://{shown}:{port}/ "
            "(loopback only: reachable from this machine; --host 0.0.0.0 to share)",
            err=True,
        )
    else:
        typer.echo(
            f"warning: listening on {host}:{port}: anyone who can reach this machine can read the "
            "store (no login, plain HTTP)",
            err=True,
        )
    if open_browser:
        import threading
        import webbrowser

        url = f"http://{'127.0.0.1' if host in ('0.0.0.0', '::') else shown}:{port}/"
        threading.Timer(1.0, webbrowser.open, args=(url,)).start()
    uvicorn.run(app, host=host, port=port, log_level="warning", server_header=False)


def register(app: typer.Typer) -> None:
    """Add the `serve` command to `app`."""
    app.command("serve")(serve_command)
