"""The declaration every exclusion rule makes: :class:`Rule` (see :mod:`polywheel._settings`)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol

from polywheel._settings import Unmet, settings_fields

if TYPE_CHECKING:
    from polywheel.io.recording import WheelPosition

__all__ = ["Rule", "Scope", "Unmet"]

Scope = Literal["line", "sized_line", "channel", "record"]
#: ``requires(names, positions) -> [Unmet]``: what a record rule lacks in these channels.
Requires = Callable[[Sequence[str], Mapping[str, "WheelPosition | None"]], list[Unmet]]


class AnalysisConfig(Protocol):
    """What a rule reads of :class:`polywheel.detect.config.AnalysisConfig` (which imports the rules)."""

    def section_config(self, path: str) -> Any: ...

    def __getattr__(self, name: str) -> Any: ...


def runs_on_any_layout(names: Sequence[str], positions: Mapping[str, WheelPosition | None]) -> list[Unmet]:
    """The default ``requires``: a rule that compares nothing across channels lacks nothing."""
    return []


def _always(settings: Any) -> bool:
    return True


@dataclass(frozen=True)
class Rule:
    """One exclusion rule: what it runs on, its settings, what it needs, its function.

    Attributes
    ----------
    code : str
        Stable code, carried by every :class:`~polywheel.detect.ExcludedLine` it makes.
    scope : {"line", "sized_line", "channel", "record"}
        What it runs on (see :mod:`polywheel.detect.rules`).
    run : callable
        The rule's function.
    summary : str
        What it excludes, in a line (the rule table of ``docs/architecture.md``).
    order : int
        Its place in the registry: rules of one scope run by increasing ``order``.
    settings : type or None
        Its ``Settings`` dataclass (fields made with :func:`polywheel._settings.setting`),
        passed to ``run`` as ``settings``; ``None``: no settings of its own. Rules that share
        one settings table name the same class.
    needs : tuple of str
        Flat settings of other parts ``run`` receives as keyword arguments.
    requires : callable
        ``requires(names, positions) -> [Unmet]``: the channels a record rule compares a
        wheel with, and what is missing from these (empty: it runs for every wheel).
    capabilities : frozenset of str
        ``"warning_only"``: it only adds notes to kept lines, never excludes. ``"reads_ride"``: with
        the radii taken as exact (``radius_uncertainty`` 0) its ``reads`` are planned on the boxes
        other rules read only (it may read none then: a box it needs and no other rule reads is built
        when it reads it); with a radius uncertainty it reads and plans as the other rules do
        (:meth:`reads_ride_under`).
    enabled_when : callable
        ``enabled_when(settings) -> bool`` on its own settings (default: always).
    reads : callable or None
        A record rule that reads lines off the boxes' angle signals: ``reads(results, evidence) ->
        {channel: orders}``, every order it may read on these findings, read before the record rules on
        one build of each signal (:mod:`polywheel.detect.signal_reads`); ``None``: it reads none.
    """

    code: str
    scope: Scope
    run: Callable[..., Any]
    summary: str
    order: int
    settings: type | None = None
    needs: tuple[str, ...] = ()
    requires: Requires = runs_on_any_layout
    capabilities: frozenset[str] = field(default_factory=frozenset)
    enabled_when: Callable[[Any], bool] = _always
    reads: Callable[..., Mapping[str, Iterable[float]]] | None = None

    def __post_init__(self) -> None:
        if self.settings is not None:
            settings_fields(self.settings)  # raises on a field not declared with setting()
            if not isinstance(getattr(self.settings, "SECTION", None), str):
                raise TypeError(f"rule {self.code!r}: its Settings class needs a SECTION name")

    @property
    def section(self) -> str | None:
        """The settings table it reads (``"rules.crosstalk"``), or ``None``."""
        return None if self.settings is None else str(self.settings.SECTION)  # type: ignore[attr-defined]

    @property
    def warning_only(self) -> bool:
        """It only adds warnings to kept lines (never excludes)."""
        return "warning_only" in self.capabilities

    @property
    def reads_ride(self) -> bool:
        """Its ``reads`` may ride on the other rules' (planned only on the boxes they read)."""
        return "reads_ride" in self.capabilities

    def reads_ride_under(self, config: AnalysisConfig) -> bool:
        """Its ``reads`` ride on the other rules' under ``config``: only with the radii taken as exact."""
        return self.reads_ride and not config.radius_uncertainty > 0

    def enabled(self, config: AnalysisConfig) -> bool:
        """Whether it runs under ``config``."""
        return self.enabled_when(None if self.section is None else config.section_config(self.section))

    def arguments(self, config: AnalysisConfig) -> tuple[tuple[Any, ...], dict[str, Any]]:
        """The arguments ``run`` takes from ``config``: ``((settings,) or (), {need: value})``."""
        section = () if self.section is None else (config.section_config(self.section),)
        return section, {name: getattr(config, name) for name in self.needs}

    def apply(self, *inputs: Any, config: AnalysisConfig) -> Any:
        """Run the rule on ``inputs`` (line and context, context, or findings and evidence) under ``config``."""
        section, needs = self.arguments(config)
        return self.run(*inputs, *section, **needs)
