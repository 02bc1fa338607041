"""The store's schema: its tables for every version, the migrations between them, :func:`migrate`.

Tables
------
``schema_version``
    One row: the schema version of the database. :func:`open_store` applies
    the migrations in :data:`MIGRATIONS` that the database lacks, each in its
    own transaction, so an old store is brought up to date when it is opened.
``runs``
    One row per ``fleet analyze`` call: the effective settings (JSON) and their
    hash, the polywheel version, the engine, the counts and how it ended
    (``running``, ``finished``, ``interrupted``, ``failed``, ``aborted``: its
    coordinator died, found by the next run), the coordinator's host, ``pid``
    and ``heartbeat_at`` (schema 3).
``recordings``
    One row per analysed (or failed) recording (a car run, schema 5) and settings: content hash,
    settings hash, source path, recording time, train, car, wheel (from a
    catalog), ``status`` (``ok`` / ``failed``), ``error`` and ``retryable``
    (the workers failed, not the recording: analysed again by the next batch). A recording is
    unique by ``(content_hash, settings_hash)``: that is what makes a batch
    idempotent.
``channel_results``
    One row per analysed channel (wheel) of a recording: wheel position, speed,
    ``status`` (``judged`` / ``not_judged``) with ``status_reason`` (schema 3),
    whether a polygon was found, the worst severity. A round wheel has a row
    here and none in ``findings``; a channel that was not judged (a dead
    sensor) has ``polygon_detected`` NULL: it is neither round nor polygonised.
    ``n_excluded_lines`` (schema 4) counts its rows in ``excluded_lines``; it
    is NULL for a channel stored before schema 4, whose excluded lines were not kept.
``findings``
    One row per polygon order found on a channel: order, frequency, amplitude
    (mm), roughness (dB re 1 µm), acceleration (m/s²), severity, confidence.
    Schema 5 adds each amplitude's uncertainty: ``amplitude_uncertainty_db``
    (the calibration's RMS error there), ``amplitude_lo_mm`` / ``amplitude_hi_mm``
    and ``possible_severities`` (comma-separated classes the range reaches);
    NULL on rows stored before. ``recordings.calibration_kind`` (schema 5) is the
    calibration's provenance (``shipped-default``, ``simulated``, ``measured``).
``local_defects`` (schema 10)
    One row per wheel flat (once-per-revolution impact) found on a channel
    (``channels[].local_defects``, :mod:`polywheel.detect.local_defects`): kind,
    length and its range, depth range (mm), wheel angle, impact acceleration and
    estimated force, the grade and the limits exceeded, the named limits,
    confidence, attribution and the other wheels it may be on.
``channel_results.roughness_json`` (schema 9)
    The wheel's one-third-octave roughness spectrum against its limit curve, as
    ``channels[].roughness_spectrum`` of the findings
    (:class:`polywheel.detect.roughness.RoughnessSpectrum`), with its worst band's
    wavelength and exceedance in ``roughness_worst_wavelength_m`` /
    ``roughness_worst_exceedance_db`` (dB over the limit); NULL on older rows and
    on a channel that was not judged.
``findings.attribution``, ``possible_wheels``, ``state`` (schema 11) and ``unresolved_because`` (schema 12)
    Whose polygon a finding is and how firmly (:mod:`polywheel.detect.attribution`): ``"wheel"`` or
    ``"unresolved"`` with the wheels it may be on (comma-separated, this wheel first), ``"confirmed"``
    or ``"tentative"``, and why an unresolved one is so (comma-separated codes of
    :data:`polywheel.detect.findings.UNRESOLVED_REASONS`); NULL on older rows: not known.
``findings.separation_uncertainty_db`` (schema 13)
    The part of ``amplitude_uncertainty_db`` that the cross-talk separation adds (dB; it is
    held there in quadrature with the calibration's); NULL where it adds nothing and on older rows.
``recordings.section`` and ``findings.track_place_reason`` (schema 8)
    The route section (place) a run was recorded on, from a catalog or the file's
    metadata, and the fleet's verdict that a finding is the track's at that section,
    not the wheel's (:mod:`polywheel.fleet.track_place`).
``calibrations`` (schema 7)
    One row per ``fleet calibrate``: the vehicle (a train, or a vehicle type and the
    trains it applies to, ``trains_json``), the calibration document (JSON) and its
    hash, kind, uncertainty, cross-validation error, the measurement file, the fit
    summary and what re-reading the stored amplitudes changed (``reread_json``).
    The newest row naming a train is that train's calibration. Schema 7 also keeps
    each finding's ``line_acceleration_ms2`` (the own part the calibration inverts),
    each channel's ``wheel_radius_m`` and each recording's ``calibration_id`` /
    ``calibration_hash``, so that a new calibration re-reads the stored amplitudes
    without the recordings (:mod:`polywheel.fleet.calibration`).
``excluded_lines`` (schema 4)
    One row per spectral line a channel's analysis saw but did not report as a
    polygon: frequency, order estimate (NULL when none), acceleration (m/s²),
    the stable ``rule`` code that excluded it (``fastener``, ``sideband``, ...;
    ``""`` for an analysis that gave none) and the human ``reason``.
``run_files`` (schema 5)
    One row per file of a recording: a recording is a *car run*, the files of one
    car recorded together and analysed as one multi-channel recording
    (:mod:`polywheel.fleet.runs`); ``recordings.content_hash`` is then the run's
    hash over its files, ``run_key`` the run (``train/car/time``: a new analysis of
    the run with the same settings, e.g. once an unreadable file is readable,
    replaces the old one), ``n_files`` its file count and ``skipped_rules_json``
    the detector's cross-channel rules that could not run for lack of channels.
    Each file row has its path, axle box, content hash and ``status`` (``ok``, or
    ``failed`` with ``error``: the run was analysed without it).

Times are stored as naive UTC datetimes and returned as aware UTC datetimes.
Each migration step runs under the store's write lock
(:func:`polywheel.fleet.store_connection.locked`) and reads the version again
first, so several processes may migrate one store at once.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection, Engine

from polywheel.fleet.store_connection import connection, locked

__all__ = [
    "local_defects_table",
    "SCHEMA_VERSION",
    "MIGRATIONS",
    "metadata",
    "migrate",
    "read_version",
    "check_section",
    "SECTION_CHARS",
    "schema_version_table",
    "runs_table",
    "recordings_table",
    "channel_results_table",
    "findings_table",
    "excluded_lines_table",
    "run_files_table",
    "calibrations_table",
]

log = logging.getLogger("polywheel.fleet.store")

#: Length of ``findings.possible_severities`` ("low,medium,high,critical" and room).
POSSIBLE_SEVERITIES_CHARS = 64
#: Length of a calibration's hash (``sha256:<hex>``).
CALIBRATION_HASH_CHARS = 80
#: Longest route section label (``recordings.section``, schema 8).
SECTION_CHARS = 128

metadata = sa.MetaData()
#: The version-1 tables, created by migration 1 exactly as they were (later migrations alter them).
_metadata_v1 = sa.MetaData()


#: The schema-9 columns of ``channel_results``: the roughness spectrum (JSON) and its worst band.
_ROUGHNESS_COLUMNS: tuple[tuple[str, Any], ...] = (
    ("roughness_json", sa.Text),
    ("roughness_worst_wavelength_m", sa.Float),
    ("roughness_worst_exceedance_db", sa.Float),
)


def _id_column() -> sa.Column:
    """The integer primary key every table has."""
    return sa.Column("id", sa.Integer, primary_key=True, autoincrement=True)


def _child_key(name: str, parent: str) -> sa.Column:
    """A row's key to the ``parent`` table row it belongs to (deleted with it)."""
    return sa.Column(name, sa.Integer, sa.ForeignKey(f"{parent}.id", ondelete="CASCADE"), nullable=False)



