"""Settings of the detector: :class:`AnalysisConfig`.

One frozen dataclass holds every knob of :func:`polywheel.detect.analyze`.
It is built from defaults, a TOML table (``[analysis]`` of a config file, via
:meth:`AnalysisConfig.from_dict`) or keyword arguments, and it is written into
every :class:`~polywheel.detect.Findings` (``settings``) so a result always
says how it was obtained.

Where each setting is declared. The pipeline's own stages (lines, speed,
preprocess, geometry, track, severity, pictures) are fields of this class,
each made with :func:`_stage` (its table, its name in the table, its check).
The exclusion rules own theirs: each rule module's ``Settings`` dataclass
(:mod:`polywheel.detect.rules`), whose fields are added to this class by
:func:`_with_rule_settings` under their flat names (``crosstalk_margin``).
Everything else is derived from those declarations: :data:`SECTIONS` (the
nested TOML tables ``[analysis.lines]``, ``[analysis.rules.crosstalk]``), the
flat keys of files and ``POLYWHEEL_ANALYSIS__<KEY>`` variables, validation,
and the per-stage views ``cfg.lines.max_order``, ``cfg.rules.crosstalk.margin``
(:meth:`AnalysisConfig.section_config`; a rule's view is its ``Settings``).
Two names differ from the section's: the ``preprocess`` section is
``cfg.preprocessing`` (``cfg.preprocess`` stays the method's name) and
``cfg.geometry`` is the geometry *in force*, ``None`` fields filled from
:mod:`polywheel.params` (``section_config("geometry")`` keeps the ``None``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

from polywheel._checks import positive
from polywheel._settings import (
    SettingSpec,
    at_least,
    in_interval,
    increasing_levels,
    non_negative_number,
    one_of,
    optional,
    positive_number,
    settings_fields,
    validate_settings,
)
from polywheel.detect.rules import rule_settings_types
from polywheel.detect.rules.resonance import DEFAULT_RESONANCES_HZ
from polywheel.detect.severity import DEFAULT_SEVERITY_THRESHOLDS_DB
from polywheel.params import TrackParams, VehicleParams

__all__ = [
    "AnalysisConfig",
    "GeometryConfig",
    "SECTIONS",
    "GEOMETRY_FIELDS",
    "DEFAULT_SEVERITY_THRESHOLDS_DB",
    "DEFAULT_RESONANCES_HZ",
    "DEFAULT_MIN_POLYGON_WAVELENGTH_M",
    "max_order_for_wavelength",
]

#: Shortest polygon wavelength searched by default (m): field statistics of 30,500 high-speed
#: wheels (SWJTU 2011-2020) put dominant polygons at wavelengths 90-288 mm (orders 10-30 on
#: their wheels), and orders up to ~35 are seen in service: order 35 on a worn 0.43 m wheel is
#: 77 mm, so 75 mm reaches it (order 37 there, 39 on a new 0.46 m wheel, 34 on a 0.40 m metro wheel).
DEFAULT_MIN_POLYGON_WAVELENGTH_M = 0.075
#: The derived order range stops here: the shipped calibration's highest order (beyond it an
#: amplitude would be extrapolated). An explicit ``max_order`` is not capped.
DEFAULT_MAX_ORDER_CAP = 40
#: Default relative uncertainty of the rolling radius given: +-2.8 mm on 0.46 m. Wheels of one car
#: are turned and wear to sizes a few millimetres apart while a file often states one nominal
#: radius; on three generator families with wheels 5 mm apart and the nominal radius given, the
#: worst family's held-out F1 of lines stated "wheel" is 0.85 with the radii taken as exact and
#: 0.91 with it, and at equal radii no collected line changed
#: (``benchmarks/history/2026-12-24-pool9.md``). 0 takes the radii as exact.
RADIUS_UNCERTAINTY = 0.006


def max_order_for_wavelength(radius_m: float, wavelength_m: float) -> int:
    """Highest order whose wavelength ``2 pi R / n`` is not shorter than ``wavelength_m``, rounded up.

    ``ceil(2 pi R / wavelength_m)``: the order range reaches the wavelength itself.

    Examples
    --------
    >>> max_order_for_wavelength(0.46, 0.080)  # 2 pi 0.46 / 0.08 = 36.1
    37
    >>> max_order_for_wavelength(0.42, 0.080)  # a metro wheel: fewer orders for the same wavelength
    33

    Raises
    ------
    ValueError
        If either length is not a finite number > 0.
    """
    positive(radius_m, "radius_m")
    positive(wavelength_m, "wavelength_m")
    # the tiny margin keeps an exact ratio (2 pi R = k lambda) at k, not k + 1 from rounding
    return max(1, int(math.ceil(2.0 * math.pi * radius_m / wavelength_m - 1e-9)))


#: The order of the nested tables (``to_dict``); the rules' tables sit between ``track`` and ``severity``.
_STAGES_BEFORE_RULES = ("lines", "speed", "preprocess", "geometry", "track")
_STAGES_AFTER_RULES = ("severity", "pictures")
_SECTION_KEY = "polywheel_section"
#: Flat settings added after the fleet's settings hash existed: left out of ``to_flat_dict`` while ``None``.
OPTIONAL_FLAT_SETTINGS: tuple[str, ...] = ("limit_curve",)

#: Geometry settings taken from the recording or :mod:`polywheel.params` unless given.
GEOMETRY_FIELDS = ("wheelbase_m", "bogie_distance_m", "fastener_spacing_m")
_DEFAULT_WHEEL_RADIUS_M = VehicleParams().wheel_radius
_DEFAULT_GEOMETRY: dict[str, float] = {
    "wheelbase_m": 2.0 * VehicleParams().half_wheelbase,
    "bogie_distance_m": 2.0 * VehicleParams().half_bogie_distance,
    "fastener_spacing_m": TrackParams().fastener_spacing,
}


def _stage(section: str | None, leaf: str, default: Any, check: Callable[[Any, str], Any] | None = None) -> Any:
    """A field of one of the pipeline's stages: its table, its name there, its check (see the class docstring)."""
    return field(default=default, metadata={"polywheel_setting": SettingSpec("", check, ""), _SECTION_KEY: (section, leaf)})


