"""Open a results store read-only, for the web server.

SQLite is opened through an ``file:...?mode=ro`` URI, so even a bug in the
server cannot change the file; PostgreSQL sessions start with
``default_transaction_read_only=on``, so every transaction refuses writes;
the setting is appended to the ``options`` the URL gives (``search_path``, ...),
so the server reads the schema the writers were told to use, and the URL
cannot switch the read-only setting off (the last ``-c`` wins).
The schema is never created or migrated here: a store of another schema
version is an error, as with ``open_store(..., create=False)``.
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path
from urllib.parse import quote

import sqlalchemy as sa

from polywheel.fleet.store import SCHEMA_VERSION, Store, store_url

__all__ = ["ReadOnlyStore", "open_store_readonly"]


class ReadOnlyStore(Store):
    """A :class:`Store` on an engine that refuses writes; ``url`` names the database opened."""

    def __init__(self, engine: sa.engine.Engine, display_url: str) -> None:
        super().__init__(engine)
        self._display_url = display_url

    @property
    def url(self) -> str:
        """The database URL (password hidden), marked read-only."""
        return self._display_url


def _sqlite_path(url: str) -> str:
    parsed = sa.engine.make_url(url)
    path = parsed.database or ""
    if not path or path == ":memory:":
        raise ValueError("the web server needs a store file, not an in-memory SQLite database")
    if parsed.query:
        raise ValueError(f"give the SQLite store as a plain path or sqlite:///file.db, was {url!r}")
    return str(Path(path).expanduser().absolute())


_READ_ONLY_OPTION = "-c default_transaction_read_only=on"


def _postgres_options(url: str) -> str:
    """The URL's libpq ``options`` with the read-only setting last (so it wins)."""
    given = sa.engine.make_url(url).query.get("options", ())
    parts = [given] if isinstance(given, str) else list(given)
    return " ".join([*(p for p in parts if p.strip()), _READ_ONLY_OPTION])


def open_store_readonly(target: str | os.PathLike[str]) -> ReadOnlyStore:
    """Open an existing store so that nothing can write to it.

    Parameters
    ----------
    target : str or path
        ``sqlite:///file.db``, ``postgresql://user:pw@host/db`` or a file path.

    Returns
    -------
    ReadOnlyStore
        A store whose engine refuses writes.

    Raises
    ------
    ValueError
        If the URL is unsupported, the SQLite file does not exist, the
        database holds no store, or the store's schema version is not this
        polywheel's.
    """
    url = store_url(target)
    if url.startswith("sqlite"):
        path = _sqlite_path(url)
        if not Path(path).is_file():
            raise ValueError(f"store {path!r} does not exist (run 'polywheel fleet analyze' first)")
        uri = f"file:{quote(path)}?mode=ro"

        def connect() -> sqlite3.Connection:
            conn = sqlite3.connect(uri, uri=True, check_same_thread=False, timeout=30.0)
            conn.execute("PRAGMA query_only=ON")
            return conn

        # "sqlite://" would get the in-memory pool: ask for a normal pool of file connections.
        engine = sa.create_engine(
            "sqlite://", creator=connect, future=True, poolclass=sa.pool.QueuePool
        )
    else:
        engine = sa.create_engine(
            url,
            future=True,
            pool_pre_ping=True,
            # connect_args replaces the URL's own "options": merge them.
            connect_args={"options": _postgres_options(url)},
        )
    shown = sa.engine.make_url(url).render_as_string(hide_password=True)
    store = ReadOnlyStore(engine, f"{shown} (read-only)")
    try:
        version = store.schema_version()
    except sa.exc.SQLAlchemyError as exc:
        store.close()
        raise ValueError(
            f"cannot read store {store.url}: {exc.__class__.__name__}: {exc}"
        ) from None
    if version == 0:
        store.close()
        raise ValueError(
            f"store {store.url} holds no polywheel results (run 'polywheel fleet analyze' first)"
        )
    if version != SCHEMA_VERSION:
        store.close()
        raise ValueError(
            f"store {store.url} has schema version {version}, this polywheel needs {SCHEMA_VERSION} "
            "(open it with 'polywheel fleet analyze' to migrate)"
        )
    return store
