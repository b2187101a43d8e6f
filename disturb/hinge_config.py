"""Hinges from the configuration: `[groups.NAME.hinge]` checked against the mesh into an `Articulation`.

What a hinge does, and the tracking and law angles, are in `disturb.articulation`; here are
the checks of each key, the reference normal of a tracking part, a law's CSV file, the moving
parts' masses (`spacecraft.com_follows_parts`), and what of the hinge settings a sweep axis may
vary.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .articulation import Articulation, Hinge, parallel_axis
from .config import HINGE, Config, table_key
from .errors import DisturbError
from .geometry import Surface
from .mass import mass_properties

# Faces of a group within this angle (radians) of each other count as one flat face.
FLAT = 1e-6


def from_config(config: Config, surface: Surface, tables: list[str | None], closed: np.ndarray, exposed: Surface,
                back: np.ndarray, center_of_mass: np.ndarray, inertia: np.ndarray | None, mass: float) -> Articulation | None:
    """The hinges of a configuration, checked against the mesh; None without any.

    Parameters
    ----------
    surface, closed
        Shadow-casting triangles (the refined mesh) and which of them are closed parts.
    tables
        The `[groups.NAME]` table that applies to each mesh group (None: none).
    exposed, back
        Exposed elements and which of them are back faces.
    center_of_mass, inertia, mass
        The spacecraft's, at the meshed angles.
    """
    specs = {name: g["hinge"] for name, g in config["groups"].items() if g["hinge"] is not None}
    if not specs:
        return None
    members = lambda names: [g for g, table in enumerate(tables) if table in names]
    own = {name: t for name, t in specs.items() if t["follow"] is None}
    followers: dict[str, list[str]] = {name: [] for name in own}
    for name, t in specs.items():
        if t["follow"] is None:
            continue
        others = [k for k, v in t.items() if k != "follow" and v != HINGE[k].default]
        if others:
            raise DisturbError(f"{config.where(table_key('groups', name) + '.hinge')}: follow = {t['follow']!r} takes no other key (got {', '.join(others)})")
        if t["follow"] not in own:
            raise DisturbError(f"{config.where(table_key('groups', name) + '.hinge.follow')} = {t['follow']!r}: no group of that name "
                               f"has a hinge of its own (hinges: {', '.join(own) or 'none'})")
        followers[t["follow"]].append(name)
    hinges, elements, blockers = [], [], []
    taken = np.zeros(len(surface), bool)
    for name in _carried_after_carriers(own, config):
        t = own[name]
        where = lambda key: config.where(f"{table_key('groups', name)}.hinge.{key}")
        names = [name, *followers[name]]
        index = members(names)
        in_exposed, in_blockers = np.isin(exposed.group, index), np.isin(surface.group, index)
        if not in_blockers.any():
            raise DisturbError(f"{config.where(table_key('groups', name) + '.hinge')}: group {name!r} has no element to turn")
        if (taken & in_blockers).any():
            raise DisturbError(f"{config.where(table_key('groups', name) + '.hinge')}: its elements already turn with another hinge")
        taken |= in_blockers
        groups = tuple(surface.group_names[g] for g in index)
        hinges.append(_hinge(t, name, groups, exposed, in_exposed & ~back, where, config.base_dir))
        elements.append(in_exposed)
        blockers.append(in_blockers)
    art = Articulation(hinges, elements, blockers)
    if config["spacecraft"]["com_follows_parts"]:
        _add_masses(art, config, surface, tables, closed, center_of_mass, inertia, mass)
    return art


def _hinge(t: dict, name: str, groups: tuple[str, ...], exposed: Surface, front: np.ndarray, where, base: Path) -> Hinge:
    for key in ("axis", "point"):
        if t[key] is None:
            raise DisturbError(f"{where(key)}: missing (the hinge {'axis' if key == 'axis' else 'point'}, body frame)")
    axis = np.array(t["axis"])
    if not np.linalg.norm(axis) > 0.0:
        raise DisturbError(f"{where('axis')} = {t['axis']}: a hinge axis needs a non-zero length")
    axis = axis / np.linalg.norm(axis)
    track = None if t["track"] == "none" else t["track"]
    if track is not None and t["law"] is not None:
        raise DisturbError(f"{where('law')}: give track or law, not both")
    if t["limits"] is not None:
        lo, hi = t["limits"]
        if track is None:
            raise DisturbError(f"{where('limits')}: limits go with track")
        if not lo < hi:
            raise DisturbError(f"{where('limits')} = [{lo:g}, {hi:g}]: expected [min, max] with min < max")
        if hi - lo > 360.0:
            raise DisturbError(f"{where('limits')} = [{lo:g}, {hi:g}]: spans more than 360 degrees")
    normal = None
    if track is not None:
        normal = _reference_normal(t, name, exposed, front, where)
        if np.linalg.norm(np.cross(axis, normal)) < 1e-9:
            raise DisturbError(f"{where('normal')}: the reference normal lies along the hinge axis; turning cannot move it")
    elif t["normal"] is not None:
        raise DisturbError(f"{where('normal')}: the reference normal goes with track")
    law = _read_law(base / t["law"], t["law"], where("law")) if t["law"] is not None else None
    return Hinge(name, groups, axis, np.array(t["point"]), t["angle"], track,
                 None if t["limits"] is None else tuple(t["limits"]), normal, law, t["parent"])


def _carried_after_carriers(own: dict[str, dict], config: Config) -> list[str]:
    """The hinges of `own` (name: settings) in an order that puts each `parent` before the hinges it carries;
    a parent that is not a hinge of its own, or a loop of parents, is an error."""
    order: list[str] = []
    for name in own:
        chain = [name]
        while chain[-1] not in order:
            parent = own[chain[-1]]["parent"]
            if parent is None:
                break
            if parent not in own:
                raise DisturbError(f"{config.where(table_key('groups', chain[-1]) + '.hinge.parent')} = {parent!r}: no group of that name "
                                   f"has a hinge of its own (hinges: {', '.join(own)})")
            if parent in chain:
                loop = " -> ".join([*chain[chain.index(parent):], parent])
                raise DisturbError(f"{config.where(table_key('groups', chain[-1]) + '.hinge.parent')} = {parent!r}: a loop of parents ({loop})")
            chain.append(parent)
        order += [n for n in reversed(chain) if n not in order]
    return order


def _reference_normal(t: dict, name: str, exposed: Surface, front: np.ndarray, where) -> np.ndarray:
    if t["normal"] is not None:
        n = np.array(t["normal"])
        if not np.linalg.norm(n) > 0.0:
            raise DisturbError(f"{where('normal')} = {t['normal']}: expected a non-zero vector")
        return n / np.linalg.norm(n)
    normals = exposed.normals[front]
    mean = (exposed.areas[front] @ normals) if len(normals) else np.zeros(3)
    if not np.linalg.norm(mean) > 0.0 or np.min(normals @ (mean / np.linalg.norm(mean))) < np.cos(FLAT):
        raise DisturbError(f"{where('normal')}: group {name!r} has faces of several orientations; "
                           "give the reference normal that tracking turns, body frame as meshed")
    return mean / np.linalg.norm(mean)


def _read_law(path: Path, path_text: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and angles (degrees) of a CSV law; lines that do not start with a number are skipped."""
    try:
        rows = [r for r in csv.reader(path.read_text().splitlines()) if r and not r[0].lstrip().startswith("#")]
    except OSError:
        raise DisturbError(f"{name} = {path_text!r}: cannot read {path}") from None
    try:
        values = np.array([[float(x) for x in r] for r in rows if _numeric(r[0])], dtype=float)
    except ValueError:
        values = np.zeros((0, 0))
    if values.ndim != 2 or values.shape[1] != 2 or len(values) < 1 or not np.all(np.isfinite(values)) or np.any(np.diff(values[:, 0]) <= 0):
        raise DisturbError(f"{name} = {path_text!r}: expected rows of t (s, increasing), angle (degrees)")
    return values[:, 0].copy(), values[:, 1].copy()


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _add_masses(art: Articulation, config: Config, surface: Surface, tables: list[str | None], closed: np.ndarray,
                com: np.ndarray, inertia: np.ndarray | None, mass: float) -> None:
    """Each hinge's mass properties and the fixed rest's, for `Articulation.mass_at`."""
    if inertia is None:
        raise DisturbError(f"{config.where('spacecraft.com_follows_parts')}: needs the inertia (spacecraft.inertia or the mesh's)")
    parts = []
    moved = 0.0
    for h, mask in zip(art.hinges, art.blockers):
        names = sorted({tables[surface.group_names.index(g)] for g in h.groups})
        masses = {t: config["groups"][t]["mass"] for t in names}
        missing = [t for t, m in masses.items() if m is None]
        if missing:
            raise DisturbError(f"{config.where('spacecraft.com_follows_parts')}: give {table_key('groups', missing[0])}.mass, "
                               "the mass that turns with the hinge")
        label = np.array(tables, dtype=object)[surface.group[mask]]
        flags = {t: bool(closed[mask][label == t].all()) for t in names}
        c, j = mass_properties(surface.triangles[mask], None, flags, label, masses)
        parts.append((sum(masses.values()), c, j))
        moved += sum(masses.values())
    rest = mass - moved
    if rest <= 0.0:
        raise DisturbError(f"{config.where('spacecraft.mass')} = {mass:g} kg: the hinged groups' masses ({moved:g} kg) leave nothing fixed")
    first, second = mass * com, inertia + parallel_axis(mass, com)
    for m, c, j in parts:
        first, second = first - m * c, second - j - parallel_axis(m, c)
    art.parts_mass, art.rest_mass = parts, (rest, first, second)


def check_axis(config: Config, key: str) -> None:
    """Fail for a table axis of a hinge angle that the hinge does not use (it tracks or follows)."""
    parts = key.split(".")
    if len(parts) != 4 or parts[0] != "groups" or parts[2:] != ["hinge", "angle"]:
        return
    hinge = config["groups"].get(parts[1], {}).get("hinge")
    if hinge and (hinge["track"] != "none" or hinge["follow"] is not None or hinge["law"] is not None):
        how = "follows another hinge" if hinge["follow"] else "tracks" if hinge["track"] != "none" else "has a law"
        raise DisturbError(f"axis {key}: the hinge {how}, so its angle is not a free setting "
                           f"(--set {table_key('groups', parts[1])}.hinge.track=none for a fixed angle)")


def geometry_key(groups: dict) -> dict:
    """The `[groups]` settings without the hinge angles: what the built spacecraft depends on."""
    return {name: {**g, "hinge": {**g["hinge"], "angle": None}} if g.get("hinge") else g for name, g in groups.items()}
