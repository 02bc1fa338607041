"""partial_dft against numpy's whole FFT: even and odd lengths, bins through zero, rows."""

import numpy as np
import pytest

from polywheel.detect.transforms import partial_dft, real_partial_dft


@pytest.mark.parametrize(
    ("m", "n", "k0", "count"),
    [
        (1000, 2000, -40, 81),  # a pair through zero on the doubled length (the axle delays)
        (999, 999, -120, 241),  # odd length, the record itself (the track cancellation's rows)
        (1000, 1000, 0, 1000),  # every bin: the chirp table past n / 2
        (1002, 1002, 0, 300),
        (500, 8192, 300, 700),  # a band far from zero on a padded length (the fastener test)
        (50, 100_000, 40_000, 20),  # a first bin beyond the record's reach
    ],
)
def test_bins_are_the_whole_transforms(m: int, n: int, k0: int, count: int) -> None:
    rng = np.random.default_rng(m + n)
    x = rng.standard_normal(m) + 1j * rng.standard_normal(m)
    want = np.fft.fft(x, n)[np.arange(k0, k0 + count) % n]
    got = partial_dft(x, n, k0, count)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * float(np.abs(want).max()))


def test_rows_are_transformed_as_alone() -> None:
    rows = np.random.default_rng(5).standard_normal((3, 777))
    together = partial_dft(rows, 1554, -30, 61)
    for row, got in zip(rows, together, strict=True):
        np.testing.assert_array_equal(got, partial_dft(row, 1554, -30, 61))


@pytest.mark.parametrize(("rows", "k0"), [(1, 0), (4, 0), (5, 30), (6, 300)])
def test_real_rows_two_at_a_time(rows: int, k0: int) -> None:
    x = np.random.default_rng(rows + k0).standard_normal((rows, 900))
    want = np.fft.fft(x, 4096, axis=1)[:, k0 : k0 + 150]
    got = real_partial_dft(x, 4096, k0, 150)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * float(np.abs(want).max()))


# -- issue 28: the spline's values with the knots' and points' work kept between channels ----
@pytest.mark.parametrize("n", [4, 9, 5_000])
def test_spline_values_are_scipys_bit_for_bit(n: int) -> None:
    """``cubic_spline_values`` against scipy's ``CubicSpline`` (the peer) evaluated at the same points, exactly,
    on a fresh knot grid and then on the kept one with other values (the second channel of a car)."""
    from scipy.interpolate import CubicSpline

    from polywheel.detect.transforms import cubic_spline_values

    rng = np.random.default_rng(n)
    for x in (np.arange(n) / 20_000.0, np.cumsum(rng.uniform(0.1, 1.0, n))):
        at = np.sort(rng.uniform(x[0] - 0.1 * (x[-1] - x[0]), x[-1] * 1.1, 3 * n))  # and extrapolated
        at = np.concatenate((x[:2], at, x[-1:]))  # on knots, the last one too
        for _ in range(3):
            y = rng.standard_normal(n)
            want = CubicSpline(x, y)(at)
            got = cubic_spline_values(x, y, at)
            assert got.tobytes() == want.tobytes()
        other = at[: at.size // 2] + 1e-9  # other points on the same knots: not the kept ones
        assert cubic_spline_values(x, y, other).tobytes() == CubicSpline(x, y)(other).tobytes()


def test_spline_values_refuse_what_cubic_spline_refuses() -> None:
    from polywheel.detect.transforms import cubic_spline_values

    x, at = np.arange(6.0), np.linspace(0.0, 5.0, 11)
    cubic_spline_values(x, np.ones(6), at)  # the knots' work kept: the values are still checked
    with pytest.raises(ValueError, match="finite"):
        cubic_spline_values(x, np.array([0.0, 1.0, np.nan, 0.0, 1.0, 2.0]), at)
    with pytest.raises(ValueError, match="increasing"):
        cubic_spline_values(np.array([0.0, 1.0, 1.0, 2.0, 3.0, 4.0]), np.arange(6.0), at)
    with pytest.raises(ValueError, match="finite"):
        cubic_spline_values(np.array([0.0, 1.0, np.inf, 2.0, 3.0, 4.0]), np.arange(6.0), at)


@pytest.mark.parametrize(
    ("x", "y"),
    [
        (np.arange(6.0), np.array([0.0, 1.0, np.nan, 0.0, 1.0, 2.0])),  # a value not finite
        (np.array([0.0, 1.0, np.inf, 2.0, 3.0, 4.0]), np.arange(6.0)),  # a knot not finite
        (np.array([0.0, 1.0, 1.0, 2.0, 3.0, 4.0]), np.arange(6.0)),  # knots not strictly increasing
        (np.array([0.0, 2.0, 1.0, 3.0, 4.0, 5.0]), np.array([0.0, 1.0, np.nan, 0.0, 1.0, 2.0])),  # both
    ],
)
def test_cubic_spline_refuses_as_scipy(x: np.ndarray, y: np.ndarray) -> None:
    from scipy.interpolate import CubicSpline

    from polywheel.detect.transforms import cubic_spline

    with pytest.raises(ValueError) as scipys:
        CubicSpline(x, y)
    with pytest.raises(ValueError) as ours:
        cubic_spline(x, y)
    problem = "finite" if "finite" in str(scipys.value) else "increasing"  # what scipy refuses first
    assert problem in str(ours.value)


def test_factors_kept_within_the_scope_only(monkeypatch) -> None:
    """Within ``chirp_factors_kept`` a length's chirp-z factors are computed once however many other lengths
    come between (the small cache holds four); the bins are the same; outside, nothing is kept."""
    import polywheel.detect.transforms as transforms

    calls = []
    real = transforms._chirp_factors

    def counted(*key):
        calls.append(key)
        return real(*key)

    monkeypatch.setattr(transforms, "_cached_chirp_factors", counted)  # no small cache: every miss counts
    rng = np.random.default_rng(7)
    x = rng.standard_normal(3000)
    want = np.fft.fft(x, 7001)[40:90]
    with transforms.chirp_factors_kept():
        for m in (3000, 2999, 2998, 2997, 2996, 3000):  # six lengths' worth, the first again
            got = partial_dft(x[:m], 7001, 40, 50)
        assert len(calls) == 5
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
    partial_dft(x, 7001, 40, 50)
    assert len(calls) == 6


def test_a_decorated_function_keeps_factors_for_its_own_call_only() -> None:
    import polywheel.detect.transforms as transforms

    @transforms.keeps_chirp_factors
    def scope() -> object:
        """The kept factors' store of this call."""
        return transforms._kept_factors.get()

    first, second = scope(), scope()
    assert first is not None and second is not None and first is not second
    assert transforms._kept_factors.get() is None
    assert scope.__name__ == "scope" and scope.__doc__ == "The kept factors' store of this call."


@pytest.mark.parametrize("n", [7, 999, 69_921])
def test_chirp_table_of_an_odd_length_is_its_exponentials(n: int) -> None:
    """``exp(i pi s^2 / n)`` for every ``s < n`` of an odd ``n``, the second half from the first
    (``c[n - r] = -c[r]``): the exponentials themselves, to rounding."""
    from polywheel.detect.transforms import _chirp_table

    s = np.arange(n, dtype=np.int64)
    want = np.exp((1j * np.pi / n) * ((s * s) % (2 * n)))
    for length in (n, n // 2 + 3, n - 1):
        np.testing.assert_allclose(_chirp_table(n, length), want[:length], rtol=0, atol=1e-13)
