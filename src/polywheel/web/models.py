"""Response models of the JSON API (they are what the OpenAPI document shows)."""

from __future__ import annotations

from pydantic import BaseModel, Field

__all__ = [
    "Wheel",
    "WheelDetail",
    "OrderHistory",
    "Point",
    "FitLine",
    "ClassThreshold",
    "RecordingEntry",
    "Run",
    "RunFailure",
    "Fleet",
    "RecordingReport",
    "StoredChannel",
    "StoredOrder",
    "ExcludedLine",
    "RunFile",
    "FlatSighting",
    "WheelFlats",
    "StoredFlat",
]


class Wheel(BaseModel):
    """One wheel and its worst polygon order (the one that reaches the threshold first)."""

    wheel: str = Field(description="Wheel id TRAIN/CAR/POSITION ('-' for an unknown car).")
    train: str
    car: str | None
    position: str
    status: str = Field(description="'judged' or 'not_judged' (the latest analysed recording).")
    status_reason: str | None
    severity: str | None = Field(
        description="Worst class in the latest analysed recording ('none': no polygon)."
    )
    worst_order: int | None
    amplitude_mm: float | None = Field(description="Latest measured amplitude of the worst order.")
    roughness_db: float | None = Field(description="Latest measured level, dB re 1 µm.")
    fitted_amplitude_mm: float | None = Field(
        description="Level of the fitted trend at the last recording."
    )
    trend: str = Field(
        description="'crossed', 'predicted', 'not growing', 'insufficient data', 'round', 'not judged' (no working sensor in any recording) or 'no data'."
    )
    rate_mm_per_day: float | None
    rate_se_mm_per_day: float | None = Field(description="Standard error of the growth rate.")
    predicted_crossing: str | None = Field(description="ISO time the trend crosses the threshold.")
    crossing_early: str | None
    crossing_late: str | None
    days_to_threshold: float | None = Field(
        description="Days from the latest recording in the store to the crossing (<= 0: crossed)."
    )
    n_points: int
    n_recordings: int
    n_failed: int
    last_recording: str | None
    last_recording_id: int | None


class Point(BaseModel):
    time: str
    amplitude_mm: float
    roughness_db: float
    severity: str


class FitLine(BaseModel):
    time: list[str]
    amplitude_mm: list[float]


class OrderHistory(BaseModel):
    """One polygon order of a wheel: every measured point, the fitted trend, the forecast."""

    order: int
    points: list[Point]
    n_not_detected: int
    rate_mm_per_day: float | None
    rate_se_mm_per_day: float | None
    current_amplitude_mm: float | None
    threshold_db: float
    threshold_mm: float
    status: str
    predicted_crossing: str | None
    crossing_early: str | None
    crossing_late: str | None
    fit_line: FitLine | None
    state: str = Field(default="confirmed", description="Pooled over runs: 'confirmed' when most runs that "
                       "found the order stated it firmly (this wheel's, not tentative), else 'tentative'.")
    n_confirmed_runs: int | None = None
    n_tentative_runs: int | None = None


class ClassThreshold(BaseModel):
    db: float
    mm: float


class RecordingEntry(BaseModel):
    recording_id: int
    recorded_at: str | None
    channel: str | None
    status: str = Field(description="'analysed', 'failed' or 'not judged'.")
    message: str | None = Field(
        description="The error of a failed one, the reason of a not judged one."
    )
    speed_kmh: float | None
    worst_severity: str | None
    report_url: str | None = Field(
        description="The recording's page: what fleet analyze stored for it."
    )


class StoredFlat(BaseModel):
    """One wheel flat (once-per-revolution impact) as ``fleet analyze`` stored it."""

    recording_id: int
    recorded_at: str | None
    kind: str = Field(description="'flat', 'spall' or 'local' (length not told).")
    length_mm: float | None
    length_range_mm: list[float] | None = Field(description="[low, high] (mm), or null.")
    depth_range_mm: list[float] | None
    angle_deg: float = Field(description="Where on the wheel the impact is (deg).")
    impact_ms2: float
    impact_force_kn: float | None = Field(description="Estimated impact force (kN), or null.")
    severity: str = Field(description="'ok', 'monitor' or 'condemn' against the named limits.")
    exceeded: str
    limits: str
    confidence: float | None
    attribution: str
    possible_wheels: str