class _StageView:
    """``cfg.lines``: one stage's :class:`StageSettings` (section ``path``), read-only."""

    def __init__(self, path: str, doc: str) -> None:
        self.path = path
        self.__doc__ = f"{doc} (section ``{path}``)."

    def __get__(self, config: AnalysisConfig | None, owner: type | None = None) -> Any:
        return self if config is None else config.section_config(self.path)


def _with_rule_settings(cls: type) -> type:
    """Add each rule's ``Settings`` fields to ``cls`` (before ``@dataclass`` reads them) under their flat names."""
    annotations = cls.__dict__.get("__annotations__", {})
    for section, settings_type in rule_settings_types().items():
        for leaf, (f, spec) in settings_fields(settings_type).items():
            if spec.flat in annotations:
                raise TypeError(f"setting {spec.flat!r} of [analysis.{section}] is declared twice")
            annotations[spec.flat] = f.type
            setattr(cls, spec.flat, field(default=f.default, metadata={"polywheel_setting": spec, _SECTION_KEY: (section, leaf)}))
    return cls


def _max_order_tolerance(value: Any, name: str) -> Any:
    positive(value, name)
    if value >= 0.5:
        raise ValueError(f"{name} must be < 0.5 order, was {value!r}")
    return value


def _method_name(value: Any, name: str) -> Any:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a method name, was {value!r}")
    return value


def _curve_name(value: Any, name: str) -> Any:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a curve name or a CSV file's path, was {value!r}")
    return value


_positive, _non_negative = positive_number, non_negative_number
_optional_positive = optional(positive_number)