def _define_tables(md: sa.MetaData, *, version: int) -> tuple[sa.Table, ...]:
    """The five base tables of schema ``version`` (1, 3, 4, 5, 6, 7, 8, 9, 11 or 12) on ``md``.

    ``excluded_lines`` (schema 4) is defined on its own, on :data:`metadata` only.
    """
    current = version >= 3
    run_extra: list[sa.schema.SchemaItem] = (
        [sa.Column("pid", sa.Integer), sa.Column("heartbeat_at", sa.DateTime)] if current else []
    )
    channel_extra: list[sa.schema.SchemaItem] = (
        [
            sa.Column("status", sa.String(16), nullable=False, server_default="judged"),
            sa.Column("status_reason", sa.Text),
        ]
        if current
        else []
    )
    finding_extra: list[sa.schema.SchemaItem] = []
    recording_extra: list[sa.schema.SchemaItem] = []
    if version >= 5:
        finding_extra = [
            sa.Column("amplitude_uncertainty_db", sa.Float),
            sa.Column("amplitude_lo_mm", sa.Float),
            sa.Column("amplitude_hi_mm", sa.Float),
            sa.Column("possible_severities", sa.String(POSSIBLE_SEVERITIES_CHARS)),
        ]
        recording_extra = [sa.Column("calibration_kind", sa.String(32))]
    if version >= 4:
        channel_extra.append(sa.Column("n_excluded_lines", sa.Integer))
    if version >= 6:
        recording_extra += [
            sa.Column("run_key", sa.String(255)),
            sa.Column("n_files", sa.Integer),
            sa.Column("skipped_rules_json", sa.Text),
        ]
    if version >= 7:
        finding_extra.append(sa.Column("line_acceleration_ms2", sa.Float))
        channel_extra.append(sa.Column("wheel_radius_m", sa.Float))
        recording_extra += [
            sa.Column("calibration_id", sa.Integer),
            sa.Column("calibration_hash", sa.String(CALIBRATION_HASH_CHARS)),
        ]
    if version >= 8:
        recording_extra.append(sa.Column("section", sa.String(SECTION_CHARS)))
        finding_extra.append(sa.Column("track_place_reason", sa.Text))
    if version >= 9:
        channel_extra += [sa.Column(name, kind) for name, kind in _ROUGHNESS_COLUMNS]
    if version >= 11:
        finding_extra += [
            sa.Column("attribution", sa.String(16)),
            sa.Column("possible_wheels", sa.String(POSSIBLE_SEVERITIES_CHARS)),
            sa.Column("state", sa.String(16)),
        ]
    if version >= 12:
        finding_extra.append(sa.Column("unresolved_because", sa.Text))
    if version >= 13:
        finding_extra.append(sa.Column("separation_uncertainty_db", sa.Float))
    schema_version = sa.Table(
        "schema_version",
        md,
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("version", sa.Integer, nullable=False),
        sa.Column("migrated_at", sa.DateTime, nullable=False),
    )
    runs = sa.Table(
        "runs",
        md,
        _id_column(),
        sa.Column("started_at", sa.DateTime, nullable=False),
        sa.Column("finished_at", sa.DateTime),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("settings_json", sa.Text, nullable=False),
        sa.Column("settings_hash", sa.String(64), nullable=False),
        sa.Column("polywheel_version", sa.String(32), nullable=False),
        sa.Column("engine", sa.String(64), nullable=False),
        sa.Column("workers", sa.Integer),
        sa.Column("n_total", sa.Integer, nullable=False, default=0),
        sa.Column("n_done", sa.Integer, nullable=False, default=0),
        sa.Column("n_skipped", sa.Integer, nullable=False, default=0),
        sa.Column("n_failed", sa.Integer, nullable=False, default=0),
        sa.Column("host", sa.String(255)),
        *run_extra,
    )
    recordings = sa.Table(
        "recordings",
        md,
        _id_column(),
        sa.Column("content_hash", sa.String(80), nullable=False),
        sa.Column("settings_hash", sa.String(64), nullable=False),
        sa.Column("source", sa.Text, nullable=False),
        sa.Column("recorded_at", sa.DateTime),
        sa.Column("train", sa.String(128)),
        sa.Column("car", sa.String(64)),
        sa.Column("wheel", sa.String(16)),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("error", sa.Text),
        sa.Column("retryable", sa.Boolean, nullable=False, default=False),
        sa.Column("run_id", sa.Integer, sa.ForeignKey("runs.id"), nullable=False),
        sa.Column("analysed_at", sa.DateTime, nullable=False),
        sa.Column("n_channels", sa.Integer, nullable=False, default=0),
        *recording_extra,
        sa.UniqueConstraint("content_hash", "settings_hash", name="uq_recordings_hash_settings"),
    )
    channel_results = sa.Table(
        "channel_results",
        md,
        _id_column(),
        _child_key("recording_id", "recordings"),
        sa.Column("channel", sa.String(128), nullable=False),
        sa.Column("wheel_position", sa.String(16)),
        sa.Column("speed_kmh", sa.Float),
        # NULL (schema 3) for a channel that was not judged: neither round nor polygonised.
        sa.Column("polygon_detected", sa.Boolean, nullable=current),
        sa.Column("worst_severity", sa.String(16)),
        *channel_extra,
        sa.UniqueConstraint("recording_id", "channel", name="uq_channel_results_recording_channel"),
    )
    findings = sa.Table(
        "findings",
        md,
        _id_column(),
        _child_key("recording_id", "recordings"),
        _child_key("channel_result_id", "channel_results"),
        sa.Column("harmonic_order", sa.Integer, nullable=False),
        sa.Column("frequency_hz", sa.Float, nullable=False),
        sa.Column("amplitude_mm", sa.Float, nullable=False),
        sa.Column("roughness_db", sa.Float, nullable=False),
        sa.Column("acceleration_ms2", sa.Float, nullable=False),
        sa.Column("severity", sa.String(16), nullable=False),
        sa.Column("confidence", sa.Float),
        *finding_extra,
    )
    return schema_version, runs, recordings, channel_results, findings