class FlatSighting(StoredFlat):
    length_change_mm: float | None = Field(description="Since the sighting before (null on the first).")
    impact_change_ms2: float | None


class WheelFlats(BaseModel):
    """A wheel's flat across its recordings: the alarm on first sight, the latest grade, its growth."""

    wheel: str
    first_seen: str | None
    last_seen: str | None
    new: bool = Field(description="First seen in the wheel's latest recording with a flat: the alarm.")
    severity: str
    exceeded: str
    limits: str
    length_mm: float | None
    length_range_mm: list[float] | None
    angle_deg: float
    impact_ms2: float
    impact_force_kn: float | None
    growth_mm: float | None = Field(description="Latest minus first length (null with one sighting).")
    impact_growth_ms2: float | None
    n_sightings: int
    sightings: list[FlatSighting]


class WheelDetail(Wheel):
    threshold_db: float
    class_thresholds: dict[str, ClassThreshold]
    orders: list[OrderHistory]
    recordings: list[RecordingEntry]
    flats: WheelFlats | None = Field(None, description="The wheel's flats, or null without one.")


class RunFailure(BaseModel):
    recording_id: int
    source: str
    error: str | None
    retryable: bool


class Run(BaseModel):
    id: int
    status: str
    started_at: str | None
    finished_at: str | None
    engine: str
    workers: int | None
    host: str | None
    polywheel_version: str
    settings_hash: str
    n_total: int
    n_done: int
    n_skipped: int
    n_failed: int
    failures: list[RunFailure]


class Fleet(BaseModel):
    """Counts per class and the reference time of the fleet page."""

    now: str | None
    threshold_db: float
    n_wheels: int
    counts: dict[str, int]


class StoredOrder(BaseModel):
    """One polygon order found in a channel, as ``fleet analyze`` stored it."""

    order: int
    frequency_hz: float | None
    amplitude_mm: float | None
    amplitude_range_mm: list[float] | None = Field(description="[low, high] (mm), or null.")
    roughness_db: float | None = Field(description="Level, dB re 1 µm.")
    amplitude_uncertainty_db: float | None
    acceleration_ms2: float | None
    severity: str
    possible_severities: list[str]
    track_place_reason: str | None = Field(
        description="Set when the fleet found the line to be the track's, not the wheel's."
    )
    confidence: float | None = Field(default=None, description="Probability that it is this wheel's polygon.")
    attribution: str | None = Field(
        default=None, description="'wheel' or 'unresolved' (null: stored before attribution, not attributed)."
    )
    possible_wheels: list[str] = Field(
        default_factory=list, description="When unresolved: the wheels whose polygon it may be, this wheel first."
    )
    state: str | None = Field(default=None, description="'confirmed' or 'tentative' (near the threshold).")
    unresolved_because: list[str] = Field(
        default_factory=list,
        description="When unresolved: why, as codes (both_rails, rail, partner_copy, ...; empty: stored before "
        "the reasons were kept).",
    )
    unresolved_words: str = Field(default="", description="The same reasons in words, as the reports say them.")


class ExcludedLine(BaseModel):
    frequency_hz: float | None
    order_estimate: float | None
    acceleration_ms2: float | None
    rule: str
    reason: str


class StoredChannel(BaseModel):
    channel: str
    wheel_position: str | None
    wheel: str | None
    speed_kmh: float | None
    wheel_radius_m: float | None
    status: str = Field(description="'judged' or 'not_judged'.")
    status_reason: str | None
    polygon_detected: bool | None
    worst_severity: str | None
    orders: list[StoredOrder]
    excluded_lines: list[ExcludedLine]
    local_defects: list[StoredFlat] = Field(default_factory=list, description="Wheel flats found on the channel.")


class RunFile(BaseModel):
    path: str
    wheel: str | None
    status: str
    error: str | None


class RecordingReport(BaseModel):
    """Everything the store holds about one recording (nothing is analysed again)."""

    recording_id: int
    source: str
    recorded_at: str | None
    train: str | None
    car: str | None
    wheel: str | None
    status: str = Field(description="'ok' or 'failed'.")
    error: str | None
    run_id: int
    run_status: str | None
    polywheel_version: str | None
    analysed_at: str | None
    settings_hash: str
    content_hash: str
    calibration_kind: str | None
    section: str | None
    skipped_rules: dict[str, str]
    files: list[RunFile]
    channels: list[StoredChannel]