@dataclass(frozen=True)
class GeometryConfig:
    """Vehicle and track geometry the detector uses (m)."""

    wheelbase_m: float
    bogie_distance_m: float
    fastener_spacing_m: float
    track_period_m: float | None = None


# The section dataclasses: one per entry of SECTIONS, fields named as the section's


@dataclass(frozen=True)
@_with_rule_settings
class AnalysisConfig:
    """Every setting of the polygon detector.

    The settings of the exclusion rules (``fastener_harmonics``, ``min_amplitude_mm``,
    ``crosstalk_margin``, ...) are fields too, declared by each rule's ``Settings``
    (:mod:`polywheel.detect.rules`, the table in ``docs/architecture.md``); their
    descriptions are listed below under "Other Parameters", from those declarations.

    Parameters
    ----------
    max_order : int or None
        Highest harmonic order searched, on every wheel (the seed searched the
        first 25). ``None`` (default): from ``min_polygon_wavelength_m`` and each
        wheel's radius (:meth:`max_order_for`). Either way, orders above the
        record's band (``observable_band``) are not judged.
    min_polygon_wavelength_m : float
        Shortest polygon wavelength searched when ``max_order`` is ``None`` (m):
        the order range is ``ceil(2 pi R / min_polygon_wavelength_m)``, at most
        ``DEFAULT_MAX_ORDER_CAP`` (40, the shipped calibration's highest order): order 39
        on a 0.46 m wheel with the default 0.075 m (see
        ``DEFAULT_MIN_POLYGON_WAVELENGTH_M``).
    line_method : str
        Line extractor (:data:`polywheel.detect.extractors.EXTRACTORS`):
        ``"order-spectrum"`` (default).
    fastener_spacing_m : float or None
        Fastener (sleeper) spacing in m; its passing lines sit at the wheel
        order ``2 pi R / fastener_spacing_m`` and its harmonics. ``None``
        (default): the recording's ``metadata["fastener_spacing_m"]``, else
        :class:`polywheel.params.TrackParams` (0.65 m); a value overrides both.
    track_period_m : float or None
        The track's long period in m (slab length, rail-joint spacing, a
        sleeper spacing distinct from the fastener spacing): its comb of lines
        at the orders ``k 2 pi R / track_period_m`` is excluded by the
        ``track_period`` rule. ``None`` (default): the recording's
        ``metadata["track_period_m"]``, else measured from the record's common
        lines (:mod:`polywheel.detect.geometry.period`), else none.
    speed_from_fastener : bool
        Correct the given speed from the fastener passing line (``v = f l_s``,
        independent of the wheel) when it is clear and within 5 % of where the
        given speed puts it; a warning says by how much. With a given ``fastener_spacing_m``
        (settings or metadata) always; against the default or a measured spacing (the line's
        offset is the track's spacing as much as a speed error) only when the record's strong
        wheel lines sit on integer orders at the corrected speed and not at the given one, else
        the offset is warned and the given speed used.
    speed_profile_from_fastener : bool
        When one constant speed is given but the fastener passing line moves
        between record segments (the train accelerates), analyse with the
        speed profile estimated from that line (``v = f l_s``), with a
        warning. On by default: on a ±15 % ramp with only the mean speed it
        finds 20 of 24 polygons where the mean speed finds none, and at a
        constant speed it never triggers (benchmarks/RESULTS.md). Off: the
        analysis only warns that the speed is not constant.
    speed_uncertainty : float
        Relative uncertainty of the speed (and so of the rotation rate);
        widens the order tolerance proportionally to the order.
    radius_uncertainty : float
        Relative uncertainty of the rolling radius; combined with the speed
        uncertainty in quadrature. Default :data:`RADIUS_UNCERTAINTY` (0.006:
        worn wheels a few millimetres from the radius given); 0 takes the
        radii as exact.
    order_tolerance_bins : float
        Minimum half-width of the order tolerance in order-spectrum bins
        (the resolution part of the tolerance).
    max_order_tolerance : float
        Upper bound on the order tolerance (orders): it must stay well below
        0.5 so that neighbouring orders and the fastener line (≈ 4.45) stay apart.
    detection_snr : float
        A line is a candidate when its amplitude exceeds ``detection_snr``
        times the local noise floor (running median of the order spectrum).
        For Gaussian noise the amplitude of a bin is Rayleigh-distributed and
        ``P(A > c median) = 2 ** -c**2``: 4 gives 1.5e-5 per bin.
    floor_window_orders : float
        Width (orders) of the running-median noise floor.
    preprocess : str
        ``"none"``, ``"line_enhancer"`` (adaptive line enhancer from
        :mod:`polywheel.signal`, used for the pictures) or ``"anc"`` (adaptive
        noise cancellation with ``reference_channel``).
    reference_channel : str or None
        Channel used as the ANC reference.
    tf_picture : bool
        Compute the WVD / EEMD-WVD pictures (for reports and as a second
        persistence estimate). The decision and the amplitude never depend on it.
    tf_max_seconds : float
        Length of the excerpt (s, centred) on which the pictures are computed.
    tf_max_frequency_hz : float
        The signal is low-passed and decimated to twice this before EEMD-WVD.
    tf_n_freq : int
        Frequency bins of the pictures.
    tf_n_times : int
        Time frames of the pictures.
    ensemble_size : int
        EEMD ensemble members for the picture.
    noise_width : float
        EEMD added-noise standard deviation relative to the signal's.
    seed : int
        Seed of every random step (EEMD noise).
    severity_thresholds_db : tuple of 3 floats
        Roughness levels (dB re 1 µm) separating low | medium | high | critical.
    calibration : str or None
        Path of a calibration file; ``None`` uses the shipped default.
    limit_curve : str or None
        The roughness spectrum's limit: a shipped curve's name
        (:data:`polywheel.detect.limit_curves.LIMIT_CURVES`) or a CSV file
        ``wavelength_m,level_db``; ``None``: ISO 3095:2013. Left out of
        :meth:`to_flat_dict` while ``None`` (the fleet's settings hash is unchanged).
    wheelbase_m : float or None
        Axle spacing within a bogie (m); ``None``: the recording's
        ``metadata["wheelbase_m"]``, else :class:`polywheel.params.VehicleParams` (2.5 m). A line seen with the same amplitude on
        both axles of one rail, and the phase lag of a profile passed
        ``wheelbase_m`` later, is track irregularity, not a polygon.
    track_cancellation : bool
        Remove the track irregularity common to the axle boxes of one rail
        before reading the lowest orders (needs wheel positions on at least
        three axles of a rail; see :mod:`polywheel.detect.track_cancel`).
        Not combined with ``preprocess="anc"``.
    bogie_distance_m : float or None
        Distance between the bogie centres (m): with ``wheelbase_m`` the
        nominal axle positions, refined from the data. ``None``: the
        recording's ``metadata["bogie_distance_m"]``, else
        :class:`polywheel.params.VehicleParams` (17.5 m).
    track_coherence : float
        A band of orders is cancelled while the component common to the
        rail's axle boxes holds this fraction of its power.
    track_delay_search_m : float
        How far (m) from the nominal axle positions the delays are searched
        (0: take them as given). 4 m covers bogie distances of 13.5-21.5 m and
        wheelbases of 2-3 m around the defaults.
    track_cancel_max_order : float
        Highest order ever cancelled.
    """

    max_order: int | None = _stage("lines", "max_order", None, optional(at_least(1)))
    min_polygon_wavelength_m: float = _stage("lines", "min_wavelength_m", DEFAULT_MIN_POLYGON_WAVELENGTH_M, _positive)
    line_method: str = _stage("lines", "method", "order-spectrum", _method_name)
    detection_snr: float = _stage("lines", "detection_snr", 4.0, _positive)
    floor_window_orders: float = _stage("lines", "floor_window_orders", 1.5, _positive)
    order_tolerance_bins: float = _stage("lines", "order_tolerance_bins", 1.5, _positive)
    max_order_tolerance: float = _stage("lines", "max_order_tolerance", 0.3, _max_order_tolerance)
    speed_from_fastener: bool = _stage("speed", "from_fastener", True)
    speed_profile_from_fastener: bool = _stage("speed", "profile_from_fastener", True)
    speed_uncertainty: float = _stage("speed", "speed_uncertainty", 0.01, _non_negative)
    radius_uncertainty: float = _stage("speed", "radius_uncertainty", RADIUS_UNCERTAINTY, _non_negative)
    preprocess: str = _stage("preprocess", "method", "none", one_of("none", "line_enhancer", "anc"))
    reference_channel: str | None = _stage("preprocess", "reference_channel", None)
    wheelbase_m: float | None = _stage("geometry", "wheelbase_m", None, _optional_positive)
    bogie_distance_m: float | None = _stage("geometry", "bogie_distance_m", None, _optional_positive)
    fastener_spacing_m: float | None = _stage("geometry", "fastener_spacing_m", None, _optional_positive)
    track_period_m: float | None = _stage("geometry", "track_period_m", None, _optional_positive)
    track_cancellation: bool = _stage("track", "cancellation", True)
    track_coherence: float = _stage("track", "coherence", 0.9, in_interval(0.0, 1.0))
    track_delay_search_m: float = _stage("track", "delay_search_m", 4.0, _non_negative)
    track_cancel_max_order: float = _stage("track", "cancel_max_order", 6.0, _positive)
    severity_thresholds_db: tuple[float, float, float] = _stage(
        "severity", "thresholds_db", DEFAULT_SEVERITY_THRESHOLDS_DB, increasing_levels(3)
    )
    calibration: str | None = _stage("severity", "calibration", None)
    limit_curve: str | None = _stage("severity", "limit_curve", None, optional(_curve_name))
    tf_picture: bool = _stage("pictures", "enabled", True)
    tf_max_seconds: float = _stage("pictures", "max_seconds", 0.5, _positive)
    tf_max_frequency_hz: float = _stage("pictures", "max_frequency_hz", 1250.0, _positive)
    tf_n_freq: int = _stage("pictures", "n_freq", 256, at_least(8))
    tf_n_times: int = _stage("pictures", "n_times", 128, at_least(2))
    ensemble_size: int = _stage("pictures", "ensemble_size", 20, at_least(1))
    noise_width: float = _stage("pictures", "noise_width", 0.2, _non_negative)
    seed: int = _stage(None, "seed", 0, at_least(0))
    lines = _StageView("lines", "Line extraction settings")
    speed = _StageView("speed", "Speed settings")
    preprocessing = _StageView("preprocess", "Preprocessing settings (``preprocess`` is the method's flat name)")
    track = _StageView("track", "Track-irregularity cancellation settings")
    severity = _StageView("severity", "Severity settings")
    pictures = _StageView("pictures", "Picture settings")
    if TYPE_CHECKING:  # the rules' fields, added by _with_rule_settings, are typed Any here
        def __getattr__(self, name: str) -> Any: ...

    def __post_init__(self) -> None:
        validate_settings(self)
        geometry = self.geometry
        if geometry.bogie_distance_m <= geometry.wheelbase_m:
            raise ValueError(
                f"bogie_distance_m ({geometry.bogie_distance_m!r}) must exceed wheelbase_m ({geometry.wheelbase_m!r})"
            )
        if self.preprocess == "anc" and not self.reference_channel:
            raise ValueError("preprocess='anc' needs reference_channel")

    # -- the order range -----------------------------------------------------------
    def max_order_for(self, radius_m: float) -> int:
        """Highest order searched on a wheel of ``radius_m``: ``max_order`` when given, else
        ``ceil(2 pi R / min_polygon_wavelength_m)`` (:func:`max_order_for_wavelength`), at most
        :data:`DEFAULT_MAX_ORDER_CAP`.

        Examples
        --------
        >>> AnalysisConfig().max_order_for(0.46)
        39
        >>> AnalysisConfig(max_order=25).max_order_for(0.46)
        25
        """
        if self.max_order is not None:
            return self.max_order
        return min(max_order_for_wavelength(radius_m, self.min_polygon_wavelength_m), DEFAULT_MAX_ORDER_CAP)

    @property
    def searched_max_order(self) -> int:
        """``max_order`` when set (as :meth:`for_radius` sets it for one wheel), else the range on the
        default wheel (:class:`polywheel.params.VehicleParams`' radius)."""
        return self.max_order_for(_DEFAULT_WHEEL_RADIUS_M)

    def for_radius(self, radius_m: float) -> AnalysisConfig:
        """This config with ``max_order`` set to :meth:`max_order_for` ``(radius_m)`` (one wheel's analysis)."""
        n = self.max_order_for(radius_m)
        if n == self.max_order:
            return self
        # the wheels of a car share one: kept (with the section caches it fills), not validated again
        kept: dict[int, AnalysisConfig] = self.__dict__.setdefault("_radius_cache", {})
        if n not in kept:
            kept[n] = dataclasses.replace(self, max_order=n)
        return kept[n]

    # -- stages (nested views) ---------------------------------------------------
    @property
    def geometry(self) -> GeometryConfig:
        """Vehicle and track geometry in force (``None`` fields filled from :mod:`polywheel.params`)."""
        return GeometryConfig(
            wheelbase_m=_or(self.wheelbase_m, _DEFAULT_GEOMETRY["wheelbase_m"]),
            bogie_distance_m=_or(self.bogie_distance_m, _DEFAULT_GEOMETRY["bogie_distance_m"]),
            fastener_spacing_m=_or(self.fastener_spacing_m, _DEFAULT_GEOMETRY["fastener_spacing_m"]),
            track_period_m=self.track_period_m,
        )

    def section_config(self, path: str) -> Any:
        """One table's settings by nested name: a rule's ``Settings``, a stage's :class:`StageSettings`.

        Raises
        ------
        KeyError
            On an unknown section.
        """
        cache: dict[str, Any] = self.__dict__.setdefault("_section_cache", {})
        if path not in cache:
            values = {leaf: getattr(self, flat) for leaf, flat in _section_fields(path).items()}
            settings_type = _RULE_SETTINGS.get(path)
            cache[path] = settings_type(**values) if settings_type else StageSettings(path, values)
        return cache[path]

    @property
    def rules(self) -> _RuleTables:
        """The rules' settings by table: ``cfg.rules.crosstalk.margin`` (each a rule's ``Settings``)."""
        tables: _RuleTables = self.__dict__.setdefault("_rule_tables", _RuleTables(self))
        return tables

    def section(self, path: str) -> dict[str, Any]:
        """One table's settings as plain values (lists for tuples), by nested name; a ``KeyError`` on an unknown one."""
        return {leaf: _plain(getattr(self, flat)) for leaf, flat in _section_fields(path).items()}

    def with_geometry(self, metadata: Mapping[str, Any] | None = None) -> tuple[AnalysisConfig, dict[str, str]]:
        """This config with every geometry field set, and where each value came from.

        A value given in the config wins; else the recording's ``metadata``
        (``wheelbase_m``, ``bogie_distance_m``, ``fastener_spacing_m``, in m);
        else :mod:`polywheel.params`. ``track_period_m`` likewise, but with no
        default (it stays ``None`` and has no source unless given).

        Raises
        ------
        ValueError
            On a metadata value that is not a positive number (naming the key).
        """
        changes: dict[str, Any] = {}
        sources: dict[str, str] = {}
        for name in GEOMETRY_FIELDS:
            given = getattr(self, name)
            meta = (metadata or {}).get(name)
            if given is not None:
                changes[name], sources[name] = float(given), "config"
            elif meta is not None:
                if isinstance(meta, bool) or not isinstance(meta, int | float) or not 0 < meta < math.inf:
                    raise ValueError(f"recording metadata {name} must be a number > 0 (m) and finite, was {meta!r}")
                changes[name], sources[name] = float(meta), "recording"
            else:
                changes[name], sources[name] = _DEFAULT_GEOMETRY[name], "polywheel.params"
        # the track period has no default: a source only when one is given
        meta_period = (metadata or {}).get("track_period_m")
        if self.track_period_m is not None:
            sources["track_period_m"] = "config"
        elif meta_period is not None:
            if (isinstance(meta_period, bool) or not isinstance(meta_period, int | float)
                    or not 0 < meta_period < math.inf):
                raise ValueError(
                    f"recording metadata track_period_m must be a number > 0 (m) and finite, was {meta_period!r}"
                )
            changes["track_period_m"], sources["track_period_m"] = float(meta_period), "recording"
        return dataclasses.replace(self, **changes), sources

    # -- construction ------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> AnalysisConfig:
        """Build a config from a mapping (e.g. the ``[analysis]`` table of a TOML file).

        Both forms are accepted, and may be mixed: the flat keys
        (``max_order = 30``, as in config files and ``POLYWHEEL_ANALYSIS__<KEY>``
        variables) and the nested form of :meth:`to_dict` (``{"lines":
        {"max_order": 30}}``, ``{"rules": {"crosstalk": {"margin": 0.5}}}``).
        A flat key wins over the same setting given nested (flags and the
        environment are flat).

        Raises
        ------
        ValueError
            On an unknown key or an invalid value (the message names the key).
        """
        if data is None:
            return cls()
        if not isinstance(data, Mapping):
            raise ValueError(f"analysis config must be a table, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        nested: dict[str, Any] = {}
        flat: dict[str, Any] = {}
        for key, value in data.items():
            if key in _TOP_SECTIONS and (isinstance(value, Mapping) or key not in known):
                _flatten_section(key, value, nested)  # "preprocess" is both: a table is the section
            elif key in known:
                flat[key] = value
            else:
                raise ValueError(
                    f"unknown analysis setting {key!r} (known: {', '.join(sorted(known | _TOP_SECTIONS))})"
                )
        values = {**nested, **flat}
        try:
            return cls(**values)
        except TypeError as exc:  # pragma: no cover - defensive
            raise ValueError(f"bad analysis config: {exc}") from exc

    def replace(self, **changes: Any) -> AnalysisConfig:
        """A copy with some settings changed (flat names)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready nested dict of the settings, by stage (``rules`` by rule code)."""
        out: dict[str, Any] = {}
        for path in SECTIONS:
            node = out
            *parents, leaf = path.split(".")
            for part in parents:
                node = node.setdefault(part, {})
            node[leaf] = self.section(path)
        out["seed"] = self.seed
        return out

    def to_flat_dict(self) -> dict[str, Any]:
        """The settings under their flat names (the keys of ``[analysis]`` files and variables).

        Those of :data:`OPTIONAL_FLAT_SETTINGS` are left out while ``None`` (the settings hash of a
        configuration made before they existed stays the same).
        """
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)
                if not (f.name in OPTIONAL_FLAT_SETTINGS and getattr(self, f.name) is None)}