(
    schema_version_table,
    runs_table,
    recordings_table,
    channel_results_table,
    findings_table,
) = _define_tables(metadata, version=13)
_V1_TABLES = _define_tables(_metadata_v1, version=1)
#: The version-3 tables (migration 3 rebuilds ``channel_results`` on SQLite as schema 3 had it).
_V3_TABLES = _define_tables(sa.MetaData(), version=3)

#: Length of ``excluded_lines.rule`` (the detector's codes are short words).
RULE_CODE_CHARS = 32

excluded_lines_table = sa.Table(
    "excluded_lines",
    metadata,
    _id_column(),
    _child_key("channel_result_id", "channel_results"),
    sa.Column("frequency_hz", sa.Float, nullable=False),
    sa.Column("order_estimate", sa.Float),
    sa.Column("acceleration_ms2", sa.Float, nullable=False),
    sa.Column("rule", sa.String(RULE_CODE_CHARS), nullable=False, server_default=""),
    sa.Column("reason", sa.Text, nullable=False),
    sa.Index("ix_excluded_lines_channel_result", "channel_result_id"),
    sa.Index("ix_excluded_lines_rule", "rule"),
)


#: Once-per-revolution impacts (wheel flats) found on a channel (schema 10): one row per
#: ``channels[].local_defects`` entry of the analysis (:mod:`polywheel.detect.local_defects`).
local_defects_table = sa.Table(
    "local_defects",
    metadata,
    _id_column(),
    _child_key("channel_result_id", "channel_results"),
    sa.Column("kind", sa.String(16), nullable=False),
    sa.Column("length_mm", sa.Float),
    sa.Column("length_lo_mm", sa.Float),
    sa.Column("length_hi_mm", sa.Float),
    sa.Column("depth_lo_mm", sa.Float),
    sa.Column("depth_hi_mm", sa.Float),
    sa.Column("angle_deg", sa.Float, nullable=False),
    sa.Column("impact_ms2", sa.Float, nullable=False),
    sa.Column("impact_force_kn", sa.Float),
    sa.Column("severity", sa.String(16), nullable=False),
    sa.Column("exceeded", sa.Text, nullable=False, server_default=""),
    sa.Column("limits", sa.Text, nullable=False, server_default=""),
    sa.Column("confidence", sa.Float, nullable=False),
    sa.Column("attribution", sa.String(16), nullable=False, server_default="this_wheel"),
    sa.Column("possible_wheels", sa.Text, nullable=False, server_default=""),
    sa.Index("ix_local_defects_channel_result", "channel_result_id"),
)

