"""Gas mixtures: composition by species, and a model's pressures summed over species by mass.

A mixture's element force is `dF = sum_j q_j (p_n,j n + p_u,j u) dA` with `q_j = rho_j v^2 / 2`:
per unit of the total `q` the species' pressures weigh by their mass fractions `rho_j / rho`,
each at its own speed ratio `s_j = v sqrt(m_j / (2 k T_i))`. A composition is a tuple of
(species, mass fraction) pairs; the empty tuple is one mean gas of the free stream's molar mass.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..atmosphere_nrlmsis import SPECIES_MOLAR_MASS
from ..constants import AVOGADRO, UNIVERSAL_GAS_CONSTANT
from ..errors import DisturbError
from ..materials import Material, MaterialArrays
from .gas_surface import CLL, CLL_FIT_SPECIES, GasSurfaceModel, cll_fit_species

if TYPE_CHECKING:
    from .aero import FreeStream

Composition = tuple[tuple[str, float], ...]
BASES = ("mass", "number")
# Grid step in `x = s c` of the tables mixtures interpolate from: cubic interpolation through
# four nodes errs by about 0.05 (h s)^4 |f^(4)| / s^4, below 1e-11 of the pressures here.
TABLE_STEP_X = 2.5e-3
TABLE_INTERVALS = (512, 32_768)  # on each side of c = 0
# One sort of a projection of the material rows finds the distinct materials (`_distinct`).
_PROJECTION = np.sqrt(np.array([2.0, 3.0, 5.0, 7.0, 11.0, 13.0]))
# Tables of recent (model, stream, materials): the batches of a sweep share one.
_TABLES: dict = {}
_TABLES_LOCK = threading.Lock()
CACHED_TABLES = 8


def lagrange(nodes: tuple[int, ...]) -> np.ndarray:
    """(4, 4) matrix taking values at the integer `nodes` to the coefficients, in powers of
    t, of the cubic through them (row k: the basis polynomial of node k)."""
    # np.poly (highest power first) rather than np.polynomial, whose import costs a tenth of
    # `disturb run`'s own; on integer roots both are exact.
    return np.array([np.poly([m for m in nodes if m != k])[::-1] / np.prod([k - m for m in nodes if m != k])
                     for k in nodes])


# Interval [c_i, c_i+1] uses nodes i-1..i+2, except on either side of c = 0, whose stencils
# stay on their side: i-2..i+1 just below, i..i+3 just above.
LAGRANGE = {offset: lagrange(tuple(range(offset, offset + 4))) for offset in (-2, -1, 0)}


def parse_composition(table: object, name: str, where) -> Composition:
    """`[environment.composition]` as mass fractions: species names with fractions, and
    `basis = "mass"` (default) or `"number"`; the fractions must sum to 1 within 1e-3
    (they are then scaled to sum to 1 exactly).
    """
    if isinstance(table, tuple):  # its own result (TOML has no tuples): a validated configuration validated again
        return table
    if not isinstance(table, dict):
        raise DisturbError(f"{where(name)} = {table!r}: expected a table of species fractions, e.g. {{O = 0.7, N2 = 0.3}}")
    basis = table.get("basis", "mass")
    if basis not in BASES:
        raise DisturbError(f"{where(name + '.basis')} = {basis!r}: expected one of {', '.join(BASES)}")
    fractions = {}
    for species, value in table.items():
        if species == "basis":
            continue
        if species not in SPECIES_MOLAR_MASS:
            raise DisturbError(f"{where(f'{name}.{species}')}: unknown species (expected some of {', '.join(SPECIES_MOLAR_MASS)}, or basis)")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
            raise DisturbError(f"{where(f'{name}.{species}')} = {value!r}: expected a fraction in [0, 1]")
        fractions[species] = float(value)
    total = sum(fractions.values())
    if abs(total - 1.0) > 1e-3:
        raise DisturbError(f"{where(name)}: the {basis} fractions sum to {total:.6g}; they must sum to 1")
    if basis == "number":
        fractions = {k: v * SPECIES_MOLAR_MASS[k] for k, v in fractions.items()}
    total = sum(fractions.values())
    return tuple((k, v / total) for k, v in fractions.items() if v > 0.0)


def from_number_densities(densities: dict[str, float]) -> Composition:
    """Mass fractions from number densities (1/m^3) by species, e.g. NRLMSIS's."""
    mass = {k: float(n) * SPECIES_MOLAR_MASS[k] for k, n in densities.items()}
    total = sum(mass.values())
    return tuple((k, m / total) for k, m in mass.items() if m > 0.0)


