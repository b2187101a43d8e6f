"""TPMC kernels of every gas-surface model, gas mixtures and the environment's accommodation, against the panel method."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.special import erf
import pytest
import trimesh

from disturb.atmosphere import SPECIES_MOLAR_MASS
from disturb.constants import UNIVERSAL_GAS_CONSTANT
from disturb.errors import DisturbError
from disturb.models import aero, draws, gas_surface, tpmc
from disturb.models.accommodation import Accommodation, goodman
from disturb.models.aero import FreeStream
from disturb.models.mixture import mean_molar_mass
from disturb.raytrace import TraceSettings

from .scenes import plate, scene
from .test_tpmc import MOLAR_MASS, TEMPERATURE, X, stream

WALL = 300.0
U = -X[0]
# (kernel, material, speed ratio, incidences in degrees). Where the panel formula is the kernel's exact mean
# (Schaaf-Chambre, Maxwell, CLL at alpha_n = 1, the diffuse models at alpha = 1) at a thermal s = 3, lee side
# included; the models that put the stream speed for each molecule's (Sentman, DRIA, Cook, Newton) in the
# cold-gas limit s = 80, where the difference is O(1/s^2): the normal momentum flux onto a face exceeds its cold-gas
# value by rho c_m^2 / 2 = q / s^2, 3e-4 of the load at 60 degrees (1.25e-3 at s = 40, over the 1e-3 allowed).
CASES = [
    ("schaaf-chambre", {"sigma_n": 0.7, "sigma_t": 0.4}, 3.0, (0.0, 30.0, 60.0, 85.0)),
    ("maxwell", {"gas_specular": 0.3}, 3.0, (0.0, 30.0, 60.0, 85.0)),
    ("cll", {"alpha_n": 1.0, "sigma_t": 0.5}, 3.0, (0.0, 30.0, 60.0, 85.0)),
    ("dria", {"accommodation": 1.0}, 3.0, (0.0, 60.0)),
    ("sentman", {"accommodation": 0.5}, 80.0, (0.0, 30.0, 60.0)),
    ("dria", {"accommodation": 0.5}, 80.0, (0.0, 30.0, 60.0)),
    ("cook", {"accommodation": 0.5}, 80.0, (0.0, 30.0, 60.0)),
    ("newton", {}, 80.0, (0.0, 30.0, 60.0)),
]


def tpmc_force(sc, material, st, kernel, molecules=100_000):
    """(force, its standard errors) of one attitude, flow along +x."""
    out = tpmc.evaluate(sc.tracer, material, X, st, TraceSettings(aero_method="tpmc", molecules=molecules, kernel=kernel), np.zeros(3))
    return out.runs[0].force, out.standard_error["force_aero"][0]


def panel_force(sc, material, st, model):
    """The panel method's total force, flow along +x."""
    lit = sc.tracer.visibility.lit(X)
    loads = aero.surface_loads(sc.areas, sc.centroids, material, lit, X, st, gas_surface.MODELS[model])
    return loads.elements(sc.normals, sc.centroids).force.sum(axis=(0, 1))


@pytest.mark.parametrize("kernel, parameters, s, incidences", CASES, ids=[f"{c[0]}-s{c[2]:g}-{c[1]}" for c in CASES])
def test_flat_plate_equals_the_models_panel_formula(kernel, parameters, s, incidences):
    """A two-sided 1 m^2 plate: every force component within 3 standard errors (plus 1e-3 of the largest, as in
    test_tpmc's Schaaf-Chambre plate: some 80 comparisons here) of the model's (3.163) on its two faces."""
    st = stream(s)
    for incidence in incidences:
        sc = plate(np.radians(incidence))
        material = sc.material(wall_temperature=WALL, **parameters)
        force, se = tpmc_force(sc, material, st, "auto" if kernel == "schaaf-chambre" else kernel)
        expected = np.zeros(3)
        for face in (0, 2):  # front and back
            n = sc.normals[face]
            p_n, p_u = gas_surface.MODELS[kernel].pressures(np.array([X[0] @ n]), s, MOLAR_MASS, TEMPERATURE, material.take([face]))
            expected += st.dynamic_pressure * (p_n[0] * n + p_u[0] * U)
        assert np.linalg.norm(se) < 0.01 * np.linalg.norm(expected), incidence
        assert np.all(np.abs(force - expected) < 3 * se + 1e-3 * np.abs(expected).max()), (incidence, force, expected, se)


