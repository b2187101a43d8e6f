"""A bare mesh in place of CONFIG: documented defaults, unit guessing, common flags, help."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from disturb.cli import build_parser, main
from disturb.mesh_units import guess_mesh_units, guess_units
from disturb.constants import SPEED_OF_LIGHT
from disturb.materials import LIBRARY

from .conftest import MESHES

CUBESAT = str(MESHES / "cubesat-3u.obj")
CUBESAT_MM = str(MESHES / "cubesat-3u-mm.stl")


def run_json(capsys, argv: list[str]) -> tuple[dict, str]:
    """stdout parsed as JSON (it must be nothing else) and stderr, of a successful command."""
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out), captured.err


def error(capsys, argv: list[str]) -> str:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 2
    assert "Traceback" not in captured.err
    return captured.err.strip().splitlines()[-1]


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))
    else:
        yield path, node


def assert_same_numbers(a: dict, b: dict, rtol: float) -> None:
    """Every number of `a` equals `b`'s to `rtol` of the largest of its kind (forces, torques, coefficients)."""
    la, lb = dict(_leaves(a)), dict(_leaves(b))
    assert la.keys() == lb.keys()
    family = lambda k: "force" if "force" in k else "torque" if "torque" in k else k[0] if k[0] == "coefficients" else k
    scale: dict = {}
    for k, v in la.items():
        if not isinstance(v, str):
            scale[family(k)] = max(scale.get(family(k), 0.0), abs(v))
    for k, v in la.items():
        if isinstance(v, str):
            assert v == lb[k], k
        else:
            assert abs(v - lb[k]) <= rtol * scale[family(k)], (k, v, lb[k])


def box_stl(path: Path, extents) -> Path:
    """A closed box written as a binary STL (no group names)."""
    trimesh.creation.box(extents=extents).export(path)
    assert path.read_bytes()[:5] != b"solid"
    return path


def test_bare_mesh_run_equals_the_explicit_config_of_its_documented_defaults(capsys, write_config):
    bare, err = run_json(capsys, ["run", CUBESAT, "--aoa", "10", "--aos", "0", "--json"])
    # The documented defaults, written out. The bus is the only closed part: a box centred
    # on the origin, so its volume centroid (the default centre of mass) is [0, 0, 0].
    config = write_config("""units = "m"
center_of_mass = [0.0, 0.0, 0.0]
mass = 1.0
[materials.default]
specular = 0.1
diffuse = 0.3
absorbed = 0.6
emissivity = 0.8
sigma_n = 1.0
sigma_t = 1.0
accommodation = 1.0
wall_temperature = 300.0
reemission = "none"
[environment]
altitude_km = 400.0
atmosphere = "seed"
[models]
aero = true
srp = true
[groups.panel_px]
two_sided = true
[groups.panel_mx]
two_sided = true
[groups.panel_py]
two_sided = true
[groups.panel_my]
two_sided = true
""", mesh="cubesat-3u.obj")
    explicit, _ = run_json(capsys, ["run", str(config), "--aoa", "10", "--aos", "0", "--json"])
    assert_same_numbers(bare, explicit, 1e-12)
    assert bare["environment"]["altitude_km"] == 400.0
    # Sun along the flow at aoa = 10, aos = 0.
    np.testing.assert_allclose(bare["directions"]["sun"], bare["directions"]["flow"], atol=1e-15)
    for text in ("units           m, guessed", "two-sided       panel_px, panel_mx, panel_py, panel_my", "400 km", "seed atmosphere", "circular orbit", "specular 0.1",
                 "diffuse 0.3", "sigma_n 1", "sigma_t 1", "wall_temperature 300 K", "along the flow", "aero, srp"):
        assert text in err, text