#: The files a recording (a car run) was made of (schema 5): path, axle box, content hash, and
#: whether the file could be used (``status`` ``ok`` / ``failed`` with ``error``).
run_files_table = sa.Table(
    "run_files",
    metadata,
    _id_column(),
    _child_key("recording_id", "recordings"),
    sa.Column("path", sa.Text, nullable=False),
    sa.Column("wheel", sa.String(16)),
    sa.Column("content_hash", sa.String(80)),
    sa.Column("status", sa.String(16), nullable=False),
    sa.Column("error", sa.Text),
    sa.Index("ix_run_files_recording", "recording_id"),
)

#: The calibrations the store keeps (schema 7): one row per ``fleet calibrate``; the newest row
#: naming a train is that train's calibration (:meth:`Store.calibration_for`).
calibrations_table = sa.Table(
    "calibrations",
    metadata,
    _id_column(),
    sa.Column("vehicle", sa.String(128), nullable=False),
    sa.Column("trains_json", sa.Text, nullable=False),
    sa.Column("calibration_json", sa.Text, nullable=False),
    sa.Column("calibration_hash", sa.String(CALIBRATION_HASH_CHARS), nullable=False),
    sa.Column("kind", sa.String(32), nullable=False),
    sa.Column("uncertainty_db", sa.Float),
    sa.Column("cv_error_db", sa.Float),
    sa.Column("source", sa.Text),
    sa.Column("n_pairs", sa.Integer),
    sa.Column("fit_json", sa.Text),
    sa.Column("reread_json", sa.Text),
    sa.Column("created_at", sa.DateTime, nullable=False),
    sa.Index("ix_calibrations_vehicle", "vehicle"),
)

