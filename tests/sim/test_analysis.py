"""The ringing measure of jumboctl.sim._analysis (ripple_pp) on signals with a known answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jumboctl.sim._analysis import exit_slope, ripple_pp


def test_monotone_settle_does_not_ring() -> None:
    t = np.linspace(0.0, 3.0, 3001)
    assert ripple_pp(1.0 - 0.05 * np.exp(-t / 0.4)) == 0.0  # a slow approach: no extremum
    assert ripple_pp(np.ones(100)) == 0.0
    # one overshoot hump and a monotone return: a single extremum, no peak-to-peak
    assert ripple_pp(1.0 + 0.02 * t * np.exp(-t / 0.3)) == 0.0


def test_ringing_is_the_peak_to_peak_between_extrema() -> None:
    # a sinusoid of amplitude A about a slow trend: peak-to-peak 2 A (to the sampling)
    t = np.linspace(0.0, 2.0, 20001)
    a = 0.004
    x = 1.0 + 0.001 * t + a * np.sin(2.0 * np.pi * 6.0 * t)
    assert ripple_pp(x) == pytest.approx(2.0 * a, rel=0.02)
    # decaying: the largest difference is between the first two extrema inside the window
    # (t = 0 is the window's edge, not an extremum): the trough at 1/12 s, the crest at 2/12 s
    xd = 1.0 + a * np.exp(-t) * np.cos(2.0 * np.pi * 6.0 * t)
    first = a * (math.exp(-1.0 / 12.0) + math.exp(-2.0 / 12.0))
    assert ripple_pp(xd) == pytest.approx(first, rel=0.02)


def test_non_finite_signal_is_undetermined() -> None:
    assert math.isnan(ripple_pp(np.array([1.0, math.nan, 1.0, 2.0])))


def test_exit_slope_is_the_tail_slope_where_it_leaves_the_band() -> None:
    # a tail 1 + A exp(-r (t - t_d)) leaves the 2 % band with slope r x 0.02
    t = np.arange(0.0, 10.0, 1e-3)
    r, a = 0.6, 0.13
    xn = np.where(t < 4.0, 1.0, 1.0 + a * np.exp(-r * (t - 4.0)))
    assert exit_slope(xn, t, 4.0, 0.02) == pytest.approx(r * 0.02, rel=1e-3)
    # a slow tail leaves the band flat: the ill-conditioned case
    slow = np.where(t < 4.0, 1.0, 1.0 + 0.05 * np.exp(-0.2 * (t - 4.0)))
    assert exit_slope(slow, t, 4.0, 0.02) == pytest.approx(0.2 * 0.02, rel=1e-3)
    # never out of the band: inf
    assert math.isinf(exit_slope(np.ones_like(t), t, 4.0, 0.02))