def test_millimetre_cubesat_is_detected_and_gives_the_metre_cubesat_loads(capsys):
    guess = guess_mesh_units(CUBESAT_MM)
    assert (guess.units, guess.ambiguous) == ("mm", False)
    mm, err = run_json(capsys, ["run", CUBESAT_MM, "--com", "0,0,0", "--aoa", "10", "--aos", "5", "--json"])
    assert "units           mm, guessed" in err and "warning: the mesh units" not in err
    # The STL welds the panels to the bus in one solid (a CAD export): its parts are told apart
    # one by one, the bus (cut in two by the edges it shares with the panels) is closed and the
    # panels are sheets, two-sided as the OBJ's panel groups are. Before, the whole solid stayed
    # one-sided and gave a tenth of the force at aoa = -60.
    assert "two-sided       cubesat_3u" in err and "wrap a volume" not in err
    for aoa in ("10", "-60"):
        if aoa == "-60":
            mm, _ = run_json(capsys, ["run", CUBESAT_MM, "--com", "0,0,0", "--aoa", aoa, "--aos", "5", "--json"])
        m, _ = run_json(capsys, ["run", CUBESAT, "--com", "0,0,0", "--aoa", aoa, "--aos", "5", "--json"])
        for key in ("force", "torque"):
            np.testing.assert_allclose(mm[key], m[key], rtol=0, atol=1e-9 * np.abs(m[key]).max())
        assert mm["reference_area"] == pytest.approx(m["reference_area"], rel=1e-9)


@pytest.mark.parametrize("diagonal, units, ambiguous", [
    (0.05, "m", False), (1.05, "m", False), (20.0, "m", False), (50.0, "mm", False), (1047.0, "mm", False),
    (20_000.0, "mm", False), (0.01, "m", True), (25.0, "m", True), (30.0, "m", True), (40.0, "mm", True),
    (5e4, "mm", True),
])
def test_unit_guessing_rule(diagonal, units, ambiguous):
    """m for a 0.05-20 diagonal, mm for 50-20,000; between or beyond: the nearer, flagged ambiguous."""
    guess = guess_units(diagonal)
    assert (guess.units, guess.ambiguous) == (units, ambiguous)


@pytest.mark.parametrize("extents", [(20.0, 20.0, 10.0), (0.006, 0.006, 0.003)])
def test_ambiguous_mesh_size_warns_instead_of_guessing_silently(capsys, tmp_path, extents):
    mesh = box_stl(tmp_path / "odd.stl", extents)  # diagonals 30 and 0.009
    assert main(["info", str(mesh)]) == 0
    err = capsys.readouterr().err
    warning = [line for line in err.splitlines() if line.startswith("warning: the mesh units are ambiguous")]
    assert len(warning) == 1 and "pass --units m|cm|mm|in" in warning[0]
    assert main(["info", str(mesh), "--units", "cm"]) == 0
    assert "warning: the mesh units" not in capsys.readouterr().err


def test_half_metre_mesh_is_metres_without_a_warning(capsys, tmp_path):
    mesh = box_stl(tmp_path / "half.stl", (0.3, 0.3, 0.3))  # diagonal 0.52
    assert main(["info", str(mesh)]) == 0
    err = capsys.readouterr().err
    assert "units           m, guessed" in err and "warning: the mesh units" not in err


def test_config_with_wrong_units_suggests_the_fix(capsys, write_config):
    config = write_config('units = "m"\n', mesh="cubesat-3u-mm.stl")
    assert main(["info", str(config)]) == 0
    assert "units look like millimetres: pass --units mm" in capsys.readouterr().err
    assert main(["info", str(config), "--units", "mm"]) == 0  # the flag overrides the file
    out = capsys.readouterr()
    assert "units look like" not in out.err and "[0.35, 0.35, 0.17] m" in out.out


def test_material_flag_reaches_the_radiation_pressure(capsys, tmp_path):
    """A 1 m^2 sheet facing the Sun: F = -p_s A (1 + e + 2 delta / 3) n (Carrara 2013, eqs. 4.24-4.25; docs/theory.md)."""
    sheet = tmp_path / "sheet.obj"
    sheet.write_text("o sheet\nv 0 -0.5 -0.5\nv 0 0.5 -0.5\nv 0 0.5 0.5\nv 0 -0.5 0.5\nf 1 2 3\nf 1 3 4\n")
    p_s = 1361.0 / SPEED_OF_LIGHT
    aero = None
    for name in ("white-paint", "black-paint", "aluminium"):
        out, err = run_json(capsys, ["run", str(sheet), "--material", name, "--json"])
        m = LIBRARY[name]
        assert out["by_model"]["srp"]["force"][0] == pytest.approx(-p_s * (1 + m.specular + 2 * m.diffuse / 3), rel=1e-9)
        assert f"{name} on every group: specular {m.specular:g}" in err
        # Same accommodation for every built-in material, so the same aerodynamics.
        aero = aero or out["by_model"]["aero"]["force"]
        assert out["by_model"]["aero"]["force"] == aero


