"""The confidence stated for a line a rule leaves among k named wheels (:mod:`polywheel.detect.confidence`).

The reason for the bound is independent of any fit: the rule says the evidence does not tell the k
named wheels apart, so no one of them can be given more than an even share of the probability.
"""

from __future__ import annotations

import numpy as np
import pytest

from polywheel.detect.confidence import stated_confidence


def test_a_line_left_among_k_wheels_never_claims_more_than_one_in_k_nor_more_than_its_probability():
    rng = np.random.default_rng(6)
    for p, k in zip(rng.uniform(0.0, 1.0, 500), rng.integers(1, 9, 500), strict=True):
        c = stated_confidence(float(p), int(k))
        assert 0.0 <= c <= min(float(p), 1.0 / int(k)) + 1e-15
        assert c == float(p) or c == pytest.approx(1.0 / int(k))  # capped or untouched, nothing else


def test_the_cap_keeps_the_order_of_the_probabilities_and_takes_nothing_from_a_weak_line():
    ps = np.linspace(0.0, 1.0, 101)
    for k in (1, 2, 3, 8):
        c = np.array([stated_confidence(float(p), k) for p in ps])
        assert np.all(np.diff(c) >= 0.0)  # a more probable line never states less
        weak = ps <= 1.0 / k
        assert np.array_equal(c[weak], ps[weak])  # under the even share: the probability itself
    assert stated_confidence(0.97, 1) == 0.97  # one wheel named: no cap


@pytest.mark.parametrize(("p", "k", "match"), [(1.2, 2, "probability"), (-0.1, 2, "probability"),
                                               (0.5, 0, "named")])
def test_bad_input_is_named(p, k, match):
    with pytest.raises(ValueError, match=match):
        stated_confidence(p, k)