# Added by migration 2 (indexes for the history queries); plain DDL, valid on SQLite and PostgreSQL,
# kept off the Table objects so that migration 1 creates the version-1 schema exactly.
_INDEXES = (
    ("ix_recordings_wheel", "recordings", "train, car"),
    ("ix_recordings_recorded_at", "recordings", "recorded_at"),
    ("ix_channel_results_recording", "channel_results", "recording_id"),
    ("ix_findings_channel_result", "findings", "channel_result_id"),
)


def _now() -> datetime:
    return datetime.now(UTC).replace(tzinfo=None)


def _to_db_time(value: datetime | None) -> datetime | None:
    if value is None:
        return None
    if value.tzinfo is not None:
        value = value.astimezone(UTC).replace(tzinfo=None)
    return value


def _from_db_time(value: datetime | None) -> datetime | None:
    if value is None:
        return None
    return value.replace(tzinfo=UTC)


def _iso(value: Any) -> Any:
    """A stored time (naive UTC) as ISO text; other values as they are."""
    return value.replace(tzinfo=UTC).isoformat() if isinstance(value, datetime) else value


def check_section(value: Any, *, what: str = "section") -> str | None:
    """``value`` as a route section label (``None`` when empty or not given).

    Raises
    ------
    ValueError
        If it is not text, longer than :data:`SECTION_CHARS` characters or holds a
        control character (the message names ``what`` and quotes a short excerpt).
    """
    from polywheel.fleet._files import short_repr

    if value is None:
        return None
    if not isinstance(value, str):
        raise ValueError(f"{what} must be text, was {type(value).__name__}")
    text = value.strip()
    if not text:
        return None
    if len(text) > SECTION_CHARS:
        raise ValueError(
            f"{what} must be a route section label of at most {SECTION_CHARS} characters, "
            f"was {len(text)} characters ({short_repr(text)})"
        )
    if not text.isprintable():
        raise ValueError(f"{what} must be printable text, was {short_repr(text)}")
    return text


