"""Why a stated order is ``"unresolved"``: the alternatives the attribution could not rule out.

:func:`~polywheel.detect.attribution.attribute` decides each line's attribution with a cascade of
fixed rules and a fitted probability; this module names, for a line stated ``"unresolved"``, every
one of them that spoke, as the codes of :data:`~polywheel.detect.findings.UNRESOLVED_REASONS`. The
user then reads not only which wheels may carry the polygon but what else the line may be: the
track (one rail, or both), the axle partner's polygon through the wheelset, a resonance hump, a
neighbour's polygon travelling, or noise.
"""

from __future__ import annotations

from polywheel.detect.findings import UNRESOLVED_REASONS

__all__ = ["unresolved_reasons"]


def unresolved_reasons(*, no_position: bool = False, both_rails: bool = False, rail: bool = False,
                       partner_copy: bool = False, partner_path: bool = False, off_order: bool = False,
                       unrecorded_wheel: bool = False, improbable: bool = False,
                       stronger_elsewhere: bool = False) -> tuple[str, ...]:
    """The codes of the reasons that hold, in the order of :data:`UNRESOLVED_REASONS`.

    Each flag is one rule of the attribution (:mod:`polywheel.detect.attribution`). ``improbable``
    (:func:`~polywheel.detect.attribution.is_improbable`) reads ``stronger_elsewhere`` when a
    recorded axle box shows the line stronger, else ``weak``.

    Examples
    --------
    >>> unresolved_reasons(unrecorded_wheel=True, rail=True)
    ('rail', 'unrecorded_wheel')
    >>> unresolved_reasons(improbable=True, stronger_elsewhere=True)
    ('stronger_elsewhere',)
    >>> unresolved_reasons(improbable=True)
    ('weak',)
    >>> unresolved_reasons()
    ()
    """
    held = {"no_position": no_position, "both_rails": both_rails, "rail": rail, "partner_copy": partner_copy,
            "partner_path": partner_path, "off_order": off_order, "unrecorded_wheel": unrecorded_wheel,
            "stronger_elsewhere": improbable and stronger_elsewhere, "weak": improbable and not stronger_elsewhere}
    return tuple(code for code in UNRESOLVED_REASONS if held[code])
