"""Earth's shadow: cylindrical and conical (penumbra) models on a 400 km orbit."""

import numpy as np
import pytest

from disturb.constants import ASTRONOMICAL_UNIT, EARTH_EQUATORIAL_RADIUS, SOLAR_RADIUS
from disturb.orbit import Elements, period, propagate
from disturb.sun import shadow_fraction

ORBIT = Elements.circular(400e3)  # equatorial, so a Sun on +x lies in the orbit plane
RADIUS = ORBIT.a
T = period(ORBIT.a)
SUN = np.array([ASTRONOMICAL_UNIT, 0.0, 0.0])


def sampled(dt: float):
    t = np.arange(0.0, T, dt)
    r, _ = propagate(ORBIT, t)
    return t, r


def test_cylindrical_umbra_duration_is_geometric():
    """Umbra lasts 2 asin(R_E/r)/(2 pi) T (about 35.5 min at 400 km), within 1 %."""
    dt = 0.5
    _, r = sampled(dt)
    frac = shadow_fraction(r, SUN, model="cylindrical")
    assert set(np.unique(frac)) == {0.0, 1.0}
    expected = 2.0 * np.arcsin(EARTH_EQUATORIAL_RADIUS / RADIUS) / (2.0 * np.pi) * T
    assert np.count_nonzero(frac == 0.0) * dt == pytest.approx(expected, rel=1e-2)


def test_conical_umbra_and_penumbra_durations_follow_the_shadow_cones():
    """Umbra half-angle asin(R_E/r) - asin((R_S - R_E)/d), penumbra asin(R_E/r) + asin((R_S + R_E)/d);
    durations within 1 % (umbra) and 2 % (penumbra, two ~8 s crossings)."""
    dt = 0.05
    _, r = sampled(dt)
    frac = shadow_fraction(r, SUN, model="conical")
    d = np.linalg.norm(SUN)
    umbra_half = np.arcsin(EARTH_EQUATORIAL_RADIUS / RADIUS) - np.arcsin((SOLAR_RADIUS - EARTH_EQUATORIAL_RADIUS) / d)
    outer_half = np.arcsin(EARTH_EQUATORIAL_RADIUS / RADIUS) + np.arcsin((SOLAR_RADIUS + EARTH_EQUATORIAL_RADIUS) / d)
    umbra = np.count_nonzero(frac == 0.0) * dt
    penumbra = np.count_nonzero((frac > 0.0) & (frac < 1.0)) * dt
    assert umbra == pytest.approx(2.0 * umbra_half / (2.0 * np.pi) * T, rel=1e-2)
    assert penumbra == pytest.approx(2.0 * (outer_half - umbra_half) / (2.0 * np.pi) * T, rel=2e-2)
    # The conical umbra is shorter than the cylindrical one: the Sun is larger than the Earth.
    assert umbra < 2.0 * np.arcsin(EARTH_EQUATORIAL_RADIUS / RADIUS) / (2.0 * np.pi) * T


