"""`disturb init`: a commented starter configuration for a mesh, for the user to edit.

The file holds every key of `config.SCHEMA` with the value a bare-mesh run uses (keys
without a default are commented out, with the value the run uses where there is one), a
`[groups.NAME]` table with a material for each named mesh group, and the built-in
materials. Loading it reproduces the bare-mesh run exactly.
"""

from __future__ import annotations

import os
import re
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .bare_mesh import default_config_for_mesh, toml_value
from .config import GROUP, MATERIAL, SCHEMA, Config, material_of, toml_key
from .environment import from_config
from .errors import DisturbError
from .files import atomic_path, check_writable
from .geometry import UNITS
from .mesh_units import UNIT_NAMES, UnitGuess, guess_mesh_units
from .materials import LIBRARY, LIBRARY_NOTES
from .spacecraft import Spacecraft, build_spacecraft

# Face selections carve new groups; a mesh group's table does not use them.
SELECTION_KEYS = ("normal", "within_deg", "box")
PLACEHOLDER = {"float": "<number>", "int": "<whole number>", "str": '"<text>"',
               "vec3": "[<x>, <y>, <z>]", "mat3": "[[<xx>, <xy>, <xz>], [<yx>, <yy>, <yz>], [<zx>, <zy>, <zz>]]",
               "composition": "{basis = \"mass\", O = <fraction>, N2 = <fraction>}",
               "table": '{axis = [<x>, <y>, <z>], point = [<x>, <y>, <z>], angle = <degrees>}'}
NOTE_COLUMN = 44


def starter_config(mesh_path: str | Path, config_path: str | Path, units: str | None = None, com=None,
                   altitude_km: float | None = None, material: str | None = None) -> tuple[str, UnitGuess | None]:
    """The text of a starter configuration for `mesh_path`, to be saved as `config_path`.

    Parameters
    ----------
    mesh_path : str or Path
        The mesh, relative to the current folder; the file names it relative to
        `config_path`'s folder.
    units, com, altitude_km, material
        As for `bare_mesh.default_config_for_mesh`; `units=None` guesses them from the size.

    Returns
    -------
    text : str
        TOML with comments.
    guess : UnitGuess or None
        The unit guess, when `units` was not given.
    """
    mesh_path, config_path = Path(mesh_path), Path(config_path)
    guess = None if units else guess_mesh_units(mesh_path)
    config = default_config_for_mesh(mesh_path, units or guess.units, com, altitude_km, material)
    sc = build_spacecraft(config)
    mesh = Path(os.path.relpath(config.mesh_path, config_path.resolve().parent)).as_posix()
    lines = [
        f"# disturb configuration for {mesh_path.name}, started by `disturb init`: edit what differs.",
        "# Every setting is listed with the value a bare-mesh run uses; keys without a default are",
        "# commented out. Lengths are metres in the body frame (the mesh's axes, scaled to metres).",
        "# Unknown keys are errors. Then:",
        f"#   disturb info {config_path.as_posix()}",
        f"#   disturb run {config_path.as_posix()} --aoa 10 --aos 0",
        "",
    ]
    lines += _spacecraft(config, sc, mesh, guess, com is not None)
    name = material or "default"
    lines += _groups(sc, mesh_path, name)
    lines += _materials(config, sc, mesh_path, name)
    lines += _other_sections(config)
    return "\n".join(lines).rstrip("\n") + "\n", guess


