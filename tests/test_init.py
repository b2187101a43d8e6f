"""`disturb init`: the starter configuration loads back and reproduces the bare-mesh run."""

from __future__ import annotations

import json
import os
import re
import tomllib
from pathlib import Path

import pytest
import trimesh

from disturb.cli import main
from disturb.config import GROUP, SCHEMA, load_config

from .conftest import MESHES


def run_json(capsys, argv: list[str]) -> dict:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def init(capsys, argv: list[str]) -> str:
    code = main(["init", *argv])
    err = capsys.readouterr().err
    assert code == 0, err
    return err


@pytest.mark.parametrize("mesh, flags", [
    ("cubesat-3u.obj", []),
    ("cubesat-3u-mm.stl", ["--material", "solar-cell", "--altitude-km", "300"]),
    ("box-wing.obj", ["--material", "mli", "--com", "0,0.1,0"]),
])
def test_starter_config_reproduces_the_bare_mesh_run_exactly(capsys, tmp_path, mesh, flags):
    path = tmp_path / "sat.toml"
    init(capsys, [str(MESHES / mesh), "-o", str(path), *flags])
    load_config(path)  # valid
    attitude = ["--aoa", "10", "--aos", "-5", "--json"]
    bare = run_json(capsys, ["run", str(MESHES / mesh), *flags, *attitude])
    started = run_json(capsys, ["run", str(path), *attitude])
    # The starter file names the --material table after the built-in material; the bare run calls it default.
    for out in (bare, started):
        acc = out["gas_surface"]["accommodation"]
        acc["by_material"] = sorted(acc["by_material"].values(), key=str)
    assert started == bare


def test_a_group_of_a_sheet_and_a_part_that_wraps_a_volume_keeps_its_default(capsys, tmp_path):
    """One group holding a flat plate (a single sheet: two-sided by default) and a box with a triangle missing (open,
    but its inner faces are hidden: one-sided by default), as LRO's solar array was. `two_sided = true` would expose
    the box's inside too, so the starter file leaves the key commented out, says why, and reproduces the bare run."""
    box = trimesh.creation.box(extents=(0.4, 0.4, 0.4))
    box = trimesh.Trimesh(box.vertices, box.faces[1:], process=False)
    plate = trimesh.Trimesh([[1.5, -0.3, -0.3], [1.5, 0.3, -0.3], [1.5, 0.3, 0.3], [1.5, -0.3, 0.3]],
                            [[0, 1, 2], [0, 2, 3]], process=False)
    lines = ["o wing"]
    for m, base in ((box, 0), (plate, len(box.vertices))):
        lines += [f"v {x} {y} {z}" for x, y, z in m.vertices] + [f"f {a + 1 + base} {b + 1 + base} {c + 1 + base}" for a, b, c in m.faces]
    mesh, path = tmp_path / "mixed.obj", tmp_path / "mixed.toml"
    mesh.write_text("\n".join(lines) + "\n")
    init(capsys, [str(mesh), "-o", str(path)])
    assert "two_sided" not in tomllib.loads(path.read_text())["groups"]["wing"]
    assert re.search(r"^# two_sided = true .*the default exposes the single sheets only \(512 of the 1,216 open elements\)",
                     path.read_text(), re.M)
    attitude = ["--aoa", "10", "--aos", "-5", "--json"]
    bare, started = run_json(capsys, ["run", str(mesh), *attitude]), run_json(capsys, ["run", str(path), *attitude])
    assert started == bare
    exposed = run_json(capsys, ["run", str(path), "--set", "groups.wing.two_sided=true", *attitude])
    assert exposed["force"] != bare["force"]  # the setting the file leaves out would change the loads


def test_every_schema_key_is_listed_with_its_default(capsys, tmp_path):
    path = tmp_path / "sat.toml"
    init(capsys, [str(MESHES / "cubesat-3u.obj"), "-o", str(path)])
    text = path.read_text()
    data = tomllib.loads(text)
    sections = re.split(r"^\[", text, flags=re.M)
    for section, keys in SCHEMA.items():
        body = next(s for s in sections if s.startswith(f"{section}]"))
        for key, spec in keys.items():
            if section == "spacecraft" and key in ("mesh", "units", "center_of_mass"):
                continue  # from the mesh: checked below
            if spec.default is None:
                assert re.search(rf"^# {key} = ", body, re.M), f"{section}.{key} not listed"
            else:
                assert data[section][key] == spec.default, f"{section}.{key}"
    assert data["spacecraft"]["units"] == "m"
    # The computed centre of mass is the commented default, rounded: the bus box's centroid (round-off 1e-18) is 0.
    assert "center_of_mass" not in data["spacecraft"]
    assert re.search(r"^# center_of_mass = \[0\.0, 0\.0, 0\.0\] +# .*computed at each run", text, re.M)
    assert data["spacecraft"]["mesh"] == Path(os.path.relpath(MESHES / "cubesat-3u.obj", tmp_path)).as_posix()