class StageSettings(Mapping[str, Any]):
    """One stage's settings, read-only: ``cfg.lines.max_order`` or ``cfg.lines["max_order"]``."""

    __slots__ = ("_path", "_values")

    def __init__(self, path: str, values: Mapping[str, Any]) -> None:
        object.__setattr__(self, "_path", path)
        object.__setattr__(self, "_values", dict(values))

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(f"[analysis.{self._path}] has no setting {name!r}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"[analysis.{self._path}] is read-only")

    def __getitem__(self, key: str) -> Any:
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"StageSettings({self._path!r}, {self._values!r})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (StageSettings, (self._path, self._values))


class _RuleTables:
    """``cfg.rules.<code>``: a rule table's ``Settings``."""

    __slots__ = ("_config",)

    def __init__(self, config: AnalysisConfig) -> None:
        self._config = config

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._config.section_config(f"rules.{name}")
        except KeyError:
            raise AttributeError(f"no rule settings table {name!r} (tables: {', '.join(_RULE_SETTINGS)})") from None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, _RuleTables):
            return NotImplemented
        return all(self._config.section_config(p) == other._config.section_config(p) for p in _RULE_SETTINGS)

    __hash__ = None  # type: ignore[assignment]


def _derive_sections() -> dict[str, dict[str, str]]:
    by_section: dict[str, dict[str, str]] = {}
    for f in fields(AnalysisConfig):
        section, leaf = f.metadata[_SECTION_KEY]
        if section is not None:
            by_section.setdefault(section, {})[leaf] = f.name
    rules = [p for p in by_section if p.startswith("rules.")]
    order = [*_STAGES_BEFORE_RULES, *rules, *_STAGES_AFTER_RULES]
    if set(order) != set(by_section):  # pragma: no cover - a programming error, caught at import
        raise RuntimeError(f"analysis sections out of step: {sorted(set(order) ^ set(by_section))}")
    return {path: by_section[path] for path in order}


