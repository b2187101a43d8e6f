"""The spacecraft model: exposed surface elements with materials, mass properties, visibility.

`build_spacecraft(config)` reads the mesh, carves face selections into groups, refines,
exposes the back faces of two-sided sheets, assigns materials and builds the Embree scene
(once; every attitude reuses it).

Mass properties: `spacecraft.inertia` and `spacecraft.center_of_mass` when the
configuration gives them, else from the mesh (front faces) by `mass.mass_properties`:

- a group with `[groups.NAME] mass` is its own uniform part: a solid if its elements are
  closed, a thin shell if they are open (a group that mixes both is an error);
- the rest of `spacecraft.mass` goes to the other groups together: a uniform solid over
  their closed parts when they have any (their open sheets then carry no mass, with a
  warning when the inertia or centre of mass is used), else a uniform thin shell;
- group masses above `spacecraft.mass`, or below it with no other group to take the rest,
  are errors. The inertia is about the mesh's centre of mass even when the configuration
  places the centre of mass elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .config import Config, material_of, table_key
from .errors import DisturbError
from .geometry import Surface, buried, default_max_edge, load_surface, refine
from .loads import GroupSums, Loads, SurfaceLoads, total_surface
from .lru_cache import LruCache
from .mass import mass_properties
from .materials import Material, MaterialArrays
from .raytrace import Tracer
from .visibility import Visibility

if TYPE_CHECKING:
    from .articulation import Articulation

# Nadir and altitude cases whose Earth-cap loads a spacecraft keeps: one Earth-pointing orbit needs one.
EARTH_CACHE_CASES = 64
# Lit rays (half the elements facing each direction) a spacecraft's evaluations that trace nothing ask for before they
# let the boxes in front of the faces light whole elements too (`Spacecraft.lit_filter`): from there the boxes save
# more than numba's start-up and their own cost, about a second (16 s once after installing, compiling them); they
# save 10-16 ns a ray on the box-wing and the CubeSat. A panel sweep of 684 attitudes took 24 s on the box-wing refined
# to 86k elements, 17-19 s with them from the start (its lit fractions 16.8 s, 10.3 s); 0.9 s on the CubeSat either way.
LIT_BOXES_FROM = 100_000_000


@dataclass
class Spacecraft:
    """Exposed surface elements and the properties the models need.

    Attributes
    ----------
    surface : Surface
        Exposed elements, body frame, m: each mesh triangle after refinement, plus a
        reversed copy of each triangle of a two-sided group (its back face).
    material : MaterialArrays
        Per-element material properties.
    back : (n,) bool
        True for the back-face copies of two-sided groups.
    blockers : (k, 3, 3) float64
        Triangles that cast shadows (each mesh triangle once).
    closed : (n,) bool
        True for elements of a part that encloses a volume (found before refinement).
    blocker_of : (n,) int
        The blocker triangle each element is a copy of (for closest-hit tracing).
    center_of_mass : (3,) float64
        Body frame, m.
    mass : float
        kg.
    inertia : (3, 3) float64
        About the centre of mass, body axes, kg m^2: from the configuration, or from the
        mesh and the masses (about the mesh's centre of mass).
    reference_area, reference_length : float or None
        Coefficient references from the configuration (None: projected area / diagonal).
    materials : dict
        Material of each name used.
    mass_model : str
        Where the inertia came from: "configuration", or the mesh parts and their masses.
    warnings : list of str
        Things the user should know about the model (printed by the command line).
    earth_cache : LruCache
        Albedo and infrared loads per Earth element at unit pressure, by nadir and altitude
        (`models.earth.unit_cap_loads`), for the last `EARTH_CACHE_CASES` of them.
    articulation : Articulation or None
        Hinged groups (`disturb.articulation`); `evaluate` moves them case by case.
    """

    surface: Surface
    material: MaterialArrays
    back: np.ndarray
    blockers: np.ndarray
    center_of_mass: np.ndarray
    mass: float
    inertia: np.ndarray | None = None
    reference_area: float | None = None
    reference_length: float | None = None
    closed: np.ndarray | None = None
    blocker_of: np.ndarray | None = None
    samples: int = 16
    earth_samples: int = 4
    threads: int | None = None
    materials: dict[str, Material] = field(default_factory=dict)
    group_material: dict[str, tuple[str, str | None]] = field(default_factory=dict)
    mass_model: str = "configuration"
    warnings: list[str] = field(default_factory=list)
    earth_cache: LruCache = field(default_factory=lambda: LruCache(EARTH_CACHE_CASES), repr=False, compare=False)
    articulation: Articulation | None = None

    def __len__(self) -> int:
        return len(self.surface)

    @cached_property
    def visibility(self) -> Visibility:
        """The Embree scene and sample rays, built on first use."""
        s = self.surface
        parts = self.articulation.blockers if self.articulation else ()
        return Visibility(s.triangles, s.normals, self.blockers, samples=self.samples, threads=self.threads, parts=parts)

    @property
    def tracer(self) -> Tracer:
        """Closest-hit queries on the visibility scenes, built on first use (and anew for a posed copy)."""
        cached = self.__dict__.get("_tracer")
        if cached is None or cached.visibility is not self.visibility:
            s = self.surface
            cached = self.__dict__["_tracer"] = Tracer(self.visibility, s.triangles, s.normals, self.blocker_of, self.back,
                                                              self.closed)
        return cached

    def lit_filter(self, directions: int, samples: int, traced: bool):
        """What lets `Visibility.lit` light whole the elements whose every ray misses the box in front of their face
        (`raytrace.LitFilter`), for a call of `directions` directions at `samples` rays an element: where anything is
        traced (`traced`: the compiled loops and the boxes are there anyway) or once this spacecraft's lit rays, this
        call's included, are many enough to pay for them (`LIT_BOXES_FROM`); else None. The lit fractions are the same
        either way."""
        if not traced:
            rays = self.__dict__["_lit_rays"] = self.__dict__.get("_lit_rays", 0) + directions * len(self) * samples // 2
            if rays < LIT_BOXES_FROM:
                return None
            from . import clearance  # numba, and the compiled loops' first compile after installing
            from .progress import note_first_compile

            note_first_compile(clearance.__file__, "ray-box")
        return self.tracer.lit_filter(directions)

    @cached_property
    def group_sums(self) -> GroupSums:
        """Constants for summing surface or element loads per group (`loads.total_surface`, `loads.total`)."""
        s = self.surface
        return GroupSums.of(s.normals, s.centroids, s.group, s.group_names)

    def total(self, loads: SurfaceLoads) -> Loads:
        """Force and torque about the centre of mass of surface loads, in total and per group."""
        return total_surface(loads, self.group_sums, self.center_of_mass)

    @property
    def length(self) -> float:
        """Reference length for moment coefficients, m (default: the mesh diagonal)."""
        return self.reference_length or self.surface.scale

    def two_sided_elements(self, group: int) -> tuple[int, int]:
        """Of group `group`'s front faces: how many have their back face exposed too, and how many are open (by
        default only the single sheets among the open parts are two-sided: `geometry.sheet_parts`)."""
        members = self.surface.group == group
        return int((members & self.back).sum()), int((members & ~self.back & ~self.closed).sum())


def build_spacecraft(config: Config) -> Spacecraft:
    """Build the `Spacecraft` a validated configuration describes."""
    sc_cfg, vis_cfg = config["spacecraft"], config["visibility"]
    read = config.mesh_read
    if read and read[:2] == (config.mesh_path, sc_cfg["units"]):
        surface = read[2]
    else:
        surface = load_surface(config.mesh_path, sc_cfg["units"])
    warnings: list[str] = list(surface.warnings)
    surface = _select_groups(surface, config)

    # Closed parts are found before refinement: refining splits neighbours differently,
    # and the T-junctions it leaves would make a closed bus look open.
    closed = surface.closed_mask
    bodies = [surface.triangles[part] for part in surface.closed_parts]
    max_edge = vis_cfg["max_edge"]
    if max_edge == "auto":
        max_edge = default_max_edge(surface)
    coarse = surface
    sheet, wrapping = coarse.sheets
    if max_edge > 0:
        surface, parent = refine(surface, max_edge)
        closed, sheet = closed[parent], sheet[parent]

    materials: dict[str, Material] = {}
    front_index = np.zeros(len(surface), int)
    names: list[str] = []
    back_parts: list[tuple[np.ndarray, int]] = []
    group_material: dict[str, tuple[str, str | None]] = {}
    for g, group in enumerate(surface.group_names):
        members = surface.group == g
        if not members.any():
            continue
        settings = _group_settings(config, surface, group)
        two_sided = settings["two_sided"]
        # Back faces belong to sheets only: the back of a closed part's face is inside it.
        if two_sided is None:
            backs = members & sheet
        elif two_sided:
            backs = members & ~closed
            if not backs.any():
                raise DisturbError(f"{config.where(table_key('groups', group) + '.two_sided')}: group {group!r} is a closed body; two_sided is for single sheets")
        else:
            backs = np.zeros(len(surface), bool)
        front = settings["material"]
        back = (settings["back_material"] or front) if backs.any() else None
        group_material[group] = (front, back)
        for name in (front, back):
            if name is not None and name not in materials:
                materials[name] = material_of(config, name)
                names.append(name)
        front_index[members] = names.index(front)
        if backs.any():
            back_parts.append((np.flatnonzero(backs), names.index(back)))
        unsure = [part for part in wrapping if coarse.group[part[0]] == g]
        if unsure and two_sided is not False:
            where = places(unsure, coarse.centroids)
            warnings.append(f"group {group!r} has open parts that wrap a volume whose inner faces no direction sees "
                            f"(parts welded together?): {where}; they are {'two' if two_sided else 'one'}-sided: give them "
                            f"groups of their own to choose (groups.NAME.two_sided)")

    blockers = surface.triangles
    back_elements = np.concatenate([idx for idx, _ in back_parts]) if back_parts else np.zeros(0, int)
    back_material = np.concatenate([np.full(len(idx), m) for idx, m in back_parts]) if back_parts else np.zeros(0, int)
    exposed = Surface(
        np.concatenate([surface.triangles, surface.triangles[back_elements][:, ::-1]]),
        np.concatenate([surface.group, surface.group[back_elements]]),
        surface.group_names,
        surface.group_materials,
    )
    index = np.concatenate([front_index, back_material])
    back = np.r_[np.zeros(len(surface), bool), np.ones(len(back_elements), bool)]
    exposed_closed = np.r_[closed, np.zeros(len(back_elements), bool)]
    blocker_of = np.r_[np.arange(len(surface)), back_elements]
    keep = ~buried(exposed, bodies)
    if not keep.all():
        warnings.append(f"{int((~keep).sum()):,} elements lie against another closed part (touching bodies) and are not exposed")
        exposed, index, back, exposed_closed = exposed.subset(keep), index[keep], back[keep], exposed_closed[keep]
        blocker_of = blocker_of[keep]
    material = MaterialArrays.from_materials([materials[n] for n in names], index)
    isothermal = [n for n in names if materials[n].reemission == "isothermal"]
    if isothermal and all(materials[n].emissivity == 0.0 for n in isothermal):
        raise DisturbError(f"{config.where(f'materials.{isothermal[0]}.emissivity')} = 0: the isothermal body "
                           f"(reemission = \"isothermal\": {', '.join(isothermal)}) cannot emit what it absorbs; "
                           "give it an emissivity above 0")
    if len(exposed) > LARGE_MESH:
        warnings.append(f"{len(exposed):,} elements: expect about {len(exposed) * BYTES_PER_ELEMENT / 1e9:.1f} GB of memory "
                        "(a larger visibility.max_edge, or 0 for no refinement, makes fewer)")

    com, inertia, mass_model = sc_cfg["center_of_mass"], sc_cfg["inertia"], "configuration"
    if com is None or inertia is None:
        mesh_com, mesh_inertia, mass_model = _mass_properties(config, surface, closed, warnings)
        if inertia is None and com is not None and config["models"]["gravity_gradient"] \
                and np.linalg.norm(np.subtract(com, mesh_com)) > 1e-6 * surface.scale:
            warnings.append(
                f"the gravity gradient uses the mesh's inertia, which is about the mesh's centre of mass "
                f"[{', '.join(f'{x:.4g}' for x in mesh_com)}] m, with spacecraft.center_of_mass "
                f"[{', '.join(f'{x:.4g}' for x in com)}] m: give spacecraft.inertia about that point, or groups.NAME.mass "
                "and no center_of_mass")
        com = mesh_com if com is None else com
        inertia = mesh_inertia if inertia is None else inertia
    com, inertia = np.array(com, dtype=float), np.array(inertia, dtype=float)
    if sc_cfg["inertia"] is not None and not (np.allclose(inertia, inertia.T) and np.all(np.linalg.eigvalsh(inertia) > 0)):
        raise DisturbError(f"{config.where('spacecraft.inertia')}: must be symmetric positive definite")
    tables = [_table_name(config, surface, g) for g in surface.group_names]
    hinges = None
    if any(g["hinge"] is not None for g in config["groups"].values()):  # the hinges' modules only where there are hinges
        from . import hinge_config

        hinges = hinge_config.from_config(config, surface, tables, closed, exposed, back, com, inertia, sc_cfg["mass"])
    return Spacecraft(
        surface=exposed,
        material=material,
        back=back,
        blockers=blockers,
        closed=exposed_closed,
        blocker_of=blocker_of,
        center_of_mass=com,
        mass=sc_cfg["mass"],
        inertia=inertia,
        reference_area=sc_cfg["reference_area"],
        reference_length=sc_cfg["reference_length"],
        samples=vis_cfg["samples"],
        earth_samples=vis_cfg["earth_samples"],
        threads=vis_cfg["threads"] or None,
        materials=materials,
        group_material=group_material,
        mass_model=mass_model,
        warnings=warnings,
        articulation=hinges,
    )


_REST = "(other groups)"
# Above this many elements a run says how much memory it takes: 1.3M elements peaked at
# 4.8 GB in `disturb run` with aero and SRP (3.7 kB each).
LARGE_MESH = 500_000
BYTES_PER_ELEMENT = 3_700


def _mass_properties(config: Config, surface: Surface, closed: np.ndarray, warnings: list[str]) -> tuple[np.ndarray, np.ndarray, str]:
    """Centre of mass, inertia and a description of the mass model (module notes) of the front faces."""
    total_mass = config["spacecraft"]["mass"]
    label = np.full(len(surface), _REST, dtype=object)
    masses: dict[str, float] = {}
    for g, group in enumerate(surface.group_names):
        table = _table_name(config, surface, group)
        members = surface.group == g
        if table is None or config["groups"][table].get("mass") is None or not members.any():
            continue
        if closed[members].any() and not closed[members].all():
            raise DisturbError(f"{config.where(table_key('groups', table) + '.mass')}: group {table!r} mixes closed and open parts; "
                               "split it with `box` or `normal` selections and give each part its mass")
        label[members] = table
        masses[table] = config["groups"][table]["mass"]
    remaining = total_mass - sum(masses.values())
    tol = 1e-9 * total_mass
    if remaining < -tol:
        raise DisturbError(f"{config.where('spacecraft.mass')} = {total_mass:g} kg is less than the group masses ({sum(masses.values()):g} kg)")
    rest = label == _REST
    if not rest.any() and remaining > tol:
        raise DisturbError(f"{config.where('spacecraft.mass')} = {total_mass:g} kg: the group masses add up to {sum(masses.values()):g} kg and no other group takes the rest")
    massless = rest.copy()
    if rest.any() and remaining > tol:
        # The rest is one uniform solid over the closed parts, else one thin shell.
        massless = rest & ~closed if (rest & closed).any() else np.zeros(len(surface), bool)
        masses[_REST] = remaining
    keep = ~massless
    parts = {name: bool(closed[(label == name) & keep].all()) for name in masses}
    com, inertia = mass_properties(surface.triangles[keep], None, parts, label[keep], masses)

    groups_of = lambda mask: [surface.group_names[g] for g in np.flatnonzero(np.bincount(surface.group[mask], minlength=1))]
    lines = [
        f"{' + '.join(groups_of(rest & keep)) if name == _REST else name} {m:g} kg {'solid' if parts[name] else 'thin shell'}"
        for name, m in masses.items()
    ]
    if massless.any():
        names = groups_of(massless)
        # Only open sheets are ever left massless: saying so keeps a group whose closed parts carry the mass
        # (named on the line before) from reading as massless as a whole.
        lines.append(f"massless: the open sheets of {', '.join(names)}")
        sc_cfg = config["spacecraft"]
        if (config["models"]["gravity_gradient"] and sc_cfg["inertia"] is None) or sc_cfg["center_of_mass"] is None:
            warnings.append(f"the open sheets of {', '.join(names)} carry no mass in the mass properties from the mesh "
                            f"(give groups.NAME.mass, or spacecraft.inertia and spacecraft.center_of_mass)")
    shown = np.where(np.abs(com) < 1e-12 * surface.scale, 0.0, com) + 0.0  # no 1e-18 rounding noise
    lines.append("centre of mass [" + ", ".join(f"{x:.6g}" for x in shown) + "] m")
    return com, inertia, "mesh: " + "; ".join(lines)


# Parts a warning names at most (LRO's bus had 24 of them): the largest, then how many more.
PLACES = 5


def places(parts: list[np.ndarray], centroids: np.ndarray) -> str:
    """Where some parts (lists of element indices) are, for a warning: the `PLACES` largest by their elements' mean
    centroid, then the count of the rest."""
    parts = sorted(parts, key=len, reverse=True)
    out = "; ".join(f"{len(p):,} element{'s' if len(p) != 1 else ''} around "
                    f"[{', '.join(f'{x:.3g}' for x in centroids[p].mean(axis=0))}] m" for p in parts[:PLACES])
    rest = parts[PLACES:]
    return out + (f"; and {len(rest)} more parts of {sum(map(len, rest)):,} elements" if rest else "")


def _table_name(config: Config, surface: Surface, group: str) -> str | None:
    """Name of the [groups.NAME] table that applies to a mesh group (its own, or its file material's)."""
    if group in config["groups"]:
        return group
    material = surface.group_materials.get(group)
    return material if material in config["groups"] else None


def _group_settings(config: Config, surface: Surface, group: str) -> dict:
    """Settings of a mesh group: its own [groups.NAME] table, or that of its file material."""
    groups = config["groups"]
    if group in groups:
        return groups[group]
    material = surface.group_materials.get(group)
    if material in groups:
        return groups[material]
    return {"material": "default", "two_sided": None, "back_material": None}


def _select_groups(surface: Surface, config: Config) -> Surface:
    """Carve [groups.NAME] tables with `normal` or `box` selections out of the mesh groups."""
    group = surface.group.copy()
    names = list(surface.group_names)
    for name, settings in config["groups"].items():
        if settings["normal"] is None and settings["box"] is None:
            if name not in names and name not in surface.group_materials.values():
                known = ", ".join(names)
                raise DisturbError(f"{config.where(table_key('groups', name))}: no mesh group {name!r} (mesh groups: {known}); add `normal` or `box` to select faces")
            continue
        mask = np.ones(len(surface), bool)
        if settings["normal"] is not None:
            axis = np.array(settings["normal"])
            if not np.linalg.norm(axis) > 0:
                raise DisturbError(f"{config.where(table_key('groups', name) + '.normal')}: must be a non-zero vector")
            cos = surface.normals @ (axis / np.linalg.norm(axis))
            mask &= cos >= np.cos(np.radians(settings["within_deg"])) - 1e-12
        if settings["box"] is not None:
            lo, hi = np.array(settings["box"])
            mask &= np.all((surface.centroids >= lo) & (surface.centroids <= hi), axis=1)
        if not mask.any():
            raise DisturbError(f"{config.where(table_key('groups', name))}: the selection matches no element")
        if name not in names:
            names.append(name)
        group[mask] = names.index(name)
    if names == surface.group_names and np.array_equal(group, surface.group):
        return surface  # nothing carved: keep its parts and sheets, found once
    return Surface(surface.triangles, group, names, surface.group_materials)
