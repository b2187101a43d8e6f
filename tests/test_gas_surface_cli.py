"""The gas-surface settings through the configuration and the command line: what `disturb run`
reports, compositions, accommodation from the environment, tables' and orbits' records."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from disturb import table_files
from disturb.atmosphere_nrlmsis import SPECIES_MOLAR_MASS
from disturb.constants import AVOGADRO
from disturb.cli import main
from disturb.models.accommodation import goodman, langmuir

STREAM = "[environment]\ndensity = 2e-12\ntemperature = 900.0\nspeed = 7600.0\n"
MSIS = '[environment]\natmosphere = "nrlmsis"\nf107 = 150.0\nf107a = 150.0\nap = 15.0\naltitude_km = 400.0\n'


def run_json(capsys, path, *sets):
    assert main(["run", str(path), "--aoa", "20", "--aos", "10", "--json", *(a for s in sets for a in ("--set", s))]) == 0
    return json.loads(capsys.readouterr().out)


def test_number_fractions_become_mass_fractions_and_are_reported(capsys, write_config):
    path = write_config(STREAM + '[environment.composition]\nbasis = "number"\nO = 0.5\nN2 = 0.5\n[models]\nsrp = false\n',
                        mesh="sphere.obj")
    out = run_json(capsys, path)
    m_o, m_n2 = SPECIES_MOLAR_MASS["O"], SPECIES_MOLAR_MASS["N2"]
    gs = out["gas_surface"]
    assert gs["model"] == "schaaf-chambre" and gs["composition_source"] == "environment.composition"
    assert gs["composition"]["O"] == pytest.approx(m_o / (m_o + m_n2), rel=1e-12)
    # The explicit stream's molar mass comes from the composition: the number mean.
    assert out["environment"]["molar_mass"] == pytest.approx((m_o + m_n2) / 2, rel=1e-12)


def test_mixture_run_is_the_mass_weighted_sum_of_pure_runs(capsys, write_config):
    """Through the configuration: the force of 30 % O + 70 % N2 by mass at one density is
    0.3 x (pure O) + 0.7 x (pure N2) (DRIA, the materials' fixed accommodation)."""
    base = STREAM + '[models]\nsrp = false\ngas_surface = "dria"\n'
    mix = run_json(capsys, write_config(base + "[environment.composition]\nO = 0.3\nN2 = 0.7\n", mesh="cubesat-3u.obj"))
    alpha = {k: v["accommodation"] for k, v in mix["gas_surface"]["accommodation"]["by_material"].items()}
    pure = {}
    for species in ("O", "N2"):
        text = base + f"[environment.composition]\n{species} = 1.0\n"
        pure[species] = run_json(capsys, write_config(text, mesh="cubesat-3u.obj"))["force"]
    expected = 0.3 * np.array(pure["O"]) + 0.7 * np.array(pure["N2"])
    np.testing.assert_allclose(mix["force"], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    assert set(alpha.values()) == {1.0}  # fixed: the default material's accommodation


def test_langmuir_accommodation_from_the_composition(capsys, write_config):
    path = write_config(STREAM + 'accommodation = "langmuir"\n[environment.composition]\nO = 0.9\nHe = 0.1\n'
                        '[models]\nsrp = false\ngas_surface = "dria"\n[materials.default]\nsurface_mass = 27.0\n',
                        mesh="sphere.obj")
    gs = run_json(capsys, path)["gas_surface"]
    n_o = 2e-12 * 0.9 * 1000.0 * AVOGADRO / SPECIES_MOLAR_MASS["O"]
    mean = 1 / (0.9 / SPECIES_MOLAR_MASS["O"] + 0.1 / SPECIES_MOLAR_MASS["He"])
    expected = float(langmuir(n_o, 900.0, goodman(mean, 27.0, 3.6), 1.44e6))
    assert gs["accommodation"]["kind"] == "langmuir"
    assert gs["accommodation"]["oxygen_density"] == pytest.approx(n_o, rel=1e-12)
    assert gs["accommodation"]["by_material"]["default"]["accommodation"] == pytest.approx(expected, rel=1e-12)


def test_nrlmsis_species_cll_fits_and_table_line(capsys, write_config):
    path = write_config(MSIS + '[models]\nsrp = false\ngas_surface = "cll"\n[materials.default]\nalpha_n = 0.9\n', mesh="sphere.obj")
    gs = run_json(capsys, path)["gas_surface"]
    assert gs["composition_source"] == "NRLMSIS species"
    assert set(gs["composition"]) == set(SPECIES_MOLAR_MASS)
    assert sum(gs["composition"].values()) == pytest.approx(1.0, abs=1e-12)
    assert gs["cll_fit"]["Ar"] == "O2" and gs["cll_fit"]["anomalous_O"] == "O" and gs["cll_fit"]["He"] == "He"
    assert main(["run", str(path)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("gas-surface"))
    assert "cll, accommodation fixed" in line and "alpha_n 0.9" in line and "Ar->O2" in line


def test_orbit_records_accommodation_and_composition_per_step(capsys, write_config, tmp_path):
    path = write_config(MSIS + 'accommodation = "langmuir"\n[models]\nsrp = false\ngas_surface = "dria"\n'
                        "[orbit]\ni_deg = 60.0\ne = 0.05\n", mesh="sphere.obj")
    out = tmp_path / "orbit.nc"
    assert main(["orbit", str(path), "--duration", "2400", "--step", "600", "--out", str(out)]) == 0
    ds = table_files.read_netcdf(out)  # string labels (material, species) are CF label coordinates in the file
    alpha = ds["gas_surface_accommodation"].sel(material="default").values
    o = ds["mass_fraction"].sel(species="O").values
    assert ds.attrs["accommodation"] == "langmuir" and ds.attrs["gas_surface"] == "dria"
    assert np.ptp(alpha) > 1e-4 and np.ptp(o) > 1e-3  # they change along the orbit
    assert np.all((alpha > 0) & (alpha < 1))


def test_sweep_table_carries_the_gas_surface_report(capsys, write_config, tmp_path):
    path = write_config(STREAM + "molar_mass = 16.0\n" + '[models]\nsrp = false\ngas_surface = "maxwell"\n[materials.default]\ngas_specular = 0.25\n',
                        mesh="sphere.obj")
    out = tmp_path / "t.nc"
    assert main(["sweep", str(path), "--aoa", "0:20:10", "--aos", "0:0:1", "--out", str(out)]) == 0
    report = json.loads(xr.open_dataset(out).attrs["gas_surface_json"])
    assert report["model"] == "maxwell" and report["accommodation"]["by_material"]["default"]["gas_specular"] == 0.25