def test_common_flags_override_a_configuration(capsys, write_config):
    config = write_config('units = "m"\n[environment]\naltitude_km = 400.0\n', mesh="cubesat-3u.obj")
    flags, _ = run_json(capsys, ["run", str(config), "--altitude-km", "300", "--com", "0,0,0.1", "--json"])
    sets, _ = run_json(capsys, ["run", str(config), "--set", "environment.altitude_km=300",
                                "--set", "spacecraft.center_of_mass=[0, 0, 0.1]", "--json"])
    assert flags == sets and flags["environment"]["altitude_km"] == 300.0


def test_unknown_material_lists_the_built_in_ones(capsys):
    msg = error(capsys, ["run", CUBESAT, "--material", "unobtainium"])
    assert "'unobtainium' is not built in" in msg
    assert all(name in msg for name in LIBRARY)


def test_material_flag_with_a_configuration_says_where_materials_go(capsys):
    msg = error(capsys, ["run", str(MESHES.parent / "configs" / "cubesat-3u.toml"), "--material", "mli"])
    assert "only for a bare mesh" in msg and "groups.NAME.material" in msg


def test_bad_com_flag(capsys):
    assert "--com '1,2': expected 3 comma-separated numbers" in error(capsys, ["info", CUBESAT, "--com", "1,2"])


def test_mesh_without_groups_runs(capsys, tmp_path):
    mesh = box_stl(tmp_path / "box.stl", (1.0, 2.0, 0.5))
    out, err = run_json(capsys, ["run", str(mesh), "--json"])
    assert list(out["by_panel"]) == ["box.stl"]
    np.testing.assert_allclose(out["force"], out["by_panel"]["box.stl"]["force"], rtol=1e-12)


def test_every_command_shows_a_worked_example():
    parser = build_parser()
    assert "disturb run meshes/" in parser.epilog and "disturb init " in parser.epilog
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert p.epilog and p.epilog.startswith("example:") and f"disturb {name} " in p.epilog, name


def test_every_command_that_takes_config_takes_a_bare_mesh(capsys, tmp_path):
    extra = {
        "info": [],
        "run": [],
        "sweep": ["--aoa", "0:10:10", "--aos", "0:0:1", "--out", str(tmp_path / "s.csv"), "--quiet", "--no-resume"],
        "orbit": ["--duration", "60", "--step", "30"],
        "view": ["--aoa", "0:10:10", "--rrd", str(tmp_path / "v.rrd")],
    }
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    takes_config = {name for name, p in sub.choices.items() if any(a.dest == "config" for a in p._actions)}
    assert takes_config == set(extra)
    for name, args in extra.items():
        assert main([name, CUBESAT_MM, *args]) == 0, name
        err = capsys.readouterr().err
        assert "a bare mesh, run with these defaults" in err and "units           mm, guessed" in err, name


def test_bare_open_sheet_is_two_sided_and_pushed_alike_from_either_side(capsys, tmp_path):
    """A bare single-sheet plate (normal +z) exposes both faces: the flow and the Sun from
    +z (aoa 90) and from -z (aoa -90) give the same load mirrored, to 1e-12. With
    `two_sided = false` the back face carries only the lee-side thermal force, about 1/30
    of the front's at s = 6.9."""
    mesh = tmp_path / "plate.obj"
    mesh.write_text("o plate\nv 0 0 0\nv 0.5 0 0\nv 0.5 0.5 0\nv 0 0.5 0\nf 1 2 3\nf 1 3 4\n")
    out = {aoa: run_json(capsys, ["run", str(mesh), "--aoa", str(aoa), "--aos", "0", "--json"]) for aoa in (90, -90)}
    front, back = np.array(out[90][0]["force"]), np.array(out[-90][0]["force"])
    assert "both faces exposed" in out[90][1]
    assert front[2] < 0 < back[2]
    np.testing.assert_allclose(back * [1, 1, -1], front, rtol=1e-12, atol=1e-12 * np.abs(front).max())
    one_sided, _ = run_json(capsys, ["run", str(mesh), "--aoa", "-90", "--aos", "0", "--json", "--set", "groups.plate.two_sided=false"])
    assert abs(one_sided["force"][2]) < abs(front[2]) / 20
