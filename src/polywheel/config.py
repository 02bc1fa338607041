"""Settings from defaults, a TOML file, the environment and command-line flags.

Precedence, lowest first: **defaults < file < environment < flags**. The
result, :class:`EffectiveConfig`, knows where every value came from and is
written into every result (``to_dict()``), with the package version.

File (``--config run.toml``, or the path in ``POLYWHEEL_CONFIG``)::

    [analysis]          # the detector's settings (polywheel.detect.AnalysisConfig)
    max_order = 25
    ensemble_size = 50
    [io]
    units = "g"         # acceleration unit when the files do not say
    max_jitter = 0.1
    [report]
    dpi = 120

Environment: ``POLYWHEEL_<SECTION>__<KEY>``, value in TOML syntax (a bare
word is a string): ``POLYWHEEL_ANALYSIS__MAX_ORDER=30``,
``POLYWHEEL_IO__UNITS=g``. Flags: ``{"analysis.max_order": 30}`` or nested
dicts; ``None`` values (options not given) are ignored.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "ConfigError",
    "EffectiveConfig",
    "load_config",
    "default_settings",
    "register_section",
    "ENV_PREFIX",
    "CONFIG_ENV",
]

ENV_PREFIX = "POLYWHEEL_"
#: Environment variable naming a config file when no path is given.
CONFIG_ENV = "POLYWHEEL_CONFIG"

_EXTRA_SECTIONS: dict[str, dict[str, Any]] = {}

_BUILTIN: dict[str, dict[str, Any]] = {
    "io": {"units": None, "speed_units": None, "max_jitter": 0.1, "wheel_radius_m": None},
    "report": {"dpi": 100},
}


class ConfigError(ValueError):
    """A config file, variable or flag that is not valid (the message names it and the key)."""


def register_section(name: str, defaults: Mapping[str, Any]) -> None:
    """Add (or replace) a section with its defaults, e.g. for a new command."""
    if not name or not name.isidentifier():
        raise ValueError(f"section name must be an identifier, was {name!r}")
    _EXTRA_SECTIONS[name] = dict(defaults)


def default_settings() -> dict[str, dict[str, Any]]:
    """The defaults of every known section (``analysis`` from the detector's AnalysisConfig)."""
    out: dict[str, dict[str, Any]] = {}
    try:
        from polywheel.detect.config import AnalysisConfig

        out["analysis"] = AnalysisConfig().to_flat_dict()
    except ImportError:  # detector not installed in this build
        out["analysis"] = {"max_order": 25}
    for name, values in _BUILTIN.items():
        out[name] = dict(values)
    for name, values in _EXTRA_SECTIONS.items():
        out[name] = dict(values)
    return out


def _coerce(value: Any, default: Any, where: str, key: str) -> Any:
    if default is None:
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: {key} must be true or false, was {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: {key} must be an integer, was {value!r}")
        return value
    if isinstance(default, float):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ConfigError(f"{where}: {key} must be a finite number, was {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: {key} must be a string, was {value!r}")
        return value
    if isinstance(default, list | tuple):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: {key} must be a list, was {value!r}")
        return list(value)
    return value


@dataclass(frozen=True)
class EffectiveConfig:
    """The settings in force and where each came from."""

    values: dict[str, dict[str, Any]]
    sources: dict[str, str] = field(default_factory=dict)
    config_file: str | None = None

    def section(self, name: str) -> dict[str, Any]:
        """A copy of one section's values.

        Raises
        ------
        KeyError
            If there is no such section.
        """
        if name not in self.values:
            raise KeyError(f"no config section {name!r} (sections: {', '.join(self.values)})")
        return dict(self.values[name])

    def get(self, dotted: str, default: Any = None) -> Any:
        """``get("analysis.max_order")``."""
        section, _, key = dotted.partition(".")
        return self.values.get(section, {}).get(key, default)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record for results: values, sources, config file and version."""
        from polywheel import __version__

        return {
            "values": {s: dict(v) for s, v in self.values.items()},
            "sources": dict(self.sources),
            "config_file": self.config_file,
            "polywheel_version": __version__,
        }

    def to_toml(self) -> str:
        """The effective values as a TOML file (unset ``None`` values left out); reads back equal."""
        lines: list[str] = []
        for section, vals in self.values.items():
            lines.append(f"[{section}]")
            lines.extend(f"{key} = {_toml_value(v)}" for key, v in vals.items() if v is not None)
            lines.append("")
        return "\n".join(lines)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        if isinstance(value, float) and not math.isfinite(value):
            return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _apply(
    values: dict[str, dict[str, Any]],
    sources: dict[str, str],
    defaults: dict[str, dict[str, Any]],
    data: Mapping[str, Any],
    where: str,
    label: str,
) -> None:
    for section, table in data.items():
        if section not in defaults:
            raise ConfigError(
                f"{where}: unknown section [{section}] (known: {', '.join(sorted(defaults))})"
            )
        if not isinstance(table, Mapping):
            raise ConfigError(f"{where}: [{section}] must be a table, was {table!r}")
        for key, value in table.items():
            if key not in defaults[section]:
                raise ConfigError(
                    f"{where}: unknown setting {section}.{key} (known: {', '.join(sorted(defaults[section]))})"
                )
            if value is None:
                continue
            values[section][key] = _coerce(value, defaults[section][key], where, f"{section}.{key}")
            sources[f"{section}.{key}"] = label


def _parse_env_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def load_config(
    path: str | os.PathLike[str] | None = None,
    *,
    flags: Mapping[str, Any] | None = None,
    env: Mapping[str, str] | None = None,
    defaults: Mapping[str, Mapping[str, Any]] | None = None,
) -> EffectiveConfig:
    """Resolve the settings: defaults < file < environment < flags.

    Parameters
    ----------
    path : path, optional
        TOML file; default the path in ``POLYWHEEL_CONFIG`` if set, else none.
    flags : mapping, optional
        ``{"section.key": value}`` or ``{"section": {"key": value}}``; ``None`` values ignored.
    env : mapping, optional
        Environment (default ``os.environ``); ``POLYWHEEL_<SECTION>__<KEY>`` variables are used.
    defaults : mapping, optional
        Sections and defaults (default :func:`default_settings`).

    Returns
    -------
    EffectiveConfig

    Raises
    ------
    ConfigError
        On a missing or invalid file, an unknown section or key, or a value of the
        wrong type; the message names the file / variable / flag and the key.
    """
    env = os.environ if env is None else env
    base = {
        s: dict(v) for s, v in (defaults if defaults is not None else default_settings()).items()
    }
    values = {s: dict(v) for s, v in base.items()}
    sources = {f"{s}.{k}": "default" for s, vals in base.items() for k in vals}
    config_file = None
    if path is None and env.get(CONFIG_ENV):
        path = env[CONFIG_ENV]
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"config file {p}: not found")
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"config file {p}: not valid TOML ({exc})") from exc
        except UnicodeDecodeError as exc:
            raise ConfigError(f"config file {p}: not UTF-8 text") from exc
        _apply(values, sources, base, data, f"config file {p}", f"file:{p}")
        config_file = str(p)
    for name in sorted(env):
        if (
            not name.startswith(ENV_PREFIX)
            or "__" not in name[len(ENV_PREFIX) :]
            or name == CONFIG_ENV
        ):
            continue
        section, _, key = name[len(ENV_PREFIX) :].partition("__")
        section, key = section.lower(), key.lower()
        value = _parse_env_value(env[name])
        _apply(
            values,
            sources,
            base,
            {section: {key: value}},
            f"environment variable {name}",
            f"env:{name}",
        )
    if flags:
        nested: dict[str, dict[str, Any]] = {}
        for key, value in flags.items():
            if isinstance(value, Mapping):
                nested.setdefault(key, {}).update(value)
            else:
                section, dot, name = key.partition(".")
                if not dot:
                    raise ConfigError(f"flag {key!r}: expected 'section.key'")
                nested.setdefault(section, {})[name] = value
        _apply(values, sources, base, nested, "command-line flag", "flag")
    return EffectiveConfig(values=values, sources=sources, config_file=config_file)
