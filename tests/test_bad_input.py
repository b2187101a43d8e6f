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


def test_set_reads_quoted_names_as_toml_does(capsys, write_config, tmp_path):
    """A group whose name has a dot (Blender's `panel.001`) is set through `--set` with its name quoted, as in TOML;
    a key TOML cannot read is a one-line error naming it."""
    from disturb.config import load_config

    mesh = tmp_path / "dotted.obj"
    mesh.write_text((MESHES / "sphere.obj").read_text().replace("o sphere", "o panel.001", 1))
    path = write_config('[groups."panel.001"]\nmaterial = "default"\n', mesh=mesh)
    config = load_config(path, ['groups."panel.001".two_sided=true', 'groups."panel.001".material="mli"'])
    assert config["groups"]["panel.001"]["two_sided"] is True and config["groups"]["panel.001"]["material"] == "mli"
    msg = _error(capsys, ["run", str(path), "--set", 'groups."panel.001.material=mli'])
    assert "is not a dotted key" in msg and 'groups."panel.001.material' in msg
    # Errors name the key as it is set: quoted (the sphere is closed, two_sided is for sheets).
    msg = _error(capsys, ["info", str(path), "--set", 'groups."panel.001".two_sided=true'])
    assert 'groups."panel.001".two_sided: group ' in msg


def test_group_not_in_mesh(capsys, write_config):
    path = write_config('[groups.solar_wing]\nmaterial = "default"\n', mesh="sphere.obj")
    msg = _error(capsys, ["info", str(path)])
    assert "groups.solar_wing" in msg and "sphere" in msg


def test_undefined_material(capsys, write_config):
    path = write_config('[groups.sphere]\nmaterial = "gold"\n', mesh="sphere.obj")
    msg = _error(capsys, ["info", str(path)])
    assert "material 'gold' is neither defined (materials: none defined) nor built in (aluminium, mli" in msg


@pytest.mark.parametrize(
    "flags, words",
    [(["--quat", "1,0,0"], "--quat"), (["--quat", "2,0,0,0"], "unit norm"), (["--aoa", "5", "--quat", "1,0,0,0"], "one attitude")],
)
def test_bad_attitude_flags(capsys, write_config, flags, words):
    path = write_config("", mesh="sphere.obj")
    assert words in _error(capsys, ["run", str(path), *flags])


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('[models]\ngas_surface = "dsmc"\n', ["models.gas_surface = 'dsmc'", "dria", "cll"]),
        ("[materials.default]\nalpha_n = 1.5\n", ["materials.default.alpha_n = 1.5 is out of range [0, 1]"]),
        ("[materials.default]\ngas_specular = -0.1\n", ["materials.default.gas_specular = -0.1 is out of range"]),
        ("[materials.default]\nsurface_mass = 0\n", ["materials.default.surface_mass = 0 is out of range (0, 1000]"]),
        ('[models]\ngas_surface = "dria"\n[environment]\naccommodation = "goodman"\ngoodman_ks = 5\n',
         ["environment.goodman_ks = 5 is out of range [2.4, 3.6]"]),
        ('[environment]\naccommodation = "sesam"\n', ["environment.accommodation = 'sesam'", "langmuir"]),
        ('[environment]\naccommodation = "goodman"\n', ["environment.accommodation = 'goodman'", "schaaf-chambre", "dria"]),
        ("[environment.composition]\nO = 0.5\nXe = 0.5\n", ["environment.composition.Xe: unknown species", "anomalous_O"]),
        ("[environment.composition]\nO = 0.5\nN2 = 0.4\n", ["environment.composition", "sum to 0.9", "must sum to 1"]),
        ('[environment.composition]\nbasis = "volume"\nO = 1.0\n', ["environment.composition.basis = 'volume'", "number"]),
        ("[environment.composition]\nO = 1.5\n", ["environment.composition.O = 1.5", "fraction in [0, 1]"]),
        ("[environment]\ndensity = 1e-12\ntemperature = 900.0\nmolar_mass = 28.0\n[environment.composition]\nO = 1.0\n",
         ["environment.molar_mass = 28", "15.9994"]),
    ],
)
def test_bad_gas_surface_settings(capsys, write_config, text, words):
    msg = _error(capsys, ["run", str(write_config(text, mesh="sphere.obj"))])
    for w in words:
        assert w in msg, msg


def test_langmuir_without_an_oxygen_density(capsys, write_config):
    # The seed atmosphere is one mean gas: no atomic-oxygen density for the coverage.
    path = write_config('[models]\ngas_surface = "dria"\n[environment]\naccommodation = "langmuir"\n', mesh="sphere.obj")
    msg = _error(capsys, ["run", str(path)])
    assert 'environment.accommodation = "langmuir" needs the atomic-oxygen density' in msg and "nrlmsis" in msg