def test_penumbra_fraction_decreases_monotonically_on_entry():
    """Across the penumbra entry the lit fraction falls monotonically from 1 to 0."""
    d = np.linalg.norm(SUN)
    # Angle of the spacecraft from the anti-Sun axis, from outside the penumbra into the umbra.
    outer = np.arcsin(EARTH_EQUATORIAL_RADIUS / RADIUS) + np.arcsin((SOLAR_RADIUS + EARTH_EQUATORIAL_RADIUS) / d)
    inner = np.arcsin(EARTH_EQUATORIAL_RADIUS / RADIUS) - np.arcsin((SOLAR_RADIUS - EARTH_EQUATORIAL_RADIUS) / d)
    theta = np.linspace(outer + 1e-4, inner - 1e-4, 2000)
    r = RADIUS * np.stack([-np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=1)
    frac = shadow_fraction(r, SUN, model="conical")
    assert frac[0] == 1.0 and frac[-1] == 0.0
    assert np.all(np.diff(frac) <= 0.0)
    assert np.count_nonzero((frac > 0.0) & (frac < 1.0)) > 1900


def test_overlap_area_matches_numerical_integration_of_the_discs():
    """The lit fraction equals the share of the Sun's disc outside the Earth's disc, to 2e-3."""
    a, b = 0.0046, 0.35  # apparent radii (rad) of the Sun and of the Earth from 400 km
    grid = np.linspace(-a, a, 1601)
    x, y = np.meshgrid(grid, grid)
    on_sun = x**2 + y**2 <= a**2
    for c in (b - 0.8 * a, b - 0.2 * a, b + 0.5 * a):
        lit_numeric = np.count_nonzero(on_sun & ((x + c) ** 2 + y**2 > b**2)) / np.count_nonzero(on_sun)
        # Place the spacecraft so that the Earth's centre is c away from the Sun's centre.
        dist_sc = EARTH_EQUATORIAL_RADIUS / np.sin(b)
        dist_sun = SOLAR_RADIUS / np.sin(a)
        r_sc = dist_sc * np.array([-1.0, 0.0, 0.0])
        r_sun = r_sc + dist_sun * np.array([np.cos(c), np.sin(c), 0.0])
        assert shadow_fraction(r_sc, r_sun) == pytest.approx(lit_numeric, abs=2e-3)


@pytest.mark.parametrize("model", ["cylindrical", "conical"])
def test_full_sun_on_the_day_side_and_none_deep_in_the_shadow(model):
    """Day-side positions get 1 exactly; the anti-Sun point gets 0 exactly; output in [0, 1]."""
    rng = np.random.default_rng(4)
    r = rng.normal(size=(1000, 3))
    r *= (RADIUS + rng.uniform(0.0, 3e7, size=(1000, 1))) / np.linalg.norm(r, axis=1, keepdims=True)
    frac = shadow_fraction(r, SUN, model=model)
    assert np.all(frac[r[:, 0] > 0.0] == 1.0)
    assert np.all((frac >= 0.0) & (frac <= 1.0))
    assert shadow_fraction([-RADIUS, 0.0, 0.0], SUN, model=model) == 0.0
    assert shadow_fraction([-RADIUS, 0.0, 0.0], SUN, model=model).shape == ()


def test_antumbra_beyond_the_umbra_apex_is_an_annular_eclipse():
    """Far beyond the umbra cone's apex, on the axis, the lit share is 1 - (b/a)^2 to 1e-12."""
    d = np.linalg.norm(SUN)
    apex = EARTH_EQUATORIAL_RADIUS * d / (SOLAR_RADIUS - EARTH_EQUATORIAL_RADIUS)
    r_sc = np.array([-2.0 * apex, 0.0, 0.0])
    a = np.arcsin(SOLAR_RADIUS / (d + 2.0 * apex))
    b = np.arcsin(EARTH_EQUATORIAL_RADIUS / (2.0 * apex))
    assert shadow_fraction(r_sc, SUN) == pytest.approx(1.0 - (b / a) ** 2, rel=1e-12)


def test_sun_vectors_broadcast_against_positions():
    """One Sun vector per position gives the same result as a shared Sun."""
    _, r = sampled(60.0)
    shared = shadow_fraction(r, SUN)
    each = shadow_fraction(r, np.broadcast_to(SUN, r.shape))
    np.testing.assert_array_equal(shared, each)


@pytest.mark.parametrize(
    "r_sc,r_sun,model,word",
    [
        ([RADIUS, 0.0, 0.0], [0.0, 0.0, 0.0], "conical", "r_sun"),
        ([RADIUS, 0.0, 0.0], [0.0, 0.0, 0.0], "cylindrical", "r_sun"),
        ([RADIUS, 0.0, 0.0], [ASTRONOMICAL_UNIT, 0.0], "conical", "r_sun"),
        ([1000.0, 0.0, 0.0], [ASTRONOMICAL_UNIT, 0.0, 0.0], "conical", "r_sc"),
        ([RADIUS, 0.0, 0.0], [ASTRONOMICAL_UNIT, 0.0, 0.0], "umbral", "model"),
    ],
)
def test_bad_input_names_the_parameter(r_sc, r_sun, model, word):
    with pytest.raises(ValueError, match=word):
        shadow_fraction(r_sc, r_sun, model=model)
