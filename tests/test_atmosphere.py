"""Tests of disturb.atmosphere: each asserts a physical fact with a stated tolerance."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest
from scipy.integrate import quad

from disturb import atmosphere as atm, atmosphere_seed
from disturb.constants import STANDARD_GRAVITY, UNIVERSAL_GAS_CONSTANT
from disturb.flow import flow_parameters
from disturb.plots import plot_profile

KM = 1.0e3


@pytest.fixture(scope="module")
def ussa() -> dict[float, tuple[float, float]]:
    """USSA 1976 (``ussa1976`` package) density and temperature by altitude [m]."""
    import ussa1976

    z = np.array([86, 100, 150, 200, 300, 400, 500, 600, 700], dtype=float) * KM
    ds = ussa1976.compute(z=z, variables=["rho", "t"])
    return {float(h): (float(r), float(t)) for h, r, t in zip(z, ds["rho"].values, ds["t"].values)}


# --- seed model against the USSA 1976 ---------------------------------------------------

@pytest.mark.parametrize(
    ("altitude_m", "rho_ussa"),
    [(0.0, 1.225), (11.0 * KM, 0.3648), (20.0 * KM, 0.08891), (50.0 * KM, 1.027e-3)],
)
def test_lower_atmosphere_density_within_half_percent_of_ussa1976(altitude_m, rho_ussa):
    # Below 86 km Table 1 is the USSA 1976 in geometric altitude: 0.5 %.
    rho = atm.standard_atmosphere(altitude_m).density
    assert rho == pytest.approx(rho_ussa, rel=5e-3)


def test_mesopause_and_lower_thermosphere_close_to_ussa1976(ussa):
    # 86 km closes the USSA 1976 part of the table (linearised gravity, geometric
    # lapse rates): 1 %.  At 100-150 km the 1962 thermosphere starts; the two
    # standards agree there to within 6 %.
    for h_km, tol in [(86, 0.01), (100, 0.06), (150, 0.06)]:
        rho = atm.standard_atmosphere(h_km * KM).density
        assert rho == pytest.approx(ussa[h_km * KM][0], rel=tol), h_km


def test_upper_thermosphere_is_the_hotter_1962_standard(ussa):
    # Above 200 km the table is the USSA 1962 (exospheric T ~ 1500 K, USSA 1976:
    # 1000 K), so it is denser than the USSA 1976 by a factor that grows with
    # altitude, staying between 1 and 7 up to 700 km.
    heights = [200, 300, 400, 500, 600, 700]
    ratios = np.array(
        [atm.standard_atmosphere(h * KM).density / ussa[h * KM][0] for h in heights]
    )
    assert np.all((ratios > 1.0) & (ratios < 7.0)), ratios
    assert np.all(np.diff(ratios) > 0.0), ratios
    t_700 = atm.standard_atmosphere(700 * KM).temperature
    assert t_700 == pytest.approx(1500.0, rel=0.02)
    assert ussa[700 * KM][1] == pytest.approx(1000.0, rel=0.01)


# --- the gas-constant pairing --------------------------------------------------------

def _hydrostatic_density(h: float) -> float:
    """Independent density: quadrature of dp/p = -g0 (1 - beta z) dz / (R0 T_M(z))."""
    log_p = np.log(atm.SEA_LEVEL_PRESSURE_PA)
    bases = atm.LAYER_BASE_M
    for i, h_i in enumerate(bases):
        top = bases[i + 1] if i + 1 < bases.size else np.inf
        if h <= h_i:
            break
        t_i, a = atm.LAYER_MOLECULAR_TEMPERATURE_K[i], atm.LAYER_LAPSE_K_PER_M[i]
        integrand = lambda z: STANDARD_GRAVITY * (1 - atm.BETA * z) / (atm.R0 * (t_i + a * (z - h_i)))  # noqa: E731
        log_p -= quad(integrand, h_i, min(h, top), epsabs=0.0, epsrel=1e-13)[0]
        layer_tm = t_i + a * (h - h_i)
    return float(np.exp(log_p) / (atm.R0 * layer_tm))


@pytest.mark.parametrize("h_km", [30, 80, 150, 400, 700, 1000])
def test_density_equals_independent_hydrostatic_integration(h_km):
    # The closed forms (34)/(38) chained over the layers must equal a direct
    # numerical integration with the consistent R0 and T_M: 1e-9.
    assert atm.standard_atmosphere(h_km * KM).density == pytest.approx(
        _hydrostatic_density(h_km * KM), rel=1e-9
    )


def test_consistent_pairing_is_used_not_the_table_r_column(ussa):
    h = np.array([400.0, 700.0]) * KM
    state = atm.standard_atmosphere(h)
    # rho = p/(R0 T_M) = p M/(8314.32 T): both readings of the consistent pairing, 1e-12.
    np.testing.assert_allclose(state.density, state.pressure / (atm.R0 * state.molecular_temperature), rtol=1e-12)
    np.testing.assert_allclose(
        state.density, state.pressure * state.molar_mass / (UNIVERSAL_GAS_CONSTANT * state.temperature), rtol=1e-12
    )
    # The naive pairing (table R with T_M) is ~1.9x denser at 400 km and ~7x at
    # 700 km (docs/theory.md, Atmosphere); ours is 2.3-3.0x the USSA 1976 at 400 km,
    # the naive one more than 4.5x.
    _, _, naive = atmosphere_seed._seed_profile(h, atm.TABLE_GAS_CONSTANT)
    ratio = naive / state.density
    assert ratio[0] == pytest.approx(1.9, rel=0.05)
    assert ratio[1] == pytest.approx(7.0, rel=0.05)
    assert 2.3 < state.density[0] / ussa[400 * KM][0] < 3.0
    assert naive[0] / ussa[400 * KM][0] > 4.5


def test_pressure_continuous_at_every_layer_base():
    # Base pressures are chained from the layer below: evaluating one ulp below
    # each base (lower layer's formula) and at it (upper layer's) agrees to 1e-9.
    bases = atm.LAYER_BASE_M[1:]
    below = atm.standard_atmosphere(np.nextafter(bases, -np.inf)).pressure
    above = atm.standard_atmosphere(bases).pressure
    np.testing.assert_allclose(below, above, rtol=1e-9)
    np.testing.assert_allclose(atm.layer_base_pressures(), atm.standard_atmosphere(atm.LAYER_BASE_M).pressure, rtol=1e-12)
    assert atm.layer_base_pressures()[0] == 101325.0


def test_kinetic_temperature_continuous_and_molar_mass_from_table():
    # M is linear between table rows, so T = T_M M/M0 has no jumps from 100 km
    # up (the table's own T_M is continuous there to 0.002 K): 2e-5.  M equals
    # the table at its rows.
    bases = atm.LAYER_BASE_M[8:]
    below = atm.standard_atmosphere(np.nextafter(bases, -np.inf)).temperature
    np.testing.assert_allclose(below, atm.standard_atmosphere(bases).temperature, rtol=2e-5)
    np.testing.assert_allclose(atm.standard_atmosphere(atm.LAYER_BASE_M).molar_mass, atm.LAYER_MOLAR_MASS, rtol=1e-15)
    assert atm.standard_atmosphere(1500 * KM).molar_mass == pytest.approx(16.17, rel=1e-12)


# --- sea-level aerothermal constants ---------------------------------------------------

def test_sea_level_aerothermal_quantities():
    s = atm.standard_atmosphere(0.0)
    assert s.speed_of_sound == pytest.approx(340.29, rel=5e-5)    # USSA 1976: 340.294 m/s
    assert s.viscosity == pytest.approx(1.7894e-5, rel=1e-4)      # Sutherland (41)
    assert s.prandtl == pytest.approx(0.71, abs=0.005)           # (42)-(44)
    assert s.mean_free_path == pytest.approx(6.6328e-8, rel=1e-3)  # USSA 1976 table
    assert s.pressure == 101325.0
    assert s.temperature == s.molecular_temperature == 288.15
    assert s.molecule_mass == pytest.approx(4.81e-26, rel=1e-3)   # 28.96 u


def test_scalar_and_array_shapes():
    assert np.ndim(atm.standard_atmosphere(1000.0).density) == 0
    grid = np.linspace(0.0, 600 * KM, 12).reshape(3, 4)
    state = atm.standard_atmosphere(grid)
    for name in ("pressure", "density", "temperature", "mean_free_path", "prandtl"):
        assert np.shape(getattr(state, name)) == (3, 4)
    assert np.all(np.diff(state.density.ravel()) < 0.0)  # density falls monotonically


# --- exponential model ----------------------------------------------------------------

def test_exponential_example_9_2_values():
    # rho0 = 1.752 kg/m^3, H = 6.7 km, to rounding.
    assert atm.exponential_density(0.0) == pytest.approx(1.752, rel=1e-15)
    assert atm.exponential_density(6700.0) == pytest.approx(1.752 / np.e, rel=1e-14)
    # "Excellent correspondence" for 5-50 km (within 13 %), large errors above (> 30 %).
    h = np.linspace(5 * KM, 50 * KM, 91)
    ratio = atm.exponential_density(h) / atm.standard_atmosphere(h).density
    assert np.max(np.abs(ratio - 1.0)) < 0.13
    h_hi = np.linspace(50 * KM, 100 * KM, 51)
    ratio_hi = atm.exponential_density(h_hi) / atm.standard_atmosphere(h_hi).density
    assert np.max(np.abs(ratio_hi - 1.0)) > 0.30


def test_fit_recovers_synthetic_exponential_exactly():
    rho0, scale = atm.fit_exponential(0.0, 80 * KM, n=50, density=lambda h: 2.5 * np.exp(-h / 7300.0))
    assert rho0 == pytest.approx(2.5, rel=1e-10)
    assert scale == pytest.approx(7300.0, rel=1e-10)


def test_fit_over_5_to_50_km_is_near_example_9_2():
    # Least squares on ln(rho) of the standard model: rho0 within 5 %, H within 3 %.
    rho0, scale = atm.fit_exponential(5 * KM, 50 * KM)
    assert rho0 == pytest.approx(1.752, rel=0.05)
    assert scale == pytest.approx(6700.0, rel=0.03)


def test_exponential_state_is_an_isothermal_hydrostatic_gas():
    # T = g0 H / R0; p = rho R0 T; dp/dh = -rho g0 (central difference, 1e-6).
    h = np.array([10 * KM, 30 * KM])
    s = atm.exponential_atmosphere(h)
    np.testing.assert_allclose(s.temperature, STANDARD_GRAVITY * 6700.0 / atm.R0, rtol=1e-15)
    np.testing.assert_allclose(s.pressure, s.density * atm.R0 * s.temperature, rtol=1e-15)
    dh = 1.0
    dpdh = (atm.exponential_atmosphere(h + dh).pressure - atm.exponential_atmosphere(h - dh).pressure) / (2 * dh)
    np.testing.assert_allclose(dpdh, -s.density * STANDARD_GRAVITY, rtol=1e-6)


# --- flow parameters --------------------------------------------------------------------

def test_speed_ratio_identity_and_flow_numbers():
    h = np.array([0.0, 90 * KM, 250 * KM, 400 * KM, 900 * KM])
    s = atm.standard_atmosphere(h)
    v = 7700.0
    f = flow_parameters(s, v, 1.0)
    # s = v sqrt(m/(2kT)) = v / sqrt(2 R0 T_M), 1e-12.
    np.testing.assert_allclose(f.speed_ratio, v / np.sqrt(2 * atm.R0 * s.molecular_temperature), rtol=1e-12)
    np.testing.assert_allclose(f.mach, v / s.speed_of_sound, rtol=1e-15)
    np.testing.assert_allclose(f.reynolds, s.density * v / s.viscosity, rtol=1e-15)
    np.testing.assert_allclose(f.dynamic_pressure, 0.5 * s.density * v**2, rtol=1e-15)
    assert list(f.regime) == ["continuum", "transition", "free-molecular", "free-molecular", "free-molecular"]
    # Mach 1 at the sea-level speed of sound.
    assert flow_parameters(s, s.speed_of_sound, 1.0).mach[0] == pytest.approx(1.0, rel=1e-15)
    assert flow_parameters(atm.standard_atmosphere(0.0), 10.0, 1.0).regime == "continuum"


def test_regime_thresholds():
    s = atm.standard_atmosphere(100 * KM)
    lam = float(s.mean_free_path)
    # Kn exactly at the limits belongs to the outer regimes (>= 10, <= 0.01).
    assert flow_parameters(s, 1.0, lam / 10.0).regime == "free-molecular"
    assert flow_parameters(s, 1.0, lam / 0.01).regime == "continuum"
    assert flow_parameters(s, 1.0, lam).regime == "transition"


# --- NRLMSIS ------------------------------------------------------------------------------

def test_nrlmsis_400km_moderate_activity(monkeypatch):
    import pymsis  # a declared dependency: a missing package must fail this test
    import pymsis.utils

    def no_download(*args, **kwargs):
        raise AssertionError("pymsis tried to look up space-weather data")

    monkeypatch.setattr(pymsis.utils, "get_f107_ap", no_download)
    monkeypatch.setattr(pymsis.utils, "download_f107_ap", no_download)
    monkeypatch.setattr(pymsis.msis, "get_f107_ap", no_download)

    state = atm.nrlmsis(400 * KM, dt.datetime(2024, 3, 20, 12, 0), 0.0, 0.0, f107=150.0, f107a=150.0, ap=4.0)
    # Moderate activity at 400 km: 1e-12 .. 1e-11 kg/m^3, O-dominated (M < 20 g/mol),
    # a thermosphere of 700-1500 K.
    assert 1e-12 < state.density < 1e-11
    assert state.molar_mass < 20.0
    assert 700.0 < state.temperature < 1500.0
    assert state.model == "nrlmsis"
    # Ideal gas and speed-ratio identity hold for its state too (1e-12).
    assert state.pressure == pytest.approx(state.density * UNIVERSAL_GAS_CONSTANT / state.molar_mass * state.temperature, rel=1e-12)
    f = flow_parameters(state, 7670.0, 1.0)
    assert f.speed_ratio == pytest.approx(7670.0 / np.sqrt(2 * atm.R0 * state.molecular_temperature), rel=1e-12)

    # Arrays, numpy datetime64 and an aware datetime give the same answer.
    arr = atm.nrlmsis(
        np.array([200.0, 400.0]) * KM, np.datetime64("2024-03-20T12:00:00.000000000"), 0.0, 0.0, 150.0, 150.0, 4.0
    )
    assert arr.density.shape == (2,)
    assert arr.density[1] == pytest.approx(state.density, rel=1e-12)
    assert arr.density[0] > 10 * arr.density[1]
    aware = dt.datetime(2024, 3, 20, 13, 0, tzinfo=dt.timezone(dt.timedelta(hours=1)))
    assert atm.nrlmsis(400 * KM, aware, 0.0, 0.0, 150.0, 150.0, 4.0).density == pytest.approx(state.density, rel=1e-12)


@pytest.mark.parametrize("missing", ["f107", "f107a", "ap"])
def test_nrlmsis_requires_explicit_space_weather(missing):
    kwargs = {"f107": 150.0, "f107a": 150.0, "ap": 4.0}
    del kwargs[missing]
    with pytest.raises(ValueError, match=f"{missing}.*explicitly"):
        atm.nrlmsis(400 * KM, dt.datetime(2024, 3, 20), 0.0, 0.0, **kwargs)
    with pytest.raises(ValueError, match=missing):
        atm.atmosphere(400 * KM, model="nrlmsis", date="2024-03-20", latitude_deg=0.0, longitude_deg=0.0,
                       **{**kwargs, missing: None})


# --- dispatcher, plotting, bad input -----------------------------------------------------------

def test_dispatcher_models():
    h = np.array([0.0, 20 * KM])
    np.testing.assert_array_equal(atm.atmosphere(h).density, atm.standard_atmosphere(h).density)
    exp = atm.atmosphere(h, model="exponential", rho0=1.2, scale_height=8000.0)
    np.testing.assert_allclose(exp.density, 1.2 * np.exp(-h / 8000.0), rtol=1e-15)
    with pytest.raises(ValueError, match="'seed', 'exponential', 'nrlmsis'"):
        atm.atmosphere(h, model="jacchia")


def test_plot_profile_writes_png_atomically(tmp_path):
    out = plot_profile(0.0, 200 * KM, tmp_path / "profile.png", n=100)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["profile.png"]  # no temp file left


@pytest.mark.parametrize("bad", [-1.0, np.nan, np.inf, 2001 * KM, [0.0, -5.0]])
def test_bad_altitude_raises_naming_altitude(bad):
    with pytest.raises(ValueError, match=r"altitude .*\[0, 2000000\] m"):
        atm.standard_atmosphere(bad)
    with pytest.raises(ValueError, match="altitude"):
        atm.exponential_density(bad)


@pytest.mark.parametrize("speed", [0.0, -7.0, np.nan])
def test_bad_speed_and_length_raise(speed):
    s = atm.standard_atmosphere(400 * KM)
    with pytest.raises(ValueError, match="speed"):
        flow_parameters(s, speed, 1.0)
    with pytest.raises(ValueError, match="length"):
        flow_parameters(s, 7000.0, 0.0)
    with pytest.raises(ValueError, match="scale_height"):
        atm.exponential_density(0.0, scale_height=0.0)
