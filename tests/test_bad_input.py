"""Bad input: one line on stderr naming the file, key or value, exit status 2, no traceback."""

from __future__ import annotations

import pytest

from disturb.cli import main



def _error(capsys, argv) -> str:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("disturb: error: ")
    assert "Traceback" not in captured.err
    return lines[0]


def test_missing_mesh_file(capsys, write_config, tmp_path):
    path = write_config("", mesh=tmp_path / "nowhere.stl")
    assert "nowhere.stl: mesh file not found" in _error(capsys, ["info", str(path)])


def test_file_that_is_not_a_mesh(capsys, write_config, tmp_path):
    bogus = tmp_path / "bogus.stl"
    bogus.write_bytes(b"\x00\x01 this is not an STL file at all")
    msg = _error(capsys, ["info", str(write_config("", mesh=bogus))])
    assert "bogus.stl" in msg


def test_text_file_is_not_a_mesh(capsys, write_config, tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("hello")
    assert "not a mesh file" in _error(capsys, ["info", str(write_config("", mesh=notes))])


def test_empty_mesh(capsys, write_config, tmp_path):
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing here\n")
    msg = _error(capsys, ["info", str(write_config("", mesh=empty))])
    assert "empty.obj" in msg and "no triangles" in msg


def test_nan_vertices(capsys, write_config, tmp_path):
    bad = tmp_path / "nan.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    msg = _error(capsys, ["info", str(write_config("", mesh=bad))])
    assert "nan.obj" in msg and ("non-finite" in msg or "cannot read" in msg)


def test_unknown_key(capsys, write_config):
    path = write_config("[visibility]\nsampels = 4\n", mesh="sphere.obj")
    msg = _error(capsys, ["info", str(path)])
    assert "visibility.sampels: unknown key" in msg and "samples" in msg


def test_unknown_section(capsys, write_config):
    assert "unknown section" in _error(capsys, ["info", str(write_config("[enviroment]\n", mesh="sphere.obj"))])


def test_fractions_that_do_not_sum_to_one(capsys, write_config):
    path = write_config("[materials.foil]\nspecular = 0.5\ndiffuse = 0.4\nabsorbed = 0.3\n", mesh="sphere.obj")
    msg = _error(capsys, ["info", str(path)])
    assert "materials.foil" in msg and "sum to 1" in msg


def test_negative_wall_temperature(capsys, write_config):
    path = write_config("[materials.default]\nwall_temperature = -10\n", mesh="sphere.obj")
    msg = _error(capsys, ["info", str(path)])
    assert "materials.default.wall_temperature = -10 is out of range" in msg


def test_wrong_type(capsys, write_config):
    path = write_config('[visibility]\nsamples = "many"\n', mesh="sphere.obj")
    assert "visibility.samples" in _error(capsys, ["info", str(path)])


def test_samples_not_square(capsys, write_config):
    path = write_config("[visibility]\nsamples = 10\n", mesh="sphere.obj")
    assert "square number" in _error(capsys, ["run", str(path)])


def test_missing_config(capsys, tmp_path):
    assert "configuration file not found" in _error(capsys, ["info", str(tmp_path / "none.toml")])


def test_invalid_toml(capsys, tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[spacecraft\nmesh = 1\n")
    assert "not valid TOML" in _error(capsys, ["info", str(path)])


def test_bad_set_override(capsys, write_config):
    path = write_config("", mesh="sphere.obj")
    assert "--set" in _error(capsys, ["run", str(path), "--set", "models.aero"])
    msg = _error(capsys, ["run", str(path), "--set", "models.aero=maybe"])
    assert "models.aero" in msg and "true or false" in msg


def test_group_not_in_mesh(capsys, write_config):
    path = write_config('[groups.solar_wing]\nmaterial = "default"\n', mesh="sphere.obj")
    msg = _error(capsys, ["info", str(path)])
    assert "groups.solar_wing" in msg and "sphere" in msg


def test_undefined_material(capsys, write_config):
    path = write_config('[groups.sphere]\nmaterial = "gold"\n', mesh="sphere.obj")
    assert "material 'gold' is not defined" in _error(capsys, ["info", str(path)])


@pytest.mark.parametrize(
    "flags, words",
    [(["--quat", "1,0,0"], "--quat"), (["--quat", "2,0,0,0"], "unit norm"), (["--aoa", "5", "--quat", "1,0,0,0"], "one attitude")],
)
def test_bad_attitude_flags(capsys, write_config, flags, words):
    path = write_config("", mesh="sphere.obj")
    assert words in _error(capsys, ["run", str(path), *flags])


@pytest.mark.parametrize(
    "setting, words",
    [("radiation.bounces=0", "radiation.bounces = 0 is out of range [1, 100]"),
     ("tpmc.molecules=0", "tpmc.molecules = 0 is out of range [1, inf]"),
     ("tpmc.molecules=-100", "tpmc.molecules = -100 is out of range"),
     ("tpmc.standard_error=0", "tpmc.standard_error = 0 is out of range (0, 1]"),
     ("tpmc.standard_error=-0.01", "tpmc.standard_error = -0.01 is out of range"),
     ("models.aero_method=dsmc", "expected one of panel, tpmc"),
     ("tpmc.kernel=dria", "expected one of maxwell, cll, specular")],
)
def test_bad_reflection_settings(capsys, write_config, setting, words):
    path = write_config("", mesh="sphere.obj")
    assert words in _error(capsys, ["run", str(path), "--set", setting])
