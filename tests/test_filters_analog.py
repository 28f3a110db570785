"""synth.filters.analog: the analog chain ``G-bar = W_r G W_a`` of Eielsen et al. (eq. 6) with
the filters of eq. (17) (second-order Butterworth) and eq. (18) (first-order low-pass).

Source: A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust
repetitive control: application in nanopositioning" (eq. 6, 17, 18; the stage of Table 1).
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.errors import ProblemError
from synth.filters.analog import analog_chain, filter_tf
from synth.lti import ContinuousTF

#: The stage model of Eielsen et al. Table 1 (as the docstring example uses it).
G = ContinuousTF([2.17e6], [1.0, 144.0, 1.96e7])
W = 2 * np.pi * np.logspace(0, 4.5, 400)


@pytest.mark.parametrize("order", [1, 2])
def test_filters_have_unit_dc_gain_and_minus_3_db_at_the_cutoff(order):
    """Both filters are unity-gain low-passes whose magnitude at the cutoff is 1/sqrt(2)
    (a Butterworth of either order), to 1e-12."""
    wc = 2 * np.pi * 495.0
    f = filter_tf(order, wc)
    assert f.dcgain() == pytest.approx(1.0, abs=1e-12)
    assert abs(f.frequency_response([wc])[0]) == pytest.approx(2 ** -0.5, rel=1e-12)
    assert f.relative_degree == order


@pytest.mark.parametrize("order", [1, 2])
def test_chain_is_the_product_of_its_responses(order):
    """``G-bar(j w) = W(j w)^2 G(j w)`` on a log grid (eq. 6 with W_a = W_r), to 1e-10
    relative; the relative degree grows by twice the filter order."""
    wc = 2 * np.pi * 1500.0
    gb = analog_chain(G, order, wc)
    f = filter_tf(order, wc)
    expected = f.frequency_response(W) ** 2 * G.frequency_response(W)
    np.testing.assert_allclose(gb.frequency_response(W), expected, rtol=1e-10)
    assert gb.relative_degree == G.relative_degree + 2 * order


def test_filter_is_built_once_and_read_only():
    """The cached filter is shared: its coefficient arrays are read-only."""
    a, b = filter_tf(2, 1000.0), filter_tf(2, 1000.0)
    assert a is b
    with pytest.raises(ValueError):
        a.den[0] = 2.0


def test_a_measured_plant_without_a_model_is_refused():
    """The chain needs polynomials: a measurement alone is a ProblemError naming the need."""
    from synth.measured import MeasuredResponse

    f = np.linspace(1.0, 2000.0, 50)
    m = MeasuredResponse(f, G.frequency_response(2 * np.pi * f), None, fs_hz=None,
                         source="<test>")
    with pytest.raises(ProblemError, match="analog chain"):
        analog_chain(m, 2, 1000.0)