def test_kernels_moments_per_molecule():
    """Single-interaction moments, units of beta = 1: DRIA re-emits the energy (1 - alpha) |v|^2 + alpha 2 beta^2
    (energy accommodation per molecule), Sentman with Moe's 2/3; Cook at one speed, mean normal 2/3 of it;
    Newton keeps the tangential velocity; Schaaf-Chambre's normal and tangential parts accommodate independently."""
    r = 400_000
    n = np.tile([0.0, 0.0, 1.0], (r, 1))
    v = np.tile([1.5, 0.0, -2.0], (r, 1))
    v2, alpha = 6.25, 0.4
    one = np.ones(r)
    out = {k: tpmc.scatter(k, v, n, one, np.column_stack([np.full(r, p0), np.full(r, p1)]), draws.generator_state(7))
           for k, p0, p1 in [("dria", alpha, 0.0), ("sentman", alpha, 0.0), ("cook", alpha, 0.0), ("newton", 0.0, 0.0),
                             ("schaaf-chambre", 0.7, 0.4)]}
    energy = lambda k: np.mean(np.sum(out[k] ** 2, axis=1))
    assert energy("dria") == pytest.approx((1 - alpha) * v2 + alpha * 2.0, rel=5e-3)
    assert energy("sentman") == pytest.approx(2.0 * ((1 - alpha) * (2 / 3) * v2 + alpha), rel=5e-3)
    cook = np.sqrt((1 - alpha) * v2 + 1.5 * alpha)
    assert np.allclose(np.linalg.norm(out["cook"], axis=1), cook, rtol=1e-12)
    assert np.mean(out["cook"][:, 2]) == pytest.approx(2.0 / 3.0 * cook, rel=5e-3)
    assert np.array_equal(out["newton"], np.tile([1.5, 0.0, 0.0], (r, 1)))
    sc = out["schaaf-chambre"]
    assert np.mean(sc[:, 2]) == pytest.approx(0.7 * np.sqrt(np.pi) / 2 + 0.3 * 2.0, rel=5e-3)
    assert np.mean(sc[:, 0]) == pytest.approx(0.6 * 1.5, rel=5e-3)
    for k in out:
        assert np.all(out[k][:, 2] >= 0.0), k  # nothing leaves into the wall


MIXTURE = (("O", 0.6), ("N2", 0.4))


def mixture_stream(composition, s_oxygen: float = 3.0, accommodation: Accommodation = Accommodation()) -> FreeStream:
    speed = s_oxygen * np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT * TEMPERATURE / SPECIES_MOLAR_MASS["O"])
    return FreeStream(1e-12, TEMPERATURE, mean_molar_mass(composition), speed, composition, accommodation)


def test_two_species_are_their_mass_weighted_sum():
    """O and N2 by mass 0.6/0.4, plate at 30 degrees: TPMC of the mixture equals 0.6 F(O) + 0.4 F(N2) of single-species
    runs and the panel method's mixture within 3 standard errors; molecules are drawn by mass flow."""
    sc = plate(np.radians(30.0))
    material = sc.material(sigma_n=0.8, sigma_t=0.9, wall_temperature=WALL)
    mixed, se = tpmc_force(sc, material, mixture_stream(MIXTURE), "auto", 150_000)
    parts = [tpmc_force(sc, material, mixture_stream(((k, 1.0),)), "auto") for k, _ in MIXTURE]
    weighted = sum(w * f for (_, w), (f, _) in zip(MIXTURE, parts))
    weighted_se = np.sqrt(sum((w * e) ** 2 for (_, w), (_, e) in zip(MIXTURE, parts)))
    assert np.all(np.abs(mixed - weighted) < 3 * np.hypot(se, weighted_se))
    panel = panel_force(sc, material, mixture_stream(MIXTURE), "schaaf-chambre")
    assert np.all(np.abs(mixed - panel) < 3 * se)
    # The two species differ by more than the errors: the test sees the weighting.
    assert abs(parts[0][0][0] - parts[1][0][0]) > 10 * se[0]
    st = mixture_stream(MIXTURE)
    gas = tpmc._Gas.of(material, st, "schaaf-chambre")
    inflow = gas.inflow(sc.tracer, st.speed * U, st.density)
    # Each species' mass flow onto the plate's two faces: rho_j c_j (Gamma(a_j) + Gamma(-a_j)) A.
    a = (st.speed * U @ sc.normals[0]) / gas.cm
    gamma = lambda x: np.exp(-x * x) / (2 * np.sqrt(np.pi)) + x * (1 + erf(x)) / 2
    flows = st.density * gas.fractions * gas.cm * (gamma(a) + gamma(-a))
    assert inflow.mass_flow == pytest.approx(flows.sum(), rel=1e-12)
    drawn = inflow.sample(200_000, sc.tracer, draws.generator_state(0)).species
    assert np.mean(drawn == 1) == pytest.approx(flows[1] / flows.sum(), abs=3e-3)


