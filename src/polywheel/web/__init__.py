"""A read-only web application over the fleet results store (``polywheel serve``).

Needs the ``web`` extra (FastAPI, uvicorn, plotly). :func:`create_app` builds
the application; the pages are the fleet, one wheel, and the runs, over the
JSON API ``/api/wheels``, ``/api/wheels/{train}/{car}/{position}``, ``/api/runs``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["create_app"]


def create_app(store: Any, *, severity: str = "high") -> Any:
    """Build the web application; see :func:`polywheel.web.app.create_app`."""
    from polywheel.web.app import create_app as _create

    return _create(store, severity=severity)
