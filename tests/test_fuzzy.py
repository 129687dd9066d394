"""Fuzzy map against the NOTES.md definition, scikit-fuzzy and the analytic piecewise form."""
import numpy as np
import pytest

from spacerobot.fuzzy import FuzzyMap

S = np.linspace(-8, 8, 1601)


def test_paper_map_is_identity_then_saturation():
    # Analytic form: du = clip(s, -5, 5). 1e-12: one division of O(1) sums.
    np.testing.assert_allclose(FuzzyMap()(S), np.clip(S, -5, 5), atol=1e-12)


def test_matches_scikit_fuzzy():
    skfuzzy = pytest.importorskip("skfuzzy")
    f = FuzzyMap()
    universe = np.linspace(-5, 5, 2001)
    centres = f.input_centres
    w = f.width
    sets = [skfuzzy.trimf(universe, [c - w, c, c + w]) for c in centres]
    sets[0] = skfuzzy.trapmf(universe, [-6, -5, centres[0], centres[0] + w])
    sets[-1] = skfuzzy.trapmf(universe, [centres[-1] - w, centres[-1], 5, 6])
    for s in np.linspace(-5, 5, 101):
        mu = np.array([skfuzzy.interp_membership(universe, m, s) for m in sets])
        expected = (mu @ f.output_centres) / mu.sum()
        # 1e-9: skfuzzy interpolates memberships on a 0.005 grid; the triangles are linear,
        # so interpolation is exact up to rounding.
        assert f(s) == pytest.approx(expected, abs=1e-9)


def test_fast_path_equals_the_weighted_average():
    # The paper's map takes the interpolation path; it must equal the general Sugeno formula.
    # 1e-14: both are a convex combination of two singletons, rounded differently.
    f = FuzzyMap()
    assert f.is_partition and not FuzzyMap(width=2.0).is_partition
    np.testing.assert_allclose(f(S), f.weighted_average(S), rtol=0, atol=1e-14)


def test_memberships_partition_unity_and_labels():
    mu = FuzzyMap().memberships(S)
    np.testing.assert_allclose(mu.sum(axis=-1), 1.0, atol=1e-12)
    assert mu.shape == (S.size, 7)


def test_wider_sets_smooth_but_stay_odd_and_bounded():
    f = FuzzyMap(width=3.0)
    out = f(S)
    np.testing.assert_allclose(out, -f(-S), atol=1e-12)
    assert np.all(np.abs(out) <= 5 + 1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"width": 0.0}, "width = 0.0: must be a finite number > 0"),
    ({"width": -1.0}, "width = -1.0"),
    ({"width": 0.5}, "must exceed half the set spacing"),
    ({"input_range": float("nan")}, "input_range = nan"),
    ({"output_range": 0.0}, "output_range = 0.0"),
])
def test_invalid_maps_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FuzzyMap(**kwargs)