@pytest.fixture(scope="module")
def sphere():
    return scene(trimesh.creation.icosphere(subdivisions=4, radius=1.0).triangles, closed=True)


def test_the_per_element_table_is_kept_per_material_and_species(sphere):
    """`_Gas.of`'s per-element table is made once per material, kernel and species (an orbit step, a sweep's chunk,
    finds it): another density shares it, another mixture or material gets its own, and one whose accommodation
    comes from the environment is made for its stream each time."""
    material = sphere.material(gas_specular=0.0, wall_temperature=WALL)
    oxygen = mixture_stream((("O", 1.0),))
    table = tpmc._Gas.of(material, oxygen, "maxwell").elements
    denser = dataclasses.replace(oxygen, density=10 * oxygen.density)
    assert tpmc._Gas.of(material, denser, "maxwell").elements is table
    mixed = tpmc._Gas.of(material, mixture_stream((("O", 0.7), ("N2", 0.3))), "maxwell").elements
    assert mixed is not table and mixed.shape[1] == 4
    other = sphere.material(gas_specular=0.5, wall_temperature=WALL)
    assert np.all(tpmc._Gas.of(other, oxygen, "maxwell").elements[:, 0] == 0.5)
    goodman_o = mixture_stream((("O", 1.0),), accommodation=Accommodation("goodman"))
    first, again = (tpmc._Gas.of(material, goodman_o, "maxwell").elements for _ in range(2))
    assert first is not again and np.array_equal(first, again) and not np.array_equal(first[:, 0], table[:, 0])


def test_environment_accommodation_changes_tpmc_as_the_panel_method(sphere):
    """Maxwell's model on a sphere, s = 3 in O: Goodman's accommodation (alpha 0.57 on surface mass 65) makes 43 % of the
    molecules specular; TPMC's drag moves as the panel method's, each within 3 standard errors."""
    material = sphere.material(gas_specular=0.0, wall_temperature=WALL)
    drag = {}
    for kind in ("fixed", "goodman"):
        st = mixture_stream((("O", 1.0),), accommodation=Accommodation(kind))
        force, se = tpmc_force(sphere, material, st, "maxwell", 60_000)
        drag[kind] = -force[0], se[0], -panel_force(sphere, material, st, "maxwell")[0]
        assert abs(drag[kind][0] - drag[kind][2]) < 3 * se[0], kind
    change = drag["goodman"][0] - drag["fixed"][0]
    assert abs(change - (drag["goodman"][2] - drag["fixed"][2])) < 3 * np.hypot(drag["goodman"][1], drag["fixed"][1])
    assert abs(change) > 10 * drag["fixed"][1]
    assert goodman(16.0, 65.0, 3.6) == pytest.approx(0.571, abs=1e-3)


def test_a_model_without_a_kernel_names_the_key():
    with pytest.raises(DisturbError, match=r"models.gas_surface = 'storch' has no TPMC scattering kernel"):
        tpmc.kernel_name("auto", "storch")
    assert tpmc.kernel_name("auto", "cook") == "cook"
    assert tpmc.kernel_name("specular", "cook") == "specular"
    assert set(gas_surface.MODELS) <= set(tpmc.KERNEL_PARAMETERS)  # every model has its kernel
