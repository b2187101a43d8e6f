"""Gas-surface interaction models: pressure and shear on one flat element per gas species.

Frame and signs as in `aero`: the flow moves along `u = -d`, an element's incidence is
`c = cos(delta) = d . n`, and a model gives, per unit dynamic pressure of its species
`q_j = rho_j v^2 / 2`, the pressure `p_n` along the outward normal (negative: pushing into
the surface) and the shear `p_u` along `u`: `dF_j = q_j (p_n n + p_u u) dA`. The literature's
flat-plate coefficients convert as `p_n = -C_L / sin(delta)`, `p_u = C_D - cos(delta) C_L / sin(delta)`
(drag along `u`, lift perpendicular to it, away from the normal's side), or from the normal
pressure and shear as `p_n = -C_p + c C_tau / sin(delta)`, `p_u = C_tau / sin(delta)`; every
model's shear is proportional to `sin(delta)`, so nothing is singular at normal incidence.

Every model is one class of the `GasSurfaceModel` protocol; `MODELS` is the registry the
configuration's `models.gas_surface` picks from. The arguments broadcast: speed ratios and
molar masses of shape (J, 1, ...) against cosines (..., n) give one result per species.
docs/theory.md, "Gas-surface interaction", has the equations and sources.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import numpy as np
from ..errors import DisturbError
from ..special import erfc
from ..materials import MaterialArrays

SQRT_PI = np.sqrt(np.pi)


class GasSurfaceModel(Protocol):
    """Pressure and shear per unit dynamic pressure of one species on a flat element.

    The models hold no state: each is a class whose attributes are its constants (plain
    classes: a dataclass costs about a millisecond of start-up to create).
    """

    name: str
    # Whether `accommodate` gives the model an energy accommodation from the environment
    # (`environment.accommodation = "goodman"` or `"langmuir"`).
    uses_accommodation: bool
    # Material keys the model reads (reported with the values used).
    parameters: tuple[str, ...]

    def pressures(self, c: np.ndarray, s: np.ndarray, molar_mass: np.ndarray, temperature: float,
                  material: MaterialArrays) -> tuple[np.ndarray, np.ndarray]:
        """(p_n, p_u) per unit q_j for incidence cosines `c`.

        `s` is the species' speed ratio `v / sqrt(2 k T_i / m_j)`, `molar_mass` its molar mass
        (g/mol), `temperature` the incident gas's kinetic temperature `T_i` (K); the columns
        of `material` broadcast against `c`.
        """
        ...

    def accommodate(self, material: MaterialArrays, alpha: np.ndarray) -> MaterialArrays:
        """`material` with the energy accommodation `alpha` put where this model reads it."""
        ...


def _plate_flux(e, x, f):
    """Number flux onto a plate per unit density and most probable thermal speed from a drifting Maxwellian, `x` the
    drift towards the plate in thermal speeds (Schaaf & Chambre), from `e = exp(-x^2)` and `f = 1 + erf x`:
    `Gamma(x) = int_0^inf w exp(-(w - x)^2) dw / sqrt(pi) = exp(-x^2) / (2 sqrt(pi)) + x (1 + erf x) / 2`
    (`molecules.side_tables` draws molecules on faces by it, in compiled code)."""
    return (e + SQRT_PI * x * f) / (2.0 * SQRT_PI)


def schaaf_chambre(c, s, t, sigma_n, sigma_t):
    """Schaaf and Chambre's normal pressure and shear per unit q, seed (3.164)-(3.165).

    `t = sqrt(T_w / T_i)`. Valid for every element, lee side (`c < 0`) included.
    """
    sc = s * c
    e = np.exp(-(sc**2))
    f = erfc(-sc)  # 1 + erf(sc), without the cancellation that leaves nothing of it on lee faces (sc < -6)
    a = 2.0 - sigma_n - sigma_t
    p_n = -((a / SQRT_PI * sc + 0.5 * sigma_n * t) * e + (a * sc**2 + 1.0 - 0.5 * sigma_n + 0.5 * sigma_n * SQRT_PI * t * sc) * f) / s**2
    p_u = 2.0 * sigma_t / s * _plate_flux(e, sc, f)
    return p_n, p_u


def _fixed(material: MaterialArrays, alpha: np.ndarray) -> MaterialArrays:
    return replace(material, accommodation=alpha)


class SchaafChambre:
    """Schaaf and Chambre's accommodation model with each material's `sigma_n`, `sigma_t`, `wall_temperature`."""

    name = "schaaf-chambre"
    uses_accommodation = False
    parameters = ("sigma_n", "sigma_t", "wall_temperature")

    def pressures(self, c, s, molar_mass, temperature, material):
        t = np.sqrt(material.wall_temperature / temperature)
        return schaaf_chambre(c, s, t, material.sigma_n, material.sigma_t)

    def accommodate(self, material, alpha):
        return material


def _diffuse(c, s, t2):
    """Diffuse re-emission with full momentum accommodation at the re-emission speed `s sqrt(t2)/s`.

    (3.164)'s re-emission terms scale with `t / s = v_r / v`: a diffuse model with speed
    ratio `v_r / v` is (3.164)-(3.165) at `sigma_n = sigma_t = 1` with `t = s v_r / v`.
    """
    one = np.ones_like(t2)
    return schaaf_chambre(c, s, np.sqrt(t2), one, one)


class Sentman:
    """Sentman's diffuse model with energy accommodation `accommodation` (alpha) per material.

    Molecules leave diffusely (full momentum accommodation) at the speed ratio ADBSat uses
    (Sentman 1961, Schamberg's accommodation, Moe's sqrt(2/3) factor):
    `v_r / v = sqrt((2/3) (1 + alpha (T_w / T_k - 1)))`, with `T_k = m v^2 / (3 k) = (2/3) s^2 T_i`
    the temperature of the incident molecules' kinetic energy. `dria` is the same model with
    Doornbos's `sqrt(1/2 ...)` re-emission speed. With `alpha = 1` both are Schaaf and
    Chambre's `sigma_n = sigma_t = 1`.
    """

    name = "sentman"
    uses_accommodation = True
    parameters = ("accommodation", "wall_temperature")
    # The unaccommodated re-emission's (v_r / v)^2 (Moe's 2/3; also the TPMC kernel's, `molecules`).
    kappa = 2.0 / 3.0

    def pressures(self, c, s, molar_mass, temperature, material):
        alpha = material.accommodation
        # t^2 = s^2 (v_r/v)^2 = alpha T_w/T_i + kappa (1 - alpha) s^2.
        return _diffuse(c, s, alpha * material.wall_temperature / temperature + self.kappa * (1.0 - alpha) * s**2)

    accommodate = staticmethod(_fixed)


class DRIA:
    """Diffuse reflection with incomplete energy accommodation `accommodation` (alpha), Doornbos's form.

    Doornbos 2012 (and ADBSat's coeff_DRIA): `v_r / v = sqrt((1/2) [1 + alpha (4 R_j T_w / v^2 - 1)])`,
    `R_j = k / m_j`; since `4 R_j T_w / v^2 = 2 T_w / (s_j^2 T_i)`, this is (3.164)-(3.165)
    at full momentum accommodation with `t^2 = alpha T_w / T_i + (1/2)(1 - alpha) s_j^2`.
    """

    name = "dria"
    uses_accommodation = True
    parameters = ("accommodation", "wall_temperature")
    kappa = 0.5  # Doornbos's (v_r / v)^2 unaccommodated, as `Sentman.kappa`

    def pressures(self, c, s, molar_mass, temperature, material):
        alpha = material.accommodation
        return _diffuse(c, s, alpha * material.wall_temperature / temperature + self.kappa * (1.0 - alpha) * s**2)

    accommodate = staticmethod(_fixed)


# Walker, Mehta & Koller 2014, J. Spacecr. Rockets 51(5):1544, fitted (b, g, e, z) of the CLL
# normal pressure per species; He and H in four bands of alpha_n: (0, 0.5], (0.5, 0.9],
# (0.9, 0.95], (0.95, 1].
CLL_FIT_MOLAR_MASS = np.array([15.9994, 28.0134, 31.9988, 14.0067, 4.002602, 1.00794])  # O, N2, O2, N, He, H
CLL_FIT_SPECIES = ("O", "N2", "O2", "N", "He", "H")
CLL_BANDS = np.array([0.5, 0.9, 0.95])
_same = lambda fit: [fit] * 4  # noqa: E731
CLL_FIT = np.array([
    _same((5.85, 0.20, 0.48, 31.0)),
    _same((6.6, 0.22, 0.48, 35.0)),
    _same((6.3, 0.26, 0.42, 20.5)),
    _same((4.9, 0.32, 0.42, 8.0)),
    [(0.08, 0.52, 4.2, 1.1), (3.45, 0.52, 2.4, 0.93), (3.8, 0.52, 3.4, 1.12), (6.2, 0.38, 3.3, 0.74)],
    [(0.095, 0.465, 2.9, 0.92), (3.45, 0.52, 2.4, 0.93), (3.5, 0.42, 2.0, 0.72), (3.9, 0.195, 1.4, 0.3)],
])


def cll_fit_species(molar_mass: np.ndarray) -> np.ndarray:
    """Index into `CLL_FIT_SPECIES` of the fitted species nearest in molar mass (g/mol).

    Species Walker et al. did not fit take the fit of the nearest mass: anomalous O that of
    O (the same atom), Ar (39.9) that of O2 (32.0), one mean gas that of the nearest species.
    """
    m = np.asarray(molar_mass, dtype=float)
    return np.abs(m[..., None] - CLL_FIT_MOLAR_MASS).argmin(axis=-1)


class CLL:
    """Cercignani-Lampis-Lord closed form of Walker, Mehta & Koller 2014 with each material's
    `alpha_n` (normal energy accommodation) and `sigma_t` (tangential momentum accommodation).

    With `x = s c`: `Gamma1 = [x e^(-x^2) + (sqrt(pi)/2)(1 + 2 x^2)(1 + erf x)] / sqrt(pi)`,
    `Gamma2 = [e^(-x^2) + sqrt(pi) x (1 + erf x)] / sqrt(pi)`, shear `C_tau = sigma_t sin(delta) Gamma2 / s`,
    normal pressure (alpha_n < 1) `C_p = [(1 + sqrt(1 - alpha_n)) Gamma1 + (1/2) exp(-b (1 - alpha_n)^g)
    (T_w/T_i)^e (z/s) sqrt(T_w/T_i) sqrt(pi) Gamma2] / s^2`, and at `alpha_n = 1` Schaaf and
    Chambre's normal pressure with `sigma_n = 1`. From the environment's energy
    accommodation alpha, `alpha_n = 2 alpha - sigma_t (2 - sigma_t)` (alpha the mean of the
    normal and tangential energy accommodations, Walker 2014), kept in [0, 1].
    """

    name = "cll"
    uses_accommodation = True
    parameters = ("alpha_n", "sigma_t", "wall_temperature")

    def pressures(self, c, s, molar_mass, temperature, material):
        alpha_n, sigma_t = material.alpha_n, material.sigma_t
        ratio = material.wall_temperature / temperature
        x = s * c
        e, f = np.exp(-(x**2)), erfc(-x)  # 1 + erf(x)
        gamma1 = (x * e + 0.5 * SQRT_PI * (1.0 + 2.0 * x**2) * f) / SQRT_PI
        gamma2 = 2.0 * _plate_flux(e, x, f)
        b, g, ex, z = np.moveaxis(CLL_FIT[cll_fit_species(molar_mass), np.searchsorted(CLL_BANDS, alpha_n)], -1, 0)
        rest = 1.0 - alpha_n
        fitted = np.exp(-b * rest**g) * ratio**ex * (z / s)
        # At alpha_n = 1 the fit gives way to Schaaf and Chambre's sigma_n = 1 (Walker 2014).
        factor = np.where(alpha_n < 1.0, fitted, 1.0)
        c_p = ((1.0 + np.sqrt(rest)) * gamma1 + 0.5 * factor * np.sqrt(ratio) * SQRT_PI * gamma2) / s**2
        p_u = sigma_t * gamma2 / s
        return c * p_u - c_p, p_u

    def accommodate(self, material, alpha):
        sigma_t = material.sigma_t
        return replace(material, alpha_n=np.clip(2.0 * alpha - sigma_t * (2.0 - sigma_t), 0.0, 1.0))


class Newton:
    """Newton's impact law: `C_p = 2 cos^2(delta)` on the windward side, no shear, 0 on the lee side.

    The incident normal momentum is absorbed and none is re-emitted (ADBSat's coeff_newton);
    the hyperthermal limit of specular reflection would be twice that (`maxwell` with
    `gas_specular = 1` at a large speed ratio).
    """

    name = "newton"
    uses_accommodation = False
    parameters = ()

    def pressures(self, c, s, molar_mass, temperature, material):
        front = np.maximum(c, 0.0)
        p_n = -2.0 * front**2
        return p_n, np.zeros_like(p_n)

    def accommodate(self, material, alpha):
        return material


class Cook:
    """Cook's hyperthermal diffuse model with energy accommodation `accommodation` (alpha).

    Koppenwallner 2008 (ADBSat's coeff_cook): `C_D = 2 c (1 + (2/3) c sqrt(1 + alpha (T_w/T_k - 1)))`,
    `C_L = (4/3) sin(delta) c sqrt(1 + alpha (T_w/T_k - 1))`, `T_k = m v^2 / (3 k) = (2/3) s^2 T_i`;
    0 on the lee side (no thermal motion in the hyperthermal limit).
    """

    name = "cook"
    uses_accommodation = True
    parameters = ("accommodation", "wall_temperature")

    def pressures(self, c, s, molar_mass, temperature, material):
        alpha = material.accommodation
        ratio = 1.5 * material.wall_temperature / (s**2 * temperature)
        front = np.maximum(c, 0.0)
        return -(4.0 / 3.0) * front * np.sqrt(1.0 + alpha * (ratio - 1.0)), 2.0 * front

    accommodate = staticmethod(_fixed)


class Maxwell:
    """Maxwell's model: a fraction `gas_specular` of the molecules is reflected specularly,
    the rest diffusely with full accommodation at the wall temperature.

    (3.164)-(3.165) are linear in `sigma_n`, `sigma_t`: the split is Schaaf and Chambre's
    model with `sigma_n = sigma_t = 1 - gas_specular`. The environment's energy accommodation
    is the diffuse fraction.
    """

    name = "maxwell"
    uses_accommodation = True
    parameters = ("gas_specular", "wall_temperature")

    def pressures(self, c, s, molar_mass, temperature, material):
        diffuse = 1.0 - material.gas_specular
        return schaaf_chambre(c, s, np.sqrt(material.wall_temperature / temperature), diffuse, diffuse)

    def accommodate(self, material, alpha):
        return replace(material, gas_specular=1.0 - alpha)


MODELS: dict[str, GasSurfaceModel] = {m.name: m for m in (SchaafChambre(), Sentman(), DRIA(), CLL(), Newton(), Cook(), Maxwell())}


def gas_surface_model(name: str) -> GasSurfaceModel:
    """The model registered as `name` in `MODELS`."""
    if name not in MODELS:
        raise DisturbError(f"models.gas_surface = {name!r}: unknown model (expected one of {', '.join(MODELS)})")
    return MODELS[name]