@pytest.mark.parametrize(
    "setting, words",
    [("radiation.bounces=0", "radiation.bounces = 0 is out of range [1, 100]"),
     ("tpmc.molecules=0", "tpmc.molecules = 0 is out of range [2, inf]"),
     ("tpmc.molecules=1", "tpmc.molecules = 1 is out of range [2, inf]"),
     ("tpmc.max_molecules=1", "tpmc.max_molecules = 1 is out of range [2, inf]"),
     ("tpmc.molecules=-100", "tpmc.molecules = -100 is out of range"),
     ("tpmc.standard_error=0", "tpmc.standard_error = 0 is out of range (0, 1]"),
     ("tpmc.standard_error=-0.01", "tpmc.standard_error = -0.01 is out of range"),
     ("models.aero_method=dsmc", "expected one of panel, tpmc"),
     ("tpmc.kernel=lambert", "expected one of auto, specular, schaaf-chambre, maxwell, cll, sentman, dria, cook, newton")],
)
def test_bad_reflection_settings(capsys, write_config, setting, words):
    path = write_config("", mesh="sphere.obj")
    assert words in _error(capsys, ["run", str(path), "--set", setting])


# --- a campaign over every command: meshes, configurations, values, files -------------------

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from .conftest import CONFIGS, MESHES  # noqa: E402

CUBESAT = str(CONFIGS / "cubesat-3u.toml")


def _files(folder: Path) -> dict[str, str]:
    """Broken inputs of every kind, written once into `folder`."""
    box = trimesh.creation.box()
    paths = {}
    (folder / "empty.stl").write_bytes(b"")
    paths["empty"] = folder / "empty.stl"
    paths["truncated"] = folder / "truncated.stl"
    paths["truncated"].write_bytes((MESHES / "cubesat-3u-mm.stl").read_bytes()[:300])
    paths["flat"] = folder / "flat.obj"
    paths["flat"].write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")  # every triangle degenerate
    paths["nan"] = folder / "nan.obj"
    paths["nan"].write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    box.export(folder / "box.stl")
    paths["box"] = folder / "box.stl"
    paths["bad_toml"] = folder / "bad.toml"
    paths["bad_toml"].write_text("[spacecraft\n")
    paths["junk_nc"] = folder / "junk.nc"
    paths["junk_nc"].write_bytes(np.random.default_rng(1).bytes(4096))
    paths["junk_csv"] = folder / "junk.csv"
    paths["junk_csv"].write_text("a,b\n1,2\n")
    (folder / "a-folder.nc").mkdir()
    paths["folder_nc"] = folder / "a-folder.nc"
    return {k: str(v) for k, v in paths.items()}