# -- migrations --------------------------------------------------------------
def _migration_1(conn: Connection) -> None:
    """Base tables: runs, recordings, channel_results, findings."""
    for table in _V1_TABLES[1:]:
        table.create(conn, checkfirst=True)


def _migration_2(conn: Connection) -> None:
    """Indexes for the per-wheel history queries."""
    for name, table, columns in _INDEXES:
        conn.execute(sa.text(f"CREATE INDEX IF NOT EXISTS {name} ON {table} ({columns})"))


def _migration_3(conn: Connection) -> None:
    """A channel's status (judged / not judged and why; ``polygon_detected`` NULL when not
    judged) and the coordinator's pid and heartbeat on ``runs`` (stale runs are marked aborted)."""
    dialect = conn.dialect
    datetime_type = sa.DateTime().compile(dialect=dialect)
    conn.execute(sa.text("ALTER TABLE runs ADD COLUMN pid INTEGER"))
    conn.execute(sa.text(f"ALTER TABLE runs ADD COLUMN heartbeat_at {datetime_type}"))
    if dialect.name != "sqlite":
        conn.execute(
            sa.text(
                "ALTER TABLE channel_results ADD COLUMN status VARCHAR(16) NOT NULL DEFAULT 'judged'"
            )
        )
        conn.execute(sa.text("ALTER TABLE channel_results ADD COLUMN status_reason TEXT"))
        conn.execute(sa.text("ALTER TABLE channel_results ALTER COLUMN polygon_detected DROP NOT NULL"))
        return
    # SQLite cannot drop a NOT NULL: rebuild the table (foreign keys are off during migrations,
    # see _locked, so dropping the old table does not cascade into findings).
    ddl = str(sa.schema.CreateTable(_V3_TABLES[3]).compile(dialect=dialect)).strip()
    prefix = "CREATE TABLE channel_results "
    if not ddl.startswith(prefix):  # pragma: no cover - SQLAlchemy's DDL layout
        raise RuntimeError(f"unexpected DDL for channel_results: {ddl[:60]!r}")
    conn.execute(sa.text("CREATE TABLE _channel_results_v3 " + ddl[len(prefix) :]))
    columns = "id, recording_id, channel, wheel_position, speed_kmh, polygon_detected, worst_severity"
    conn.execute(
        sa.text(
            f"INSERT INTO _channel_results_v3 ({columns}, status, status_reason) "
            f"SELECT {columns}, 'judged', NULL FROM channel_results"
        )
    )
    conn.execute(sa.text("DROP TABLE channel_results"))
    conn.execute(sa.text("ALTER TABLE _channel_results_v3 RENAME TO channel_results"))
    for name, table, cols in _INDEXES:
        if table == "channel_results":
            conn.execute(sa.text(f"CREATE INDEX IF NOT EXISTS {name} ON {table} ({cols})"))
    problems = conn.execute(sa.text("PRAGMA foreign_key_check")).all()
    if problems:  # pragma: no cover - the copy keeps every id
        raise RuntimeError(f"migration 3 broke {len(problems)} foreign key(s)")


