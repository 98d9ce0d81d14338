"""Palpation model and the force-scale-free (feed-forward) variant's steady state."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.crosscheck import steady_stiffness
from flexteleop.onedof.analysis.palpation import InclusionTissue, min_detectable_ratio, palpation
from flexteleop.onedof.linear import continuous_model

P = TeleoperatorParams.paper()


def test_tissue_profiles():
    for profile in ("gaussian", "flat-top"):
        t = InclusionTissue(400.0, 1600.0, center=0.01, radius=0.004, profile=profile)
        np.testing.assert_allclose(t.stiffness(0.01), 1600.0, rtol=1e-3)
        np.testing.assert_allclose(t.stiffness([0.01 + 0.05, 0.01 - 0.05]), 400.0, rtol=1e-6)
    g = InclusionTissue(radius=0.002)
    np.testing.assert_allclose(g.shape(0.002), math.exp(-0.5))
    with pytest.raises(ParameterError, match="radius"):
        InclusionTissue(radius=0.0)
    with pytest.raises(UnknownNameError):
        InclusionTissue(profile="cube")  # type: ignore[arg-type]


def test_felt_contrast_from_closed_forms():
    r = palpation(P, InclusionTissue(500.0, 1000.0), sites=[0.0, 0.05])
    kl, kc1, kc3 = 200.0, 5000.0, 300.0
    prop = lambda ke: 1 / (1 / kc1 + 1 / (ke * (1 + kl / kc3)))  # noqa: E731
    conv = lambda ke: 1 / (1 / kc1 + 1 / kl + 1 / ke)  # noqa: E731
    np.testing.assert_allclose(r.felt_contrast["proposed"], prop(1000) / prop(500) - 1)
    np.testing.assert_allclose(r.felt_contrast["conventional"], conv(1000) / conv(500) - 1)
    assert r.detectable["proposed"] == (prop(1000) / prop(500) - 1 >= 0.23)
    assert r.detectable["conventional"] == (conv(1000) / conv(500) - 1 >= 0.23)
    np.testing.assert_allclose(r.kt_N_per_m["proposed"], [prop(1000), prop(500)], rtol=1e-6)


def test_min_detectable_ratio_solves_the_threshold():
    for c in ("proposed", "conventional", "feedforward"):
        rmin = min_detectable_ratio(P, 500.0, controller=c)
        r = palpation(P, InclusionTissue(500.0, 500.0 * rmin), sites=[0.0], controllers=(c,))
        np.testing.assert_allclose(r.felt_contrast[c], 0.23, rtol=1e-8)
    # conventional saturates at 1/(1/kc1 + 1/kl) = 192.3 N/m; on a 2000 N/m background it
    # already transmits 1/(1/kc1 + 1/kl + 1/2000) = 175.4 N/m, so no inclusion adds 23 %
    assert min_detectable_ratio(P, 2000.0, controller="conventional") == math.inf
    assert math.isfinite(min_detectable_ratio(P, 2000.0, controller="proposed"))


# ---- force-scale-free variant -------------------------------------------------------

pos = st.floats(min_value=10.0, max_value=1e5)


@settings(max_examples=30)
@given(kc1=pos, kc3=pos, kc4=st.floats(0.0, 1e4), kl=st.floats(10.0, 1e4),
       ke=st.floats(1.0, 1e5))
def test_feedforward_steady_state_force_ratio_one(kc1, kc3, kc4, kl, ke):
    # steady state of the linear model under fh = 1 N: solve A x + B = 0
    p = P.with_overrides({"kc1": kc1, "kc3": kc3, "kc4": kc4, "kl": kl})
    m = continuous_model(LoopSpec.from_options(p, controller="feedforward"), ke=ke)
    x = np.linalg.solve(m.A, -m.B[:, 0])
    fe = -ke * x[2]
    np.testing.assert_allclose(1.0 / -fe, 1.0, rtol=1e-7)               # fh/(−fe) = 1
    np.testing.assert_allclose(1.0 / x[0], 1 / (1 / kc1 + 1 / ke), rtol=1e-7)  # kt
    # the proposed law keeps eq. (8)'s scale
    mp = continuous_model(LoopSpec.from_options(p, controller="proposed"), ke=ke)
    xp = np.linalg.solve(mp.A, -mp.B[:, 0])
    np.testing.assert_allclose(1.0 / (ke * xp[2]), 1 + kl / kc3, rtol=1e-7)


def test_feedforward_steady_state_by_simulation():
    kt, ratio, _ = steady_stiffness(
        LoopSpec.from_options(P, controller="feedforward"), 500.0, duration_s=30.0
    )
    np.testing.assert_allclose(ratio, 1.0, rtol=1e-4)
    np.testing.assert_allclose(kt, 1 / (1 / 5000 + 1 / 500), rtol=1e-4)
