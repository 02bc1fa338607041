"""The confidence stated for a line that a rule leaves among several named wheels.

The attribution's probability (:func:`polywheel.detect.attribution.probability`) weighs a line's own
evidence: its size, margins, dominance, phase. The rail's, the axle partner's and the shared path's
rules (:func:`~polywheel.detect.attribution.on_its_rail`,
:func:`~polywheel.detect.attribution.copy_of_partner`,
:func:`~polywheel.detect.attribution.on_shared_path`) state a line ``unresolved`` *whatever* that
probability, because the pattern across the boxes says the amplitudes cannot tell which of the named
wheels is the source. A probability above the even share of those wheels would say the evidence
picks this one; it does not, so the stated confidence is at most ``1 / k`` for ``k`` named wheels
(this one included). On a generator family the weights were not fitted on (``simvar``), 42 of 97 such
lines had claimed 0.7-0.87 and none was the wheel's polygon (``benchmarks/history/2026-12-24-calib6.md``).
"""

from __future__ import annotations

__all__ = ["stated_confidence"]


def stated_confidence(probability: float, named: int) -> float:
    """``probability``, at most the even share ``1 / named`` of the ``named`` wheels a rule leaves open.

    Parameters
    ----------
    probability : float
        The attribution's probability that the line is this wheel's polygon, in [0, 1].
    named : int
        The wheels the rule names as possible sources, this one included (1: no cap).

    Returns
    -------
    float
        ``min(probability, 1 / named)``.

    Raises
    ------
    ValueError
        When ``probability`` is outside [0, 1] or ``named`` < 1.

    Examples
    --------
    >>> stated_confidence(0.9, 4), stated_confidence(0.1, 4), stated_confidence(0.9, 1)
    (0.25, 0.1, 0.9)
    """
    if not 0.0 <= probability <= 1.0:
        raise ValueError(f"stated_confidence: probability must be in [0, 1], got {probability}")
    if named < 1:
        raise ValueError(f"stated_confidence: a rule names at least the line's own wheel, got named={named}")
    return min(probability, 1.0 / named)