def _migration_4(conn: Connection) -> None:
    """The excluded lines of each channel with their rule code (``excluded_lines``, indexed by
    channel and by rule), and ``channel_results.n_excluded_lines`` (NULL on older rows: not kept)."""
    conn.execute(sa.text("ALTER TABLE channel_results ADD COLUMN n_excluded_lines INTEGER"))
    excluded_lines_table.create(conn, checkfirst=True)


def _migration_5(conn: Connection) -> None:
    """Each amplitude's uncertainty on ``findings`` (RMS dB, mm range, the classes it reaches) and
    the calibration's provenance on ``recordings`` (NULL on older rows: not known)."""
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN amplitude_uncertainty_db FLOAT"))
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN amplitude_lo_mm FLOAT"))
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN amplitude_hi_mm FLOAT"))
    conn.execute(sa.text(f"ALTER TABLE findings ADD COLUMN possible_severities VARCHAR({POSSIBLE_SEVERITIES_CHARS})"))
    conn.execute(sa.text("ALTER TABLE recordings ADD COLUMN calibration_kind VARCHAR(32)"))


def _migration_6(conn: Connection) -> None:
    """Car runs: a recording is the run of one car's files; ``recordings.run_key`` (train/car/time:
    a later analysis of the same run with the same settings replaces it), ``n_files``,
    ``skipped_rules_json`` (the detector's rules that could not run for lack of channels) and
    ``run_files`` (which files made the run, and those that could not be read)."""
    conn.execute(sa.text("ALTER TABLE recordings ADD COLUMN run_key VARCHAR(255)"))
    conn.execute(sa.text("ALTER TABLE recordings ADD COLUMN n_files INTEGER"))
    conn.execute(sa.text("ALTER TABLE recordings ADD COLUMN skipped_rules_json TEXT"))
    conn.execute(sa.text("CREATE INDEX IF NOT EXISTS ix_recordings_run_key ON recordings (run_key)"))
    run_files_table.create(conn, checkfirst=True)


def _migration_7(conn: Connection) -> None:
    """Re-reading amplitudes without the recordings: each finding's line acceleration
    (``findings.line_acceleration_ms2``, m/s², the own part the calibration inverts), the wheel's
    radius (``channel_results.wheel_radius_m``), the calibration a recording was read with
    (``recordings.calibration_id`` / ``calibration_hash``) and the ``calibrations`` table (NULL on
    older rows: their line acceleration is unknown, they cannot be re-read)."""
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN line_acceleration_ms2 FLOAT"))
    conn.execute(sa.text("ALTER TABLE channel_results ADD COLUMN wheel_radius_m FLOAT"))
    conn.execute(sa.text("ALTER TABLE recordings ADD COLUMN calibration_id INTEGER"))
    conn.execute(sa.text(f"ALTER TABLE recordings ADD COLUMN calibration_hash VARCHAR({CALIBRATION_HASH_CHARS})"))
    calibrations_table.create(conn, checkfirst=True)


def _migration_8(conn: Connection) -> None:
    """The place of a run and the fleet's verdict on a finding: ``recordings.section`` (the route
    section / location the run was recorded on, NULL: not known) and ``findings.track_place_reason``
    (set by :mod:`polywheel.fleet.track_place` when the finding is the track's at that place, not
    the wheel's; NULL on every older row: not judged so)."""
    conn.execute(sa.text(f"ALTER TABLE recordings ADD COLUMN section VARCHAR({SECTION_CHARS})"))
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN track_place_reason TEXT"))


def _migration_9(conn: Connection) -> None:
    """Each channel's roughness spectrum: ``channel_results.roughness_json`` and its worst band
    (``roughness_worst_wavelength_m``, ``roughness_worst_exceedance_db``; NULL on older rows)."""
    for name, kind in _ROUGHNESS_COLUMNS:
        conn.execute(sa.text(f"ALTER TABLE channel_results ADD COLUMN {name} {kind().compile(dialect=conn.dialect)}"))