def write_starter_config(mesh_path: str | Path, config_path: str | Path, force: bool = False, **settings: Any) -> UnitGuess | None:
    """Write `starter_config` to `config_path` atomically; refuse to overwrite unless `force`.

    Returns the unit guess (None when `units` was given).
    """
    config_path = Path(config_path)
    if config_path.suffix.lower() != ".toml":
        raise DisturbError(f"{config_path}: expected a configuration file name ending in .toml")
    if config_path.is_dir():
        raise DisturbError(f"{config_path}: is a folder, expected a configuration file name")
    if config_path.exists() and not force:
        raise DisturbError(f"{config_path}: already exists; pass --force to overwrite it")
    check_writable(config_path)
    text, guess = starter_config(mesh_path, config_path, **settings)
    with atomic_path(config_path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return guess


def _spacecraft(config: Config, sc: Spacecraft, mesh: str, guess: UnitGuess | None, com_given: bool) -> list[str]:
    units = config["spacecraft"]["units"]
    if guess is None:
        units_note = "given"
    elif guess.ambiguous:
        units_note = f"AMBIGUOUS guess, check it: diagonal {guess.diagonal:.4g} in the file's units; one of m, cm, mm, in"
    else:
        units_note = (f"guessed from the size: the diagonal is {guess.diagonal:.4g} in the file, "
                      f"{guess.diagonal * UNITS[units]:.3g} m if {UNIT_NAMES[units]}")
    # A computed centre of mass stays the commented default: the run recomputes it from the
    # mesh, so it follows edits to the groups, and a symmetric mesh's 1e-18 m round-off is shown as 0.
    values = dict(config["spacecraft"], mesh=mesh, center_of_mass=sc.center_of_mass.tolist() if com_given else None)
    notes = {
        "mesh": "relative to this file",
        "units": f"length unit of the mesh ({units_note})",
        "center_of_mass": "given",
    }
    inertia = np.where(np.abs(sc.inertia) < 1e-12 * np.abs(sc.inertia).max(), 0.0, sc.inertia)  # round-off off the diagonal
    com = np.where(np.abs(sc.center_of_mass) < 1e-12 * sc.surface.scale, 0.0, sc.center_of_mass) + 0.0
    hints = {"reference_length": _short(sc.surface.scale), "inertia": [[_short(x) for x in row] for row in inertia],
             "center_of_mass": [_short(x) for x in com]}
    hint_notes = {"reference_length": "the mesh diagonal here", "inertia": f"the mesh gives this for {sc.mass:g} kg",
                  "center_of_mass": "computed at each run, so it follows the groups; uncomment and put the real one"}
    return [f"# Mass model: {sc.mass_model}."] + _table("[spacecraft]", SCHEMA["spacecraft"], values, notes, hints, hint_notes)


def _groups(sc: Spacecraft, mesh_path: Path, material: str) -> list[str]:
    s = sc.surface
    lines = ["# Groups of the mesh (OBJ objects, STL solids, glTF nodes), each with its material."]
    unnamed = []
    for g, group in enumerate(s.group_names):
        front = (s.group == g) & ~sc.back
        if not front.any():
            continue
        backs, open_elements = sc.two_sided_elements(g)
        two_sided = backs > 0
        if _unnamed(group, mesh_path) and not two_sided:
            unnamed.append(group)
            continue
        closed, open_sheet = bool(sc.closed[front].all()), not sc.closed[front].any()
        kind = "closed body" if closed else "open sheet" if open_sheet else "closed and open parts"
        header = f"[groups.{toml_key(group)}]"
        file_material = s.group_materials.get(group)
        about = f"{kind}, {s.areas[front].sum():.4g} m^2" + (f", file material {file_material!r}" if file_material else "")
        values = {"material": material, "two_sided": two_sided}
        notes = {"material": "a name from [materials.*] below"}
        hints, hint_notes = {"back_material": material}, {}
        if open_sheet:
            notes["two_sided"] = ("an open sheet: both faces exposed (a solar panel, say); false for its front face only"
                                  if two_sided else "open parts that wrap a volume (inner faces hidden from outside): "
                                  "front faces only; true exposes their backs too")
        if 0 < backs < open_elements:  # some open parts are sheets, some wrap a volume: true or false would change it
            del values["two_sided"]
            hints["two_sided"] = True
            hint_notes["two_sided"] = (f"here the default exposes the single sheets only ({backs:,} of the "
                                       f"{open_elements:,} open elements); true: every open part, false: none")
        keys = {k: v for k, v in GROUP.items() if k not in SELECTION_KEYS}
        lines += [f"# {group}: {about}"]
        lines += _table(header, keys, values, notes, hints, hint_notes)
    if unnamed:
        lines += [f"# The mesh group {', '.join(map(repr, unnamed))} has no name of its own (a binary STL, say):",
                  "# it takes [materials.default]. Name groups in the mesh (OBJ `o NAME`) to give them materials.", ""]
    lines += [
        "# A face selection carves a group of its own out of the mesh, e.g. the +x faces:",
        "# [groups.ram_face]",
        "# normal = [1.0, 0.0, 0.0]       # elements whose normal is within within_deg of this vector",
        "# within_deg = 1.0",
        "# box = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]   # and/or whose centroid lies in this box, m",
        '# material = "white-paint"',
        "",
    ]
    return lines


def _materials(config: Config, sc: Spacecraft, mesh_path: Path, material: str) -> list[str]:
    lines = ["# Materials: fractions of incident sunlight (specular + diffuse + absorbed = 1), IR emissivity",
             "# and gas-surface accommodation. Built-in values: disturb/materials.py, with sources.", ""]
    chosen = asdict(material_of(config, "default"))
    names = [material]
    if material != "default" and any(_unnamed(g, mesh_path) for g in sc.surface.group_names):
        names.append("default")  # unnamed groups take it
    for name in names:
        if name == material:
            about = "the tool's default material" if name == "default" else LIBRARY_NOTES[name]
        else:
            about = f"the {material} values again, for the unnamed group"
        lines += [f"# {name}: {about}"] + _table(f"[materials.{toml_key(name)}]", MATERIAL, chosen, {}, {}, {})
    others = [n for n in LIBRARY if n != material]
    lines += ["# More built-in materials, ready to give to a group by name:", ""]
    for name in others:
        lines += [f"# {name}: {LIBRARY_NOTES[name]}"] + _table(f"[materials.{toml_key(name)}]", MATERIAL, asdict(LIBRARY[name]), {}, {}, {})
    return lines


def _other_sections(config: Config) -> list[str]:
    env = from_config(config)
    stream = env.stream
    atm = f"the {config['environment']['atmosphere']} atmosphere gives this at {env.altitude / 1000:g} km"
    hints = {"speed": _short(stream.speed), "density": _short(stream.density),
             "temperature": _short(stream.temperature), "molar_mass": _short(stream.molar_mass)}
    hint_notes = {"speed": "the circular-orbit speed here", "density": atm, "temperature": atm, "molar_mass": atm}
    lines = []
    for section, keys in SCHEMA.items():
        if section == "spacecraft":
            continue
        if section == "environment":
            lines += _table(f"[{section}]", keys, config[section], {}, hints, hint_notes)
        else:
            lines += _table(f"[{section}]", keys, config[section], {}, {}, {})
    return lines


def _table(header: str, keys: dict, values: dict, notes: dict, hints: dict, hint_notes: dict) -> list[str]:
    """A TOML table of every key in `keys`: `values[key]`, else commented out with `hints[key]`."""
    body, comments = [], []
    for key, spec in keys.items():
        value = values.get(key, spec.default)
        if value is not None:
            body.append(f"{key} = {toml_value(value)}")
            comments.append(notes.get(key, spec.doc))
        else:
            hint = hints.get(key)
            body.append(f"# {key} = {toml_value(hint) if hint is not None else PLACEHOLDER.get(spec.kind, '<value>')}")
            comments.append(spec.doc + (f"; {hint_notes[key]}" if key in hint_notes else ""))
    width = min(max(map(len, body), default=0), NOTE_COLUMN)
    return [header, *(f"{b:<{width}}  # {c}" for b, c in zip(body, comments)), ""]


def _unnamed(group: str, mesh_path: Path) -> bool:
    """True for a group name the loader made up: the file's name, or trimesh's `geometry_N`."""
    return group in (mesh_path.name, mesh_path.stem) or re.fullmatch(r"geometry_\d+", group) is not None


def _short(x: float) -> float:
    """`x` to 6 significant digits, for values shown in comments."""
    return float(f"{x:.6g}")