def mean_molar_mass(composition: Composition) -> float:
    """Number-mean molar mass `1 / sum_j (w_j / M_j)`, g/mol."""
    return 1.0 / sum(w / SPECIES_MOLAR_MASS[k] for k, w in composition)


def number_density(composition: Composition, density: float, species: str) -> float | None:
    """Number density (1/m^3) of `species` in a gas of `density` (kg/m^3); None when not given."""
    w = dict(composition).get(species)
    if w is None:
        return None
    return density * w * 1000.0 * AVOGADRO / SPECIES_MOLAR_MASS[species]


def accommodated(model: GasSurfaceModel, stream: "FreeStream", material: MaterialArrays) -> MaterialArrays:
    """`material` with the stream's energy accommodation, if any, in the model's parameter."""
    alpha = stream.energy_accommodation(material.surface_mass) if model.uses_accommodation else None
    return material if alpha is None else model.accommodate(material, alpha)


def _distinct(material: MaterialArrays, columns: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of the material `columns`, and each element's row."""
    if not columns:  # a model without material parameters: one row for every element
        return np.zeros((1, 0)), np.zeros(len(material.sigma_n), np.intp)
    stacked = np.column_stack([np.asarray(getattr(material, k), dtype=float) for k in columns])
    # One sort of a projection of the rows instead of a sort of the rows (np.unique(axis=0)
    # is ~100x slower on 100k elements); a collision of two projections is caught below.
    _, first, inverse = np.unique(stacked @ _PROJECTION[: len(columns)], return_index=True, return_inverse=True)
    rows = stacked[first]
    if not np.array_equal(rows[inverse], stacked):
        rows, inverse = np.unique(stacked, axis=0, return_inverse=True)
    return rows, inverse.ravel()


class Pressures:
    """`(p_n, p_u)` per unit total `q` of a free stream's gas on chosen elements.

    With one species, or fewer element-directions than a table has nodes, every species is
    evaluated directly; otherwise the mass-weighted sum is tabulated once per distinct
    material over `c` in [-1, 1] and interpolated by cubics through four nodes, so nine
    species cost what one does. `c = 0` is a node and no stencil crosses it: the
    hyperthermal models' kink at grazing incidence is reproduced exactly.

    Parameters
    ----------
    model : GasSurfaceModel
        The gas-surface interaction.
    stream : FreeStream
        Free stream with its composition and accommodation settings.
    material : MaterialArrays
        Per-element material; the environment's accommodation, if any, replaces the model's
        parameter in it (`accommodated`).
    """

    def __init__(self, model: GasSurfaceModel, stream: "FreeStream", material: MaterialArrays, pairs: int | None = None):
        self.model, self.temperature = model, stream.temperature
        molar_mass, self.weights = stream.species_molar_mass, stream.mass_fractions
        self.molar_mass = molar_mass
        self.speed_ratio = stream.speed / np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT / molar_mass * stream.temperature)
        self.accommodated = accommodated(model, stream, material)
        self._table = None
        if len(self.weights) == 1:
            return
        points = 2 * int(np.clip(np.ceil(self.speed_ratio.max() / TABLE_STEP_X), *TABLE_INTERVALS)) + 1  # odd: c = 0 a node
        # A table costs about what `points` cosines per material cost directly: worth it only
        # for more element-direction `pairs` than that (a sweep, not one orbit step).
        if pairs is not None and pairs < 2 * points:
            return
        rows, self._row = _distinct(self.accommodated, model.parameters)
        if pairs is not None and pairs < 2 * points * len(rows):
            return
        self._points, self._step = points, 2.0 / (points - 1)
        key = (model, stream, rows.tobytes(), points)
        with _TABLES_LOCK:  # sweeps evaluate chunks from several threads
            if key not in _TABLES:
                while len(_TABLES) >= CACHED_TABLES:
                    _TABLES.pop(next(iter(_TABLES)))
                _TABLES[key] = self._tabulate(rows)
            self._table = _TABLES[key]

    def __call__(self, c: np.ndarray, elements) -> tuple[np.ndarray, np.ndarray]:
        """Pressures at cosines `c` of the elements `elements` (a slice or indices broadcasting with `c`)."""
        if self._table is not None:
            return self._interpolate(c, elements)
        material = self.accommodated.take(elements)
        if len(self.weights) == 1:
            return self.model.pressures(c, self.speed_ratio[0], self.molar_mass[0], self.temperature, material)
        p_n = p_u = 0.0
        for w, s, m in zip(self.weights, self.speed_ratio, self.molar_mass):
            n_j, u_j = self.model.pressures(c, s, m, self.temperature, material)
            p_n, p_u = p_n + w * n_j, p_u + w * u_j
        return p_n, p_u

    def _tabulate(self, rows: np.ndarray) -> np.ndarray:
        """(2, 4, materials x intervals) cubic coefficients of p_n and p_u per interval of the grid."""
        points, columns = self._points, self.model.parameters
        distinct = replace(self.accommodated.take(np.zeros(len(rows), int)), **{k: rows[:, i, None] for i, k in enumerate(columns)})
        # A margin node either side of [-1, 1] gives every interval its four-point stencil.
        c = np.linspace(-1.0 - self._step, 1.0 + self._step, points + 2)
        shape = (-1, 1, 1)
        p_n, p_u = self.model.pressures(c, self.speed_ratio.reshape(shape), self.molar_mass.reshape(shape),
                                        self.temperature, distinct)
        w = self.weights.reshape(shape)
        summed = [np.broadcast_to(w * p, (len(w), len(rows), points + 2)).sum(axis=0) for p in (p_n, p_u)]
        # Per interval [c_i, c_i+1], t in [0, 1]: the cubic through its stencil (node k of the
        # grid is k + 1 of the margined one).
        zero = (points - 1) // 2
        tables = []
        for p in summed:
            nodes = np.lib.stride_tricks.sliding_window_view(p, 4, axis=-1)
            coefficients = nodes[:, : points - 1] @ LAGRANGE[-1]
            coefficients[:, zero - 1] = nodes[:, zero - 2] @ LAGRANGE[-2]
            coefficients[:, zero] = nodes[:, zero + 1] @ LAGRANGE[0]
            tables.append(np.moveaxis(coefficients, -1, 0).reshape(4, -1))
        return np.stack(tables)

    def _interpolate(self, c, elements):
        u = (c + 1.0) / self._step
        i = np.minimum(u.astype(np.intp), self._points - 2)  # c in [-1, 1]: u >= 0, truncation is floor
        t = u - i
        if len(self._table[0, 0]) > self._points - 1:  # several materials
            i = i + self._row[elements] * (self._points - 1)
        out = []
        for a0, a1, a2, a3 in self._table:
            out.append(((np.take(a3, i) * t + np.take(a2, i)) * t + np.take(a1, i)) * t + np.take(a0, i))
        return out[0], out[1]