CAMPAIGN = [
    # meshes
    (["run", "{empty}"], "no triangles"),
    (["run", "{truncated}"], "no triangles"),
    (["info", "{flat}"], "zero area"),
    (["run", "{nan}"], "non-finite"),
    (["run", "{tmp}/missing.stl"], "missing.stl"),
    # configurations and keys
    (["run", "{bad_toml}"], "not valid TOML"),
    (["run", "{tmp}/missing.toml"], "configuration file not found"),
    (["run", CUBESAT, "--set", "environment.speed=1e300"], "environment.speed = 1e+300 is out of range"),
    (["run", CUBESAT, "--set", "environment.density=-1"], "environment.density"),
    (["run", CUBESAT, "--set", "spacecraft.mass=1e12"], "spacecraft.mass"),
    (["run", CUBESAT, "--set", "models.gas_surface=bogus"], "models.gas_surface"),
    (["run", CUBESAT, "--set", "nonsense.key=1"], "nonsense"),
    (["run", CUBESAT, "--set", "models.aero=false", "--set", "models.srp=false"], "no model is enabled"),
    (["run", CUBESAT, "--set", 'materials.aluminium.reemission="isothermal"', "--set", "materials.aluminium.emissivity=0"],
     "materials.aluminium.emissivity = 0: the isothermal body"),
    # values of flags, checked before the mesh is read
    (["run", "{box}", "--quat", "1,0,0"], "--quat '1,0,0': expected 4"),
    (["run", CUBESAT, "--euler", "XYZ"], "--euler"),
    (["run", CUBESAT, "--sun", "0,0,0"], "--sun"),
    (["run", CUBESAT, "--aoa", "abc"], "--aoa: invalid float value"),
    (["run", CUBESAT, "--aoa", "10", "--quat", "1,0,0,0"], "give one attitude"),
    (["frobnicate"], "invalid choice"),
    (["sweep", CUBESAT, "--aoa", "0:10:0", "--out", "{tmp}/t.nc"], "--aoa"),
    (["sweep", CUBESAT, "--aoa", "0:10:5", "--chunk", "0", "--out", "{tmp}/t.nc"], "--chunk"),
    (["sweep", CUBESAT, "--aoa", "0:10:5", "--axis", "environment.altitude_km=", "--out", "{tmp}/t.nc"], "--axis"),
    (["orbit", CUBESAT, "--step", "-1"], "--step"),
    (["orbit", CUBESAT, "--duration", "1e12", "--step", "1"], "limit"),
    (["orbit", CUBESAT, "--epoch", "yesterday"], "yesterday"),
    (["lookup", "{junk_nc}", "--aoa", "0"], "not a readable NetCDF table"),
    (["lookup", "{junk_csv}", "--aoa", "0"], "junk.csv"),
    (["lookup", "{tmp}/none.nc", "--aoa", "0"], "table not found"),
    (["view", CUBESAT, "--spawn"], "--spawn"),
    # outputs that cannot be written, found before any work
    (["sweep", CUBESAT, "--aoa", "0:10:5", "--out", "/proc/t.nc"], "/proc/t.nc: cannot write there"),
    (["sweep", CUBESAT, "--aoa", "0:10:5", "--out", "{folder_nc}"], "is a folder"),
    (["sweep", CUBESAT, "--aoa", "0:10:5", "--out", "{tmp}/no/such/t.nc"], "does not exist"),
    (["orbit", CUBESAT, "--out", "/proc/o.nc"], "--out /proc/o.nc: cannot write there"),
    (["orbit", CUBESAT, "--plot", "/proc/o.png"], "--plot /proc/o.png: cannot write there"),
    (["orbit", CUBESAT, "--rrd", "/proc/o.rrd"], "--rrd /proc/o.rrd: cannot write there"),
    (["view", CUBESAT, "--rrd", "/proc/v.rrd"], "--rrd /proc/v.rrd: cannot write there"),
    (["view", CUBESAT, "--plot", "/proc/v.png"], "--plot /proc/v.png: cannot write there"),
    (["atmosphere", "--plot", "/proc/a.png"], "--plot /proc/a.png: cannot write there"),
    (["init", "{box}", "-o", "/proc/a.toml"], "/proc/a.toml: cannot write there"),
]


@pytest.mark.parametrize("argv, message", CAMPAIGN, ids=[" ".join(a[:2]) + f" #{i}" for i, (a, _) in enumerate(CAMPAIGN)])
def test_bad_input_campaign(argv, message, capsys, tmp_path, monkeypatch):
    """Each mistake: exit 2, one `disturb...: error:` line naming the culprit, no traceback, nothing written."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    paths = _files(tmp_path) | {"tmp": str(tmp_path)}
    before = sorted(p.name for p in tmp_path.iterdir())
    code = main([a.format(**paths) for a in argv])
    captured = capsys.readouterr()
    assert code == 2, captured.err
    errors = [line for line in captured.err.splitlines() if ": error: " in line]
    assert len(errors) == 1 and errors[0].startswith("disturb"), captured.err
    assert message in errors[0], errors[0]
    assert "Traceback" not in captured.err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("argv", [["atmosphere", "--altitude-km", "400", "--set", "environment.f107=150"],
                                  ["lookup", "t.nc", "--aoa", "0", "--bogus"]])
def test_a_flag_the_command_does_not_take_points_to_its_own_help(capsys, argv):
    """`disturb atmosphere --set ...` (atmosphere takes --f107, not --set): the one line names the command and its
    --help, which lists what it takes; it pointed to `disturb --help`, which does not."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"disturb {argv[0]}: error: unrecognized arguments: ")
    assert err[0].endswith(f"(see `disturb {argv[0]} --help`)")


@pytest.mark.parametrize("argv, flag", [(["view", CUBESAT, "--out", "v.rrd"], "--rrd"),
                                        (["orbit", CUBESAT, "--output", "o.nc"], "--out"),
                                        (["run", CUBESAT, "--aoaa", "3"], "--aoa"),
                                        (["view", CUBESAT, "--plto", "p.png"], "--plot")])
def test_a_mistyped_or_guessed_flag_is_answered_with_the_commands_own(capsys, argv, flag):
    """A guessed output flag gets the command's own (`view` writes its recording with --rrd), a misspelt one the
    nearest the command takes, in the one line; a flag like none of them gets no guess (the test above)."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"unrecognized arguments: {' '.join(argv[2:])}; did you mean {flag}? (see" in err[0], err
