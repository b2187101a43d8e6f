"""Spacecraft mass properties from configurations: solids, shells, group masses, `disturb info`."""

import re

import numpy as np
import pytest
import trimesh

from disturb.cli import main
from disturb.config import load_config
from disturb.errors import DisturbError
from disturb.spacecraft import build_spacecraft

BUS, PANEL = 2.0, 0.5  # kg, for meshes/two-solids.stl: a 0.1 m cube and a 0.1 x 0.2 m plate
BOX, CENTRE = (1.0, 0.5, 0.25), (0.25, 0.125, -0.0625)
NUMBER = r"[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?"


def box_inertia(mass, extents):
    x, y, z = extents
    return mass / 12.0 * np.diag([y**2 + z**2, x**2 + z**2, x**2 + y**2])


def shifted(inertia, mass, d):
    """Parallel-axis theorem: inertia about a point at -d from the part's centre of mass."""
    d = np.asarray(d, float)
    return inertia + mass * (d @ d * np.eye(3) - np.outer(d, d))


def two_solids_expected():
    """Bus cube (0.1 m, centred at 0) as a solid of BUS kg, panel plate (x 0.05..0.15, y +-0.1, z -0.05) as a shell of PANEL kg."""
    bus_c, panel_c = np.zeros(3), np.array([0.1, 0.0, -0.05])
    com = (BUS * bus_c + PANEL * panel_c) / (BUS + PANEL)
    plate = PANEL / 12.0 * np.diag([0.2**2, 0.1**2, 0.1**2 + 0.2**2])
    inertia = shifted(box_inertia(BUS, (0.1, 0.1, 0.1)), BUS, bus_c - com) + shifted(plate, PANEL, panel_c - com)
    return com, inertia


@pytest.fixture
def box_config(tmp_path, write_config):
    """A closed 1 x 0.5 x 0.25 m box centred at (0.25, 0.125, -0.0625), refined (max_edge 0.2 m).

    Dyadic coordinates: binary STL stores float32, which holds them exactly."""
    mesh = trimesh.creation.box(extents=BOX)
    mesh.apply_translation(CENTRE)
    path = tmp_path / "box.stl"
    mesh.export(path)
    return write_config("mass = 6.0\n[visibility]\nmax_edge = 0.2\n", mesh=path)


def test_closed_box_mesh_is_the_analytic_solid_box(box_config):
    """Inertia and centre of mass from the refined mesh equal the solid box's, to 1e-12 relative."""
    sc = build_spacecraft(load_config(box_config))
    assert len(sc.surface) > 12  # refinement happened; the volume integrals must not care
    expected = box_inertia(6.0, BOX)
    np.testing.assert_allclose(sc.center_of_mass, CENTRE, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sc.inertia, expected, rtol=0, atol=1e-12 * expected.max())
    assert sc.mass_model.startswith("mesh: box.stl 6 kg solid")


def test_open_mesh_is_one_uniform_thin_shell(write_config):
    """plates.obj: two open 1 x 1 m sheets (z = 0 and z = 1) share the mass by area, closed form to 1e-12."""
    sc = build_spacecraft(load_config(write_config("mass = 3.0\n", mesh="plates.obj")))
    centres = np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 1.0]])
    com = centres.mean(axis=0)
    plate = 1.5 / 12.0 * np.diag([1.0, 1.0, 2.0])
    expected = sum(shifted(plate, 1.5, c - com) for c in centres)
    np.testing.assert_allclose(sc.center_of_mass, com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sc.inertia, expected, rtol=0, atol=1e-12)
    assert "3 kg thin shell" in sc.mass_model


@pytest.mark.parametrize("masses", [f"mass = {BUS + PANEL}\n[groups.bus]\nmass = {BUS}\n[groups.panel]\nmass = {PANEL}\n",
                                    f"mass = {BUS + PANEL}\n[groups.panel]\nmass = {PANEL}\n"])
def test_group_masses_combine_by_parallel_axes(write_config, masses):
    """Solid bus + shell panel, both masses given or the bus taking the rest: closed form to 1e-12."""
    sc = build_spacecraft(load_config(write_config(masses, mesh="two-solids.stl")))
    com, inertia = two_solids_expected()
    np.testing.assert_allclose(sc.center_of_mass, com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sc.inertia, inertia, rtol=0, atol=1e-12 * np.abs(inertia).max())
    assert "bus 2 kg solid" in sc.mass_model and "panel 0.5 kg thin shell" in sc.mass_model


def test_open_sheets_beside_a_solid_carry_no_mass_by_default(write_config):
    """No group masses: the closed bus is the whole solid, its centre is the centre of mass, and a warning names the panel."""
    sc = build_spacecraft(load_config(write_config(f"mass = {BUS}\n", mesh="two-solids.stl")))
    np.testing.assert_allclose(sc.center_of_mass, 0.0, atol=1e-12)
    np.testing.assert_allclose(sc.inertia, box_inertia(BUS, (0.1, 0.1, 0.1)), rtol=0, atol=1e-15)
    assert any("the open sheets of panel carry no mass" in w for w in sc.warnings)
    assert f"bus {BUS:g} kg solid" in sc.mass_model and "massless: the open sheets of panel" in sc.mass_model


def test_configured_values_are_kept(write_config):
    inertia = [[2.0, -0.1, 0.05], [-0.1, 3.0, 0.2], [0.05, 0.2, 4.0]]
    text = f"center_of_mass = [0.01, 0.02, 0.03]\ninertia = {inertia}\n"
    sc = build_spacecraft(load_config(write_config(text, mesh="two-solids.stl")))
    np.testing.assert_array_equal(sc.center_of_mass, [0.01, 0.02, 0.03])
    np.testing.assert_array_equal(sc.inertia, inertia)
    assert sc.mass_model == "configuration"


@pytest.mark.parametrize(
    "text, message",
    [
        ("mass = 1.0\n[groups.bus]\nmass = 2.0\n", "spacecraft.mass = 1 kg is less than the group masses"),
        ("mass = 3.0\n[groups.bus]\nmass = 2.0\n[groups.panel]\nmass = 0.5\n", "no other group takes the rest"),
        ("mass = 3.0\n[groups.all]\nbox = [[-1, -1, -1], [1, 1, 1]]\nmass = 3.0\n", "groups.all.mass: group 'all' mixes closed and open"),
        ("[groups.bus]\nmass = -1.0\n", "groups.bus.mass = -1 is out of range"),
    ],
)
def test_inconsistent_masses_are_errors(write_config, text, message):
    with pytest.raises(DisturbError, match=message):
        build_spacecraft(load_config(write_config(text, mesh="two-solids.stl")))


def test_info_prints_mass_inertia_and_principal_axes(box_config, capsys):
    """`disturb info`: principal moments of the box to the 6 printed digits, axes along body x, y, z."""
    assert main(["info", str(box_config)]) == 0
    out = {line[:18].strip(): line[18:] for line in capsys.readouterr().out.splitlines()}
    assert out["mass"].startswith("6 kg (mesh: box.stl 6 kg solid")
    assert "(mass properties of the mesh)" in out["centre of mass"] and "(mass properties of the mesh)" in out["inertia"]
    moments = np.array(re.findall(NUMBER, out["principal moments"].split("kg")[0]), float)
    np.testing.assert_allclose(moments, np.sort(np.diag(box_inertia(6.0, BOX))), rtol=1e-6)
    axes = np.array(re.findall(NUMBER, out["principal axes"]), float).reshape(3, 3)
    np.testing.assert_allclose(np.abs(axes), np.eye(3), atol=1e-6)  # Ixx < Iyy < Izz
