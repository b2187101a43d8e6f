"""The common flags as `--set` overrides, and the configuration a command runs a bare mesh with."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

from .config import Config, apply_overrides, from_dict
from .geometry import load_surface, sheet_groups
from .materials import library_material
from .mesh_units import guess_mesh_units


def toml_value(value: Any) -> str:
    """`value` (number, bool, string or nested list of numbers) written as TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(int(value))
    if isinstance(value, float):
        return repr(float(value))  # round-trips exactly; float() drops numpy's repr
    if isinstance(value, str):
        import json  # only here: `disturb run CONFIG` writes no TOML

        return json.dumps(value, ensure_ascii=False)  # a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def common_overrides(units: str | None = None, com=None, altitude_km: float | None = None,
                     material: str | None = None) -> list[str]:
    """`--set` strings for the common flags `--units`, `--com`, `--altitude-km`, `--material`.

    `material` names a built-in material (`materials.LIBRARY`) that becomes
    `[materials.default]`: the material of every group no `[groups.NAME]` table assigns.
    `com` is the centre of mass, body frame, m.
    """
    out = []
    if units is not None:
        out.append(f"spacecraft.units={toml_value(units)}")
    if com is not None:
        out.append(f"spacecraft.center_of_mass={toml_value([float(c) for c in com])}")
    if altitude_km is not None:
        out.append(f"environment.altitude_km={toml_value(float(altitude_km))}")
    if material is not None:
        out += [f"materials.default.{k}={toml_value(v)}" for k, v in asdict(library_material(material)).items()]
    return out


def default_config_for_mesh(mesh_path: str | Path, units: str | None = None, com=None,
                            altitude_km: float | None = None, material: str | None = None,
                            overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """The configuration a command runs with when it is given a bare mesh.

    Every key takes its `SCHEMA` default (400 km, seed atmosphere, circular-orbit speed,
    Sun along the flow, aero and SRP) with one material, `Material()` or the built-in
    `material`, on every group and the centre of mass from the mesh, except what the
    arguments give. Groups that are single sheets (`geometry.sheet_groups`: a solar array as
    one layer of triangles) are two-sided, since a sheet seen from behind is still a surface.
    `units=None` guesses them from the size (`guess_units`). A relative `mesh_path` is
    taken from the current folder. `overrides` are `--set` strings.
    """
    if units is None:
        units = guess_mesh_units(mesh_path).units
    raw: dict[str, Any] = {"spacecraft": {"mesh": str(Path(mesh_path).resolve())}}
    surface = load_surface(mesh_path, units)
    sheets = sheet_groups(surface)
    if sheets:
        raw["groups"] = {name: {"two_sided": True} for name in sheets}
    config = from_dict(apply_overrides(raw, [*common_overrides(units, com, altitude_km, material), *overrides]))
    config.mesh_read = (Path(mesh_path).resolve(), units, surface)
    return config
