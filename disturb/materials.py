"""Surface materials: optical and gas-surface properties, and their per-element arrays.

Optical fractions follow the seeds (4.8): of the incident sunlight a fraction
`specular` is reflected specularly, `diffuse` is reflected diffusely (Lambert) and
`absorbed` is absorbed; they sum to 1. In the seeds' notation `gamma = specular + diffuse`
and `rho = specular / gamma`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .cli_choices import MATERIALS
from .errors import DisturbError

REEMISSION = ("none", "insulated", "temperature", "isothermal")


@dataclass(frozen=True)
class Material:
    """Properties of one surface material.

    Attributes
    ----------
    specular, diffuse, absorbed : float
        Fractions of incident radiation reflected specularly, reflected diffusely and
        absorbed; they sum to 1.
    emissivity : float
        Hemispherical infrared emissivity, used for thermal re-emission.
    sigma_n, sigma_t : float
        Schaaf and Chambré normal and tangential momentum accommodation coefficients (3.136)-(3.137).
    wall_temperature : float
        Surface temperature, K; enters the re-emitted molecules' speed and, with
        `reemission = "temperature"`, the thermal radiation force.
    reemission : str
        Thermal re-emission of absorbed sunlight: "none" (nu = 0), "insulated" (nu = 1),
        "temperature" (from `wall_temperature` and `emissivity`), "isothermal".
    accommodation : float
        Energy accommodation coefficient of the diffuse models (Sentman, DRIA, Cook).
    alpha_n : float
        Normal energy accommodation of the CLL model (its tangential momentum
        accommodation is `sigma_t`).
    gas_specular : float
        Fraction of the molecules reflected specularly in Maxwell's model.
    surface_mass : float
        Mean atomic mass of the surface, g/mol, for Goodman's accommodation.
    """

    specular: float = 0.1
    diffuse: float = 0.3
    absorbed: float = 0.6
    emissivity: float = 0.8
    sigma_n: float = 1.0
    sigma_t: float = 1.0
    wall_temperature: float = 300.0
    reemission: str = "none"
    accommodation: float = 1.0
    alpha_n: float = 1.0
    gas_specular: float = 0.0
    surface_mass: float = 65.0


# Built-in materials for `--material NAME` and `disturb init`, beginning-of-life values.
# Solar absorptance (`absorbed`) and IR emittance: Fortescue, Swinerd & Stark (eds.),
# Spacecraft Systems Engineering, 4th ed., Wiley 2011, Table 11.3. How the reflected rest
# splits into specular and diffuse parts is not tabulated there: the split is a typical
# assumption (polished metal and cover glass mostly specular, crinkled blankets mostly
# diffuse, paints Lambertian). Gas-surface values are the same for every material: in LEO
# adsorbed atomic oxygen, not the bulk material, sets the accommodation, which is high with
# nearly diffuse re-emission (Moe & Moe 2011, AIP Conf. Proc. 1333, doi:10.1063/1.3562825;
# Moe, Moe & Wallace 1998, J. Spacecr. Rockets 35(3):266, doi:10.2514/2.3350).
# In the order of `MATERIALS`.
LIBRARY: dict[str, Material] = dict(zip(MATERIALS, (
    Material(specular=0.61, diffuse=0.15, absorbed=0.24, emissivity=0.08),  # aluminium
    Material(specular=0.20, diffuse=0.40, absorbed=0.40, emissivity=0.63),  # mli
    Material(specular=0.09, diffuse=0.03, absorbed=0.88, emissivity=0.80),  # solar-cell
    Material(specular=0.0, diffuse=0.88, absorbed=0.12, emissivity=0.90),  # white-paint
    Material(specular=0.0, diffuse=0.05, absorbed=0.95, emissivity=0.90),  # black-paint
)))
LIBRARY_NOTES: dict[str, str] = dict(zip(MATERIALS, (
    "polished aluminium (alpha 0.24, eps 0.08); reflection 80 % specular (typical)",
    "MLI, aluminised Kapton outer layer, Kapton outside (alpha 0.40, eps 0.63); reflection 1/3 specular (typical)",
    "GaAs solar cells under cover glass (alpha 0.88, eps 0.80); reflection 75 % specular (typical)",
    "white silicate paint, Z-93 type (alpha 0.12, eps 0.90); Lambertian",
    "black polyurethane paint, Z306 type (alpha 0.95, eps 0.90); Lambertian",
)))


def library_material(name: str) -> Material:
    """The built-in material `name` (a key of `LIBRARY`)."""
    if name not in LIBRARY:
        raise DisturbError(
            f"material {name!r} is not built in (built-in materials: {', '.join(LIBRARY)}); "
            "define any other in a configuration: `disturb init MESH` writes one to edit"
        )
    return LIBRARY[name]


@dataclass
class MaterialArrays:
    """Per-element material properties, each an (n,) array (`reemission` as an index into REEMISSION)."""

    specular: np.ndarray
    diffuse: np.ndarray
    absorbed: np.ndarray
    emissivity: np.ndarray
    sigma_n: np.ndarray
    sigma_t: np.ndarray
    wall_temperature: np.ndarray
    reemission: np.ndarray
    accommodation: np.ndarray
    alpha_n: np.ndarray
    gas_specular: np.ndarray
    surface_mass: np.ndarray

    @classmethod
    def from_materials(cls, materials: list[Material], index: np.ndarray) -> "MaterialArrays":
        """Arrays for elements whose material is `materials[index[i]]`."""
        columns = {}
        for f in fields(Material):
            if f.name == "reemission":
                values = np.array([REEMISSION.index(m.reemission) for m in materials])
            else:
                values = np.array([getattr(m, f.name) for m in materials], dtype=float)
            columns[f.name] = values[index]
        return cls(**columns)

    def take(self, index: np.ndarray) -> "MaterialArrays":
        return MaterialArrays(**{f.name: getattr(self, f.name)[index] for f in fields(self)})