def _migration_10(conn: Connection) -> None:
    """The wheel flats (once-per-revolution impacts) of each channel: ``local_defects``."""
    local_defects_table.create(conn, checkfirst=True)


def _migration_11(conn: Connection) -> None:
    """Whose polygon a finding is and how firmly (:mod:`polywheel.detect.attribution`):
    ``findings.attribution`` ("wheel" / "unresolved"), ``possible_wheels`` (comma-separated, this
    wheel first) and ``state`` ("confirmed" / "tentative"); NULL on older rows: not attributed."""
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN attribution VARCHAR(16)"))
    conn.execute(sa.text(f"ALTER TABLE findings ADD COLUMN possible_wheels VARCHAR({POSSIBLE_SEVERITIES_CHARS})"))
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN state VARCHAR(16)"))


def _migration_13(conn: Connection) -> None:
    """The cross-talk separation's part of an amplitude's uncertainty: ``findings.separation_uncertainty_db``
    (dB; NULL where it adds nothing, and on older rows: not known), kept apart so that a new
    calibration re-reads the calibration's part and keeps this one."""
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN separation_uncertainty_db FLOAT"))


def _migration_12(conn: Connection) -> None:
    """Why an unresolved finding is so: ``findings.unresolved_because`` (comma-separated codes of
    :data:`polywheel.detect.findings.UNRESOLVED_REASONS`, in that order; NULL on older rows: not known)."""
    conn.execute(sa.text("ALTER TABLE findings ADD COLUMN unresolved_because TEXT"))


#: Schema migrations in order; migration ``i`` (1-based) brings a store from version ``i-1`` to ``i``.
MIGRATIONS: tuple[Callable[[Connection], None], ...] = (
    _migration_1,
    _migration_2,
    _migration_3,
    _migration_4,
    _migration_5,
    _migration_6,
    _migration_7,
    _migration_8,
    _migration_9,
    _migration_10,
    _migration_11,
    _migration_12,
    _migration_13,
)
#: The schema version this code writes.
SCHEMA_VERSION = len(MIGRATIONS)


def read_version(engine: Engine | Connection) -> int:
    """The schema version of the database (0 when it has no ``schema_version`` table)."""
    inspector = sa.inspect(engine)
    if not inspector.has_table("schema_version"):
        return 0
    with connection(engine) as conn:
        value = conn.execute(sa.select(sa.func.max(schema_version_table.c.version))).scalar()
    return int(value or 0)


def migrate(engine: Engine, *, target: int = SCHEMA_VERSION) -> int:
    """Apply the migrations the database lacks, up to ``target``; return the new version.

    Safe when several processes create or migrate the same store at once: each
    step runs under the store's write lock (:func:`polywheel.fleet.store_connection.locked`) and reads the
    version again first, so a step another process applied is not applied twice.

    Raises
    ------
    ValueError
        If the database is newer than this code, or ``target`` is out of range.
    """
    if not 0 <= target <= SCHEMA_VERSION:
        raise ValueError(f"target schema version must be 0-{SCHEMA_VERSION}, was {target!r}")
    while True:
        with locked(engine) as conn:
            schema_version_table.create(conn, checkfirst=True)
            current = read_version(conn)
            if current > SCHEMA_VERSION:
                raise ValueError(
                    f"store {engine.url.render_as_string(hide_password=True)} has schema version "
                    f"{current}, newer than this polywheel's {SCHEMA_VERSION}: upgrade polywheel"
                )
            if current >= target:
                return current
            MIGRATIONS[current](conn)
            conn.execute(schema_version_table.delete())
            conn.execute(
                schema_version_table.insert().values(id=1, version=current + 1, migrated_at=_now())
            )
        log.info("store migrated to schema version %d", current + 1)