#: The settings of each table (nested name -> {name in the table: flat field}), derived from the
#: declarations. ``to_dict`` writes this nesting; ``from_dict`` reads it and the flat names.
SECTIONS: dict[str, dict[str, str]] = _derive_sections()
_RULE_SETTINGS: dict[str, type] = rule_settings_types()
_TOP_SECTIONS = {p.split(".")[0] for p in SECTIONS}
_PARENTS = {".".join(p.split(".")[:i]) for p in SECTIONS for i in range(1, p.count(".") + 1)}


def _rule_settings_doc() -> str:
    lines = ["", "    Other Parameters", "    ----------------", "    (The rules' settings, declared by each rule's ``Settings``; its table in brackets.)", ""]
    for section, settings_type in _RULE_SETTINGS.items():
        for f, spec in settings_fields(settings_type).values():
            lines.append(f"    {spec.flat} : {f.type}")
            lines.append(f"        [analysis.{section}] {f.name}: {spec.doc}")
    return "\n".join(lines) + "\n"


AnalysisConfig.__doc__ = (AnalysisConfig.__doc__ or "").rstrip() + "\n" + _rule_settings_doc()


def _section_fields(path: str) -> dict[str, str]:
    if path not in SECTIONS:
        raise KeyError(f"no analysis section {path!r} (sections: {', '.join(SECTIONS)})")
    return SECTIONS[path]


def _or(value: float | None, default: float) -> float:
    return float(default if value is None else value)


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _flatten_section(prefix: str, table: Any, out: dict[str, Any]) -> None:
    if not isinstance(table, Mapping):
        raise ValueError(f"analysis section {prefix!r} must be a table, was {table!r}")
    for key, value in table.items():
        path = f"{prefix}.{key}"
        if path in SECTIONS or path in _PARENTS:
            _flatten_section(path, value, out)
        elif prefix in SECTIONS and key in SECTIONS[prefix]:
            out[SECTIONS[prefix][key]] = value
        else:
            known = sorted(SECTIONS.get(prefix, {})) or sorted(p.split(".")[-1] for p in SECTIONS if p.startswith(prefix + "."))
            raise ValueError(f"unknown analysis setting {path!r} (known in {prefix}: {', '.join(known)})")