def test_groups_get_a_material_and_open_sheets_are_two_sided(capsys, tmp_path):
    path = tmp_path / "sat.toml"
    init(capsys, [str(MESHES / "cubesat-3u.obj"), "-o", str(path), "--material", "aluminium"])
    text = path.read_text()
    data = tomllib.loads(text)
    assert list(data["groups"]) == ["bus", "panel_px", "panel_mx", "panel_py", "panel_my"]
    for name, group in data["groups"].items():
        assert group == {"material": "aluminium", "two_sided": name.startswith("panel")}
        table = text.split(f"[groups.{name}]")[1].split("\n\n")[0]
        assert ("an open sheet: both faces exposed" in table) == name.startswith("panel")
        listed = re.findall(r"^(?:# )?(\w+) = ", table, re.M)
        assert listed == [k for k in GROUP if k not in ("normal", "within_deg", "box")]
    assert data["materials"]["aluminium"]["specular"] == 0.61
    assert {"mli", "solar-cell", "white-paint", "black-paint"} <= set(data["materials"])


def test_relative_mesh_path_works_from_another_folder(capsys, tmp_path, monkeypatch):
    work = tmp_path / "work"
    (work / "configs").mkdir(parents=True)
    mesh = work / "cad" / "sat.obj"
    mesh.parent.mkdir()
    mesh.write_text((MESHES / "cubesat-3u.obj").read_text().replace("mtllib", "# mtllib"))
    monkeypatch.chdir(work)
    init(capsys, ["cad/sat.obj", "-o", "configs/sat.toml"])
    assert tomllib.loads((work / "configs" / "sat.toml").read_text())["spacecraft"]["mesh"] == "../cad/sat.obj"
    monkeypatch.chdir(tmp_path)
    assert load_config("work/configs/sat.toml").mesh_path == mesh.resolve()


def test_default_output_name_and_refusal_to_overwrite(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    init(capsys, [str(MESHES / "sphere.obj")])
    path = tmp_path / "sphere.toml"
    first = path.read_text()
    assert main(["init", str(MESHES / "plates.obj"), "-o", "sphere.toml"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "disturb: error: sphere.toml: already exists; pass --force to overwrite it"
    assert path.read_text() == first
    init(capsys, [str(MESHES / "plates.obj"), "-o", "sphere.toml", "--force"])
    assert "plates.obj" in path.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sphere.toml"]  # no temporary file left


def test_output_must_be_a_toml_file(capsys, tmp_path):
    assert main(["init", str(MESHES / "sphere.obj"), "-o", str(tmp_path / "sphere.obj")]) == 2
    assert "expected a configuration file name ending in .toml" in capsys.readouterr().err


def test_mesh_without_groups_gets_a_valid_config(capsys, tmp_path):
    mesh = tmp_path / "part.stl"
    trimesh.creation.box(extents=(0.3, 0.2, 0.1)).export(mesh)  # binary STL: no names
    path = tmp_path / "part.toml"
    init(capsys, [str(mesh), "-o", str(path), "--material", "white-paint"])
    data = tomllib.loads(path.read_text())
    assert "groups" not in data
    assert data["materials"]["default"] == data["materials"]["white-paint"]
    attitude = ["--aoa", "30", "--aos", "10", "--json"]
    bare = run_json(capsys, ["run", str(mesh), "--material", "white-paint", *attitude])
    assert run_json(capsys, ["run", str(path), *attitude]) == bare


def test_ambiguous_units_are_flagged_in_the_file_and_on_stderr(capsys, tmp_path):
    mesh = tmp_path / "odd.stl"
    trimesh.creation.box(extents=(20.0, 20.0, 10.0)).export(mesh)  # diagonal 30
    err = init(capsys, [str(mesh), "-o", str(tmp_path / "odd.toml")])
    assert "warning: the mesh units are ambiguous" in err
    units_line = next(line for line in (tmp_path / "odd.toml").read_text().splitlines() if line.startswith("units ="))
    assert "AMBIGUOUS" in units_line
