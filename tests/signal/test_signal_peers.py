"""Against the peers: PyEMD (EMD-signal, a test extra) and tftb (stored outputs; live where installed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal
from sigcore_synth import FS, best_match, tones

from polywheel.signal import eemd, emd, pseudo_wvd, wvd

pyemd = pytest.importorskip("PyEMD")


class TestPyEMD:
    def test_emd_fixed_sifts(self):
        x, a, b = tones(noise=0.1)
        ours = emd(x, max_imfs=10, n_sifts=10)
        ref = pyemd.EMD(FIXE=10).emd(x, max_imf=10)
        for tone in (a, b):
            ko, _ = best_match(ours, tone)
            kr, _ = best_match(ref, tone)
            assert np.corrcoef(ours[ko], ref[kr])[0, 1] > 0.98
        # same extrema rule, same mirroring, same not-a-knot splines: the same numbers
        n = min(ours.shape[0], ref.shape[0]) - 1
        np.testing.assert_allclose(ours[:n], ref[:n], atol=1e-9)

    def test_emd_clean_tones_split_like_pyemd(self):
        # with 10 fixed sifts both split the 31 Hz tone the same way (riding sampling ripple)
        x, _, b = tones()
        ours = emd(x, n_sifts=10)
        ref = pyemd.EMD(FIXE=10).emd(x)
        c_ours = [abs(np.corrcoef(r, b)[0, 1]) for r in ours[:4]]
        c_ref = [abs(np.corrcoef(r, b)[0, 1]) for r in ref[:4]]
        np.testing.assert_allclose(c_ours, c_ref, atol=1e-6)

    def test_eemd(self):
        x, a, b = tones(4000, noise=0.1)
        m = 20
        ours = eemd(x, ensemble_size=m, noise_width=0.2, max_imfs=10, rng=1)
        # PyEMD scales its noise by (max - min); match sigma = 0.2 * std(x)
        width = 0.2 * np.std(x) / (np.max(x) - np.min(x))
        ref_eemd = pyemd.EEMD(trials=m, noise_width=width, parallel=False, FIXE=10)
        ref_eemd.noise_seed(1)
        ref = ref_eemd.eemd(x, max_imf=10)
        for tone in (a, b):
            ko, co = best_match(ours, tone)
            kr, cr = best_match(ref, tone)
            assert co > 0.95
            assert np.corrcoef(ours[ko], ref[kr])[0, 1] > 0.95
        err_ours = np.linalg.norm(ours.sum(axis=0) - x)
        err_ref = np.linalg.norm(ref.sum(axis=0) - x)
        assert err_ours <= err_ref


#: tftb's outputs for the test signal, made by ``peer_refs/make_tftb_refs.py`` in a venv of its own
#: (tftb pins NumPy < 2; the versions are in ``peer_refs/tftb_refs.json``).
TFTB_REFS = Path(__file__).resolve().parent / "peer_refs" / "tftb_refs.npz"


class TestTFTB:
    """Against tftb's stored outputs, and against tftb itself where it is importable."""

    @pytest.fixture(autouse=True)
    def _refs(self):
        with np.load(TFTB_REFS) as refs:
            self.refs = {k: refs[k] for k in refs.files}
        self.x = self.refs["x"]
        self.z = scipy.signal.hilbert(self.x)

    def _live(self):
        # the peer itself, in an environment that has it (CI's oldest-NumPy job)
        import matplotlib

        matplotlib.use("Agg")  # tftb imports pyplot
        return pytest.importorskip("tftb.processing")

    def test_wvd_equals_tftb(self):
        n = self.z.size
        ref, ref_f = self.refs["wvd"], self.refs["wvd_f"]
        t, f, w = wvd(self.x, fs=FS, hop=1, n_fbins=n)
        # tftb: no 1/nfft, bin k at k / (2 n) cycles per sample
        assert w.shape == ref.shape
        assert np.max(np.abs(w * n - ref)) <= 1e-9 * np.max(np.abs(ref))
        np.testing.assert_allclose(f, ref_f * FS)
        np.testing.assert_allclose(t, np.arange(n) / FS)
        # complex (already analytic) input is used as given
        _, _, w2 = wvd(self.z, fs=FS, hop=1, n_fbins=n)
        np.testing.assert_array_equal(w, w2)

    def test_pseudo_wvd_equals_tftb_values_not_its_axis(self):
        n = self.z.size
        ref, ref_f = self.refs["pwvd"], self.refs["pwvd_f"]
        _, f, w = pseudo_wvd(self.x, fs=FS, hop=1, n_fbins=n)  # tftb's default: hamming(n // 4, odd)
        assert np.max(np.abs(w * n - ref)) <= 1e-9 * np.max(np.abs(ref))
        # regression: tftb labels the pseudo-WVD bins twice too high (690 Hz reads ~1380 Hz)
        k = int(np.argmax(w[: n // 2, n // 2]))
        assert abs(f[k] - 690.0) <= FS / (2 * n)
        assert abs(ref_f[k] * FS - 2 * 690.0) <= FS / n

    def test_stored_references_are_tftbs_own(self):
        tftb = self._live()
        ref, _, ref_f = tftb.WignerVilleDistribution(self.z).run()
        np.testing.assert_allclose(ref, self.refs["wvd"], rtol=0, atol=1e-9 * np.max(np.abs(ref)))
        np.testing.assert_allclose(ref_f, self.refs["wvd_f"])
        ref, _, ref_f = tftb.PseudoWignerVilleDistribution(self.z).run()
        np.testing.assert_allclose(ref, self.refs["pwvd"], rtol=0, atol=1e-9 * np.max(np.abs(ref)))
        np.testing.assert_allclose(ref_f, self.refs["pwvd_f"])
