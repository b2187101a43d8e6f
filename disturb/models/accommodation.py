"""Energy accommodation from the environment: Goodman's lattice model and Langmuir oxygen coverage.

`environment.accommodation` chooses where the energy accommodation alpha of the gas-surface
models that use one (`GasSurfaceModel.uses_accommodation`) comes from:

- "fixed": each material's own value (`accommodation`, `alpha_n`, `gas_specular`);
- "goodman": Goodman's clean-surface value `alpha = K_s mu / (1 + mu)^2`, `mu = m_gas / m_s`,
  the mixture's mean molecular mass over the material's `surface_mass` (Goodman's lattice
  formula as used by ADBSat's accom_goodman and Walker, Mehta & Koller 2014);
- "langmuir": the surface partly covered by adsorbed atomic oxygen, fully accommodating:
  `theta = K P_O / (1 + K P_O)`, `P_O = n_O k T_i` (Torr), `alpha = theta + (1 - theta) alpha_goodman`,
  with Walker 2014's `K = 1.44e6 /Torr` for DRIA (Pilinski, Argrow & Palo 2010 form); not
  ADBSat's SESAM variant with an energy-dependent K and the ram pressure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import BOLTZMANN

TORR = 101325.0 / 760.0  # Pa


def goodman(gas_molar_mass: float, surface_mass: np.ndarray, ks: float) -> np.ndarray:
    """Goodman's `K_s mu / (1 + mu)^2` with `mu` the gas over the surface atomic mass (both g/mol)."""
    mu = gas_molar_mass / np.asarray(surface_mass, dtype=float)
    return ks * mu / (1.0 + mu) ** 2


def langmuir(oxygen_density: float, temperature: float, clean: np.ndarray, k: float) -> np.ndarray:
    """Accommodation of a surface with Langmuir atomic-oxygen coverage.

    Parameters
    ----------
    oxygen_density : float
        Atomic-oxygen number density, 1/m^3.
    temperature : float
        Kinetic temperature of the gas, K (the partial pressure is `n_O k T`).
    clean : ndarray
        Accommodation of the clean surface (Goodman's).
    k : float
        Langmuir constant, 1/Torr.
    """
    kp = k * oxygen_density * BOLTZMANN * temperature / TORR
    theta = kp / (1.0 + kp)
    return theta + (1.0 - theta) * np.asarray(clean, dtype=float)


@dataclass(frozen=True)
class Accommodation:
    """Where the energy accommodation comes from (`environment.accommodation` and its parameters).

    Attributes
    ----------
    kind : str
        One of `cli_choices.ACCOMMODATION`.
    goodman_ks : float
        Goodman's `K_s`, 2.4 (ADBSat) to 3.6 (Walker 2014).
    langmuir_k : float
        Langmuir constant `K`, 1/Torr.
    """

    kind: str = "fixed"
    goodman_ks: float = 3.6
    langmuir_k: float = 1.44e6

    def energy(self, surface_mass: np.ndarray, molar_mass: float, oxygen_density: float | None,
               temperature: float) -> np.ndarray | None:
        """Alpha for surfaces of atomic mass `surface_mass` (g/mol) in a gas of mean `molar_mass`;
        None with "fixed" (the materials' own values hold).

        `oxygen_density` (1/m^3) is needed by "langmuir" only; the caller checks it is known.
        """
        if self.kind == "fixed":
            return None
        alpha = goodman(molar_mass, surface_mass, self.goodman_ks)
        if self.kind == "langmuir":
            alpha = langmuir(oxygen_density, temperature, alpha, self.langmuir_k)
        return np.clip(alpha, 0.0, 1.0)
