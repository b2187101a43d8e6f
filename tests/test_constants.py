"""The physical constants against published values and the relations that tie them together."""

from __future__ import annotations

import numpy as np
import pytest

from disturb import constants as c

# CODATA 2018 exact SI values.
PLANCK = 6.62607015e-34
BOLTZMANN_SI = 1.380649e-23
AVOGADRO_SI = 6.02214076e23


def test_stefan_boltzmann_is_the_planck_integral_of_codata():
    """sigma = 2 pi^5 k^4 / (15 h^3 c^2) with the exact SI k, h, c: 5.670374419e-8 to 1e-10."""
    sigma = 2.0 * np.pi**5 * BOLTZMANN_SI**4 / (15.0 * PLANCK**3 * c.SPEED_OF_LIGHT**2)
    assert c.STEFAN_BOLTZMANN == pytest.approx(sigma, rel=1e-10)


def test_seed_gas_constants_are_within_their_stated_distance_of_codata():
    """The seeds' R = 8314.32 and N_a = 6.0220978e23 differ from CODATA by < 2e-5; k = R / N_a
    keeps p = n k T and p = rho R T identical (to rounding)."""
    assert c.UNIVERSAL_GAS_CONSTANT == pytest.approx(1000.0 * AVOGADRO_SI * BOLTZMANN_SI, rel=2e-5)
    assert c.AVOGADRO == pytest.approx(AVOGADRO_SI, rel=2e-5)
    assert c.BOLTZMANN == pytest.approx(BOLTZMANN_SI, rel=2e-5)
    assert c.BOLTZMANN * 1000.0 * c.AVOGADRO == pytest.approx(c.UNIVERSAL_GAS_CONSTANT, rel=1e-15)


def test_earth_figures_are_wgs84_and_the_mean_radius_is_a_different_one():
    """WGS84 polar radius a (1 - f) = 6356752.3142 m (NIMA TR8350.2) to 0.1 mm; the gravity
    model's mean radius 6371 km is neither axis."""
    assert c.EARTH_EQUATORIAL_RADIUS * (1.0 - c.EARTH_FLATTENING) == pytest.approx(6356752.3142, abs=1e-4)
    b = c.EARTH_EQUATORIAL_RADIUS * (1.0 - c.EARTH_FLATTENING)
    assert b < c.EARTH_MEAN_RADIUS < c.EARTH_EQUATORIAL_RADIUS


def test_light_time_of_one_astronomical_unit():
    """AU / c = 499.004784 s (IAU light time for unit distance) to 1 us."""
    assert c.ASTRONOMICAL_UNIT / c.SPEED_OF_LIGHT == pytest.approx(499.004784, abs=1e-6)


def test_sidereal_day_from_the_rotation_rate():
    """2 pi / omega = 86164.09 s, the sidereal day, to 0.01 s."""
    assert 2.0 * np.pi / c.EARTH_ROTATION_RATE == pytest.approx(86164.09, abs=0.01)
