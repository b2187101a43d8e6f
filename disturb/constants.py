"""Physical constants: the one place each value is defined.

Every module imports these from here. Where the seeds fix a value (the atmosphere's gas
constant, Avogadro's number, the mean Earth radius of its gravity law), the seed's digits
are kept so that the atmosphere reproduces its equations digit by digit; the others are
the current recommended values, with the source next to each.
"""

from __future__ import annotations

SPEED_OF_LIGHT: float = 299_792_458.0
"""Speed of light in vacuum, m/s (exact, SI 2019)."""

UNIVERSAL_GAS_CONSTANT: float = 8314.32
"""Universal gas constant, J/(kmol K), the seeds' value (USSA 1962; CODATA 2018: 8314.46)."""

AVOGADRO: float = 6.0220978e23
"""Avogadro's number, 1/mol, the seeds' value (atmosphere eq. 45; CODATA 2018: 6.02214076e23)."""

BOLTZMANN: float = UNIVERSAL_GAS_CONSTANT / (1000.0 * AVOGADRO)
"""Boltzmann constant, J/K, derived from the seeds' gas constant and Avogadro's number.

It differs from CODATA (1.380649e-23) by 2e-5; deriving it keeps ``p = n k T`` and
``p = rho R T`` identical, so the speed ratio ``v sqrt(m/(2kT))`` equals ``v/sqrt(2 R0 T_M)``
to rounding."""

STEFAN_BOLTZMANN: float = 5.670374419e-8
"""Stefan-Boltzmann constant, W/(m^2 K^4) (CODATA 2018; the seed rounds to 5.667e-8)."""

STANDARD_GRAVITY: float = 9.80665
"""Standard gravity g0 at sea level, m/s^2 (exact, CGPM 1901)."""

EARTH_GM: float = 3.986004418e14
"""Earth's gravitational parameter GM, m^3/s^2 (EGM96/WGS84)."""

EARTH_EQUATORIAL_RADIUS: float = 6378137.0
"""Earth's equatorial radius, m (WGS84): the spherical Earth of orbits, eclipses and Earth radiation."""

EARTH_FLATTENING: float = 1.0 / 298.257223563
"""Flattening of the WGS84 ellipsoid (geodetic latitude and height)."""

EARTH_MEAN_RADIUS: float = 6371.0e3
"""Mean Earth radius r0 of the seeds' atmosphere gravity law (20)-(21), m (not the WGS84 radius)."""

EARTH_ROTATION_RATE: float = 7.2921159e-5
"""Earth's rotation rate about the ECI z axis, rad/s (WGS84 nominal, 7.292115e-5, to the IERS digits)."""

ASTRONOMICAL_UNIT: float = 149597870700.0
"""Astronomical unit, m (exact, IAU 2012 B2)."""

SOLAR_RADIUS: float = 6.957e8
"""Nominal solar radius, m (IAU 2015 B3)."""