def describe(model: GasSurfaceModel, stream: "FreeStream", materials: dict[str, Material], source: str) -> dict:
    """What a run used: the model, the accommodation and the parameters per material, the gas.

    JSON-ready: `{"model", "accommodation": {"kind", ..., "by_material": {name: {key: value}}},
    "composition": {species: mass fraction}, "composition_source", "cll_fit"}`; `source` says where
    the composition came from. `cll_fit` (CLL only) names the fitted species each species uses.
    """
    names = list(materials)
    arrays = MaterialArrays.from_materials([materials[k] for k in names], np.arange(len(names)))
    used = accommodated(model, stream, arrays)
    acc = stream.accommodation
    accommodation: dict = {"kind": acc.kind if model.uses_accommodation else "fixed"}
    if accommodation["kind"] != "fixed":
        accommodation["goodman_ks"] = acc.goodman_ks
        if acc.kind == "langmuir":
            accommodation.update(langmuir_k=acc.langmuir_k, oxygen_density=stream.oxygen_density)
    accommodation["by_material"] = {k: {p: float(getattr(used, p)[i]) for p in model.parameters} for i, k in enumerate(names)}
    out = {"model": model.name, "accommodation": accommodation,
           "composition": dict(stream.composition) or {"mean": 1.0},
           "composition_source": source}
    if isinstance(model, CLL):
        out["cll_fit"] = {k: CLL_FIT_SPECIES[i] for k, i in zip(stream.species, cll_fit_species(stream.species_molar_mass))}
    return out


def summary(report: dict) -> str:
    """One line of `describe`'s report for the terminal."""
    acc = report["accommodation"]
    params = "; ".join(f"{name} " + ", ".join(f"{k} {v:.4g}" for k, v in values.items())
                       for name, values in acc["by_material"].items() if values)
    gas = ", ".join(f"{k} {w:.3g}" for k, w in report["composition"].items())
    fits = report.get("cll_fit")
    fit = f"; CLL fits {', '.join(f'{k}->{v}' for k, v in fits.items() if k != v)}" if fits and any(k != v for k, v in fits.items()) else ""
    return f"{report['model']}, accommodation {acc['kind']}{': ' + params if params else ''}; gas by mass {gas} ({report['composition_source']}){fit}"
