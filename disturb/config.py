"""TOML configuration: schema, defaults, `--set` overrides and validation (a bare mesh's is in `bare_mesh`).

A configuration is a nested dict. Every key the tool knows is declared in `SCHEMA` with
its type, default, allowed range and meaning; anything else is an error that names the
key, so a misspelt setting is never silently ignored.
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .cli_choices import ACCOMMODATION, ATMOSPHERE_MODELS, DEFAULT_DATE, GAS_SURFACE_MODELS, MESH_UNITS, TPMC_KERNELS
from .errors import DisturbError
from .materials import LIBRARY, REEMISSION, Material
from .models.accommodation import Accommodation


@dataclass(frozen=True)
class Key:
    """One configuration key: its type, default and allowed values.

    `kind` is one of "float", "int", "bool", "str", "vec2", "vec3", "mat3", "length" (a float or
    the string "auto"), "composition" (a table of species fractions, `mixture.parse_composition`),
    "table" (validated against `SUBTABLES[key]`). `lo`/`hi` bound numbers (`open_lo` makes
    the lower bound strict);
    `choices` lists allowed strings.
    """

    kind: str
    default: Any = None
    doc: str = ""
    lo: float | None = None
    hi: float | None = None
    open_lo: bool = False
    choices: tuple[str, ...] = ()


MATERIAL = {
    "specular": Key("float", Material.specular, "specularly reflected fraction of sunlight", 0, 1),
    "diffuse": Key("float", Material.diffuse, "diffusely reflected fraction", 0, 1),
    "absorbed": Key("float", None, "absorbed fraction; default 1 - specular - diffuse", 0, 1),
    "emissivity": Key("float", Material.emissivity, "infrared hemispherical emissivity", 0, 1),
    "sigma_n": Key("float", Material.sigma_n, "normal momentum accommodation (Schaaf-Chambre)", 0, 1),
    "sigma_t": Key("float", Material.sigma_t, "tangential momentum accommodation (Schaaf-Chambre)", 0, 1),
    "accommodation": Key("float", Material.accommodation, "energy accommodation (Sentman, DRIA, Cook)", 0, 1),
    "alpha_n": Key("float", Material.alpha_n, "normal energy accommodation (CLL; its tangential one is sigma_t)", 0, 1),
    "gas_specular": Key("float", Material.gas_specular, "specularly reflected fraction of the molecules (Maxwell)", 0, 1),
    "surface_mass": Key("float", Material.surface_mass, "mean atomic mass of the surface, g/mol (Goodman accommodation)", 0, 1e3, open_lo=True),
    "wall_temperature": Key("float", Material.wall_temperature, "surface temperature, K", 0, 1e4, open_lo=True),
    "reemission": Key("str", Material.reemission, "thermal re-emission of absorbed sunlight", choices=REEMISSION),
}

GROUP = {
    "material": Key("str", "default", "material of the group's front faces"),
    "two_sided": Key("bool", None, "expose both faces of the group's open sheets; default: every part that is a single sheet, seen from behind, is two-sided, closed parts never are"),
    "back_material": Key("str", None, "material of the back faces of a two-sided group; default `material`"),
    "normal": Key("vec3", None, "select elements whose normal is within `within_deg` of this vector"),
    "within_deg": Key("float", 1.0, "angular tolerance of `normal`, degrees", 0, 180),
    "box": Key("mat3", None, "select elements whose centroid is inside [[xmin,ymin,zmin],[xmax,ymax,zmax]], m"),
    "mass": Key("float", None, "mass of the group, kg, for the inertia from the mesh; the rest of spacecraft.mass goes to the other groups", 0, 1e7, open_lo=True),
    "hinge": Key("table", None, "the group turns about a hinge, by angle or track = \"sun\" (README, Moving parts)"),
}

# A hinge: the group's vertices turn by `angle` about `axis` through `point` (docs/theory.md).
HINGE = {
    "axis": Key("vec3", None, "hinge axis, body frame (any length but zero)"),
    "point": Key("vec3", None, "a point on the hinge axis, body frame, m"),
    "angle": Key("float", 0.0, "angle, degrees, right hand about axis, 0 = as meshed (with track: the angle when the target is along the axis)", -360, 360),
    "track": Key("str", "none", "turn the reference normal, each case, towards the Sun or the flow (away from it: anti-flow); "
                 "none: fixed at angle", choices=("none", "sun", "flow", "anti-flow")),
    "limits": Key("vec2", None, "with track: [min, max] angle, degrees"),
    "normal": Key("vec3", None, "reference normal that track turns, body frame as meshed; default the group's (flat) face normal"),
    "law": Key("str", None, "CSV of t (s since the orbit epoch), angle (degrees), interpolated linearly (disturb orbit)"),
    "follow": Key("str", None, "turn with the hinge of this group (same axis, point and angle); no other key"),
    "parent": Key("str", None, "the group whose hinged part carries this hinge (a chain: an array on a yoke on a boom); "
                  "axis, point and normal as meshed, turned with that part"),
}
SUBTABLES = {"hinge": HINGE}

SCHEMA: dict[str, dict[str, Key]] = {
    "spacecraft": {
        "mesh": Key("str", None, "mesh file, relative to the configuration file"),
        "units": Key("str", "m", "length unit of the mesh", choices=MESH_UNITS),
        "center_of_mass": Key("vec3", None, "centre of mass, body frame, m; default the mesh's mass-properties centre of mass"),
        "mass": Key("float", 1.0, "total mass, kg", 0, 1e7, open_lo=True),
        "inertia": Key("mat3", None, "inertia matrix about the centre of mass, body axes, kg m^2; default from the mesh and the masses"),
        "reference_area": Key("float", None, "reference area of the coefficients, m^2; default projected area", 0, 1e6, True),
        "reference_length": Key("float", None, "reference length of moment coefficients, m; default mesh diagonal", 0, 1e4, True),
        "com_follows_parts": Key("bool", False, "recompute the centre of mass and inertia for each hinge angle from the "
                                 "hinged groups' groups.NAME.mass (default: held fixed as configured, at the meshed angles)"),
    },
    "environment": {
        "altitude_km": Key("float", 400.0, "altitude above the spherical Earth, km", 0, 1e5),
        "atmosphere": Key("str", "seed", "atmosphere model", choices=ATMOSPHERE_MODELS),
        "speed": Key("float", None, "speed relative to the atmosphere, m/s; default circular orbit speed", 0, 1e5, True),
        "density": Key("float", None, "explicit free-stream density, kg/m^3 (overrides the atmosphere)", 0, 1e2, True),
        "temperature": Key("float", None, "explicit free-stream kinetic temperature, K", 0, 1e5, True),
        "molar_mass": Key("float", None, "explicit free-stream mean molar mass, g/mol; default from composition", 1, 1e3),
        "composition": Key("composition", None, "[environment.composition]: mass (basis = \"mass\") or number (basis = \"number\") "
                           "fractions by species (N2, O2, O, He, H, Ar, N, anomalous_O); default NRLMSIS's species, one mean gas otherwise"),
        "accommodation": Key("str", "fixed", "energy accommodation of the gas-surface model: the materials' own (fixed), "
                             "Goodman's, or Langmuir atomic-oxygen coverage over Goodman's", choices=ACCOMMODATION),
        "goodman_ks": Key("float", Accommodation.goodman_ks, "Goodman's K_s (2.4 ADBSat, 3.6 Walker 2014)", 2.4, 3.6),
        "langmuir_k": Key("float", Accommodation.langmuir_k, "Langmuir constant of atomic-oxygen adsorption, 1/Torr", 0, 1e12, True),
        "date": Key("str", DEFAULT_DATE, "UTC date and time (ISO 8601), for NRLMSIS"),
        "latitude_deg": Key("float", 0.0, "geodetic latitude for NRLMSIS, degrees", -90, 90),
        "longitude_deg": Key("float", 0.0, "longitude for NRLMSIS, degrees", -360, 360),
        "f107": Key("float", None, "daily F10.7 solar flux, sfu (required by NRLMSIS)", 0, 1e3),
        "f107a": Key("float", None, "81-day mean F10.7, sfu (required by NRLMSIS)", 0, 1e3),
        "ap": Key("float", None, "daily geomagnetic Ap index (required by NRLMSIS)", 0, 400),
        "sun": Key("vec3", None, "direction to the Sun, body frame; default the attitude's source direction"),
        "solar_flux": Key("float", 1361.0, "solar flux at 1 AU, W/m^2 (the seed uses 1353)", 0, 1e5, True),
        "sun_distance_au": Key("float", 1.0, "Sun distance, AU", 1e-3, 1e3),
        "eclipse": Key("str", "none", "Earth's shadow from each case's Sun and nadir directions and the altitude "
                       "(conical: umbra and penumbra); keep none when an orbit gives the shadow",
                       choices=("none", "cylindrical", "conical")),
        "albedo": Key("float", 0.34, "Earth's global albedo (seed 5.1)", 0, 1),
        "earth_ir_flux": Key("float", None, "Earth's infrared exitance, W/m^2; default (1 - albedo) S/4 (seed 5.18)", 0, 1e4),
        "earth_elements": Key("int", 192, "elements of the visible Earth cap for albedo and infrared (rounded to 3 k^2)", 1, 100_000),
    },
    "models": {
        "aero": Key("bool", True, "free-molecular aerodynamics"),
        "srp": Key("bool", True, "solar radiation pressure"),
        "albedo": Key("bool", False, "Earth albedo radiation pressure"),
        "earth_ir": Key("bool", False, "Earth infrared radiation pressure"),
        "gravity_gradient": Key("bool", False, "gravity-gradient torque"),
        "gas_surface": Key("str", "schaaf-chambre", "gas-surface interaction model (docs/theory.md); sentman and dria differ in "
                           "the re-emission speed only: Moe's sqrt(2/3 ...) and Doornbos's sqrt(1/2 ...)", choices=GAS_SURFACE_MODELS),
        "aero_method": Key("str", "panel", "aerodynamics by the panel method (no re-hits) or test-particle Monte Carlo "
                           "(molecules followed through every reflection; settings in [tpmc])", choices=("panel", "tpmc")),
    },
    "radiation": {
        "bounces": Key("int", 1, "surface interactions followed per photon (Sun, albedo, Earth infrared); 1 = the single-bounce model", 1, 100),
        "diffuse_rays": Key("int", 4, "cosine-weighted rays carrying each primary diffuse reflection on (bounces > 1)", 1, 1000),
        "min_power": Key("float", 1e-3, "reflected rays below this fraction of their primary ray's power are not traced on", 0, 1),
        "seed": Key("int", 0, "seed of the diffuse-ray directions", 0, None),
        "earth_bounces": Key("bool", True, "trace albedo and Earth-infrared light on as well (bounces > 1); false: "
                             "the Sun's only (each Earth element is a source: cost about earth_elements times the Sun's)"),
    },
    "tpmc": {
        "molecules": Key("int", None, "test molecules per attitude (at least 2: a standard error needs two); default: "
                         "until standard_error is reached", 2, None),
        "standard_error": Key("float", 0.005, "target standard error of the drag, relative to the drag", 0, 1, open_lo=True),
        "max_molecules": Key("int", 20_000_000, "most test molecules per attitude when aiming at standard_error (at least 2)",
                             2, None),
        "kernel": Key("str", "auto", "scattering kernel of the test molecules: auto (that of models.gas_surface, with "
                      "its material parameters and accommodation) or one of the models' kernels, or specular",
                      choices=TPMC_KERNELS),
        "seed": Key("int", 0, "seed of the test molecules: same seed, same numbers", 0, None),
    },
    "orbit": {
        "epoch": Key("str", "2026-01-01T00:00:00", "UTC epoch of the elements (ISO 8601); `disturb orbit --epoch` overrides it"),
        "altitude_km": Key("float", None, "semi-major axis minus the Earth radius, km (a circular orbit's altitude); default environment.altitude_km", 0, 1e5),
        "a_km": Key("float", None, "semi-major axis, km (instead of altitude_km)", 0, 1e7, open_lo=True),
        "e": Key("float", 0.0, "eccentricity, 0 <= e < 1", 0, None),
        "i_deg": Key("float", 0.0, "inclination, degrees", 0, 180),
        "raan_deg": Key("float", 0.0, "right ascension of the ascending node, degrees", -360, 360),
        "argp_deg": Key("float", 0.0, "argument of perigee, degrees", -360, 360),
        "nu_deg": Key("float", 0.0, "true anomaly at the epoch, degrees", -360, 360),
        "corotating": Key("bool", True, "the atmosphere turns with the Earth: the flow is v - omega x r"),
        "eclipse": Key("str", "conical", "Earth shadow model scaling the solar flux", choices=("conical", "cylindrical", "none")),
    },
    "visibility": {
        "samples": Key("int", 16, "rays per element (a square number)", 1, 10_000),
        "earth_samples": Key("int", 4, "rays per element towards each Earth element (albedo, infrared; a square number)", 1, 10_000),
        "max_edge": Key("length", "auto", "refine elements to this edge length, m; \"auto\" = diagonal/25; 0 = no refinement", 0),
        "threads": Key("int", 0, "threads calling Embree; 0 = all cores", 0, 1024),
    },
}
# Tables whose keys are names chosen by the user, each validated against a sub-schema.
NAMED_TABLES = {"materials": MATERIAL, "groups": GROUP}


@dataclass
class Config:
    """A validated configuration.

    Attributes
    ----------
    data : dict
        Every section with defaults filled in.
    path : Path or None
        The TOML file it came from; relative paths in it are relative to its folder.
    mesh_read : (Path, str, Surface) or None
        The mesh file, units and `Surface` read to make this configuration (a bare mesh):
        building the spacecraft takes it rather than reading and classifying the mesh again.
    """

    data: dict[str, Any]
    path: Path | None = None
    mesh_read: tuple | None = field(default=None, repr=False, compare=False)

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.data[section]

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path else Path.cwd()

    @property
    def mesh_path(self) -> Path:
        return (self.base_dir / self.data["spacecraft"]["mesh"]).resolve()

    def where(self, key: str) -> str:
        return f"{self.path}: {key}" if self.path else key


def load_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Read, override and validate a TOML configuration file.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    overrides : list of str
        `dotted.key=value` settings applied after reading; values are TOML values
        (`300`, `false`, `"nrlmsis"`, `[0, 0, 1]`), a bare word is taken as a string.
    """
    path = Path(path)
    if not path.is_file():
        raise DisturbError(f"{path}: configuration file not found")
    try:
        raw = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DisturbError(f"{path}: not valid TOML ({exc})") from None
    return from_dict(apply_overrides(raw, overrides), path)


def apply_overrides(raw: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Set `dotted.key=value` strings into a copy of `raw`."""
    raw = copy.deepcopy(raw)
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise DisturbError(f"--set {item!r}: expected dotted.key=value")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        node = raw
        *parents, leaf = _key_path(key.strip(), item)
        for p in parents:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise DisturbError(f"--set {item!r}: {p} is not a table")
        node[leaf] = value
    return raw


def toml_key(name: str) -> str:
    """`name` as a TOML key: bare if it can be, else quoted (`"panel.001"`)."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else json.dumps(name, ensure_ascii=False)


def table_key(section: str, name: str) -> str:
    """`section.name` as TOML (and `--set`) reads it: `groups."panel.001"` for a group named panel.001."""
    return f"{section}.{toml_key(name)}"


def _key_path(key: str, item: str) -> list[str]:
    """The names of a dotted key as TOML reads it: `groups."panel.001".material` is three, not four."""
    try:
        node = tomllib.loads(f"{key} = 0")
    except tomllib.TOMLDecodeError:
        raise DisturbError(f"--set {item!r}: {key!r} is not a dotted key (quote a name that has dots or spaces: "
                           f'groups."panel.001".material=...)') from None
    path = []
    while isinstance(node, dict):
        (name, node), = node.items()
        path.append(name)
    return path


def from_dict(raw: dict[str, Any], path: Path | None = None) -> Config:
    """Validate a configuration given as a dict and fill in defaults."""
    where = (lambda key: f"{path}: {key}") if path else (lambda key: key)
    data: dict[str, Any] = {}
    for section in raw:
        if section not in SCHEMA and section not in NAMED_TABLES:
            raise DisturbError(f"{where(section)}: unknown section (expected one of {', '.join([*SCHEMA, *NAMED_TABLES])})")
    for section, keys in SCHEMA.items():
        data[section] = _table(raw.get(section, {}), keys, section, where)
    for section, keys in NAMED_TABLES.items():
        table = raw.get(section, {})
        if not isinstance(table, dict):
            raise DisturbError(f"{where(section)}: expected a table of named [{section}.NAME] tables")
        data[section] = {name: _table(value, keys, table_key(section, name), where) for name, value in table.items()}
    for name, material in data["materials"].items():
        _check_fractions(material, table_key("materials", name), where)
    if data["spacecraft"]["mesh"] is None:
        raise DisturbError(f"{where('spacecraft.mesh')}: missing (the mesh file of the spacecraft)")
    env = data["environment"]
    model = data["models"]["gas_surface"]
    if env["accommodation"] != "fixed":
        from .models.gas_surface import MODELS  # the models themselves only where one is asked for

        if not MODELS[model].uses_accommodation:
            raise DisturbError(f"{where('environment.accommodation')} = {env['accommodation']!r}: models.gas_surface = {model!r} "
                               "has no energy accommodation; use fixed, or one of "
                               + ", ".join(k for k, m in MODELS.items() if m.uses_accommodation))
    if env["composition"] and env["density"] is not None:
        from .models.mixture import mean_molar_mass

        mean = mean_molar_mass(env["composition"])
        if env["molar_mass"] is not None and abs(env["molar_mass"] / mean - 1.0) > 1e-3:
            raise DisturbError(f"{where('environment.molar_mass')} = {env['molar_mass']:g}: the composition's mean molar mass "
                               f"is {mean:.6g} g/mol; give one of the two, or both consistent")
        env["molar_mass"] = mean
    explicit = [k for k in ("density", "temperature", "molar_mass") if env[k] is not None]
    if explicit and len(explicit) < 3:
        missing = sorted({"density", "temperature", "molar_mass"} - set(explicit))
        raise DisturbError(f"{where('environment')}: an explicit free stream needs density, temperature and molar_mass "
                           f"or a composition (missing {', '.join(missing)})")
    return Config(data, path)


def _table(value: Any, keys: dict[str, Key], name: str, where) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise DisturbError(f"{where(name)}: expected a table, got {value!r}")
    for key in value:
        if key not in keys:
            raise DisturbError(f"{where(f'{name}.{key}')}: unknown key (expected one of {', '.join(keys)})")
    return {key: _value(value.get(key, spec.default), spec, f"{name}.{key}", where) for key, spec in keys.items()}


def _value(value: Any, spec: Key, name: str, where) -> Any:
    if value is None:
        return None
    kind = spec.kind
    if kind == "length" and value == "auto":
        return value
    if kind in ("float", "length"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DisturbError(f"{where(name)} = {value!r}: expected a number" + (' or "auto"' if kind == "length" else ""))
        value = float(value)
        if not math.isfinite(value):
            raise DisturbError(f"{where(name)} = {value!r}: expected a finite number")
        _check_range(value, spec, name, where)
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise DisturbError(f"{where(name)} = {value!r}: expected a whole number")
        _check_range(value, spec, name, where)
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise DisturbError(f"{where(name)} = {value!r}: expected true or false")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise DisturbError(f"{where(name)} = {value!r}: expected a string")
        if spec.choices and value not in spec.choices:
            raise DisturbError(f"{where(name)} = {value!r}: expected one of {', '.join(spec.choices)}")
        return value
    if kind == "composition":
        from .models.mixture import parse_composition

        return parse_composition(value, name, where)
    if kind == "vec3":
        return _numbers(value, (3,), name, where)
    if kind == "vec2":
        return _numbers(value, (2,), name, where)
    if kind == "table":
        return _table(value, SUBTABLES[name.rsplit(".", 1)[-1]], name, where)
    if kind == "mat3":
        return _numbers(value, (2, 3) if name.endswith(".box") else (3, 3), name, where)
    raise AssertionError(kind)


def _numbers(value: Any, shape: tuple[int, ...], name: str, where) -> list:
    rows = value if len(shape) == 2 else [value]
    ok = isinstance(value, list) and len(rows) == (shape[0] if len(shape) == 2 else 1)
    ok = ok and all(isinstance(r, list) and len(r) == shape[-1] for r in rows)
    ok = ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for r in rows for x in r)
    if not ok:
        what = f"{shape[-1]} numbers" if len(shape) == 1 else f"{shape[0]} rows of {shape[1]} numbers"
        raise DisturbError(f"{where(name)} = {value!r}: expected {what}")
    return [[float(x) for x in r] for r in rows] if len(shape) == 2 else [float(x) for x in value]


def _check_range(value: float, spec: Key, name: str, where) -> None:
    low_bad = spec.lo is not None and (value <= spec.lo if spec.open_lo else value < spec.lo)
    high_bad = spec.hi is not None and value > spec.hi
    if low_bad or high_bad:
        lo = "-inf" if spec.lo is None else f"{spec.lo:g}"
        hi = "inf" if spec.hi is None else f"{spec.hi:g}"
        bracket = "(" if spec.open_lo else "["
        raise DisturbError(f"{where(name)} = {value:g} is out of range {bracket}{lo}, {hi}]")


def _check_fractions(material: dict[str, Any], name: str, where) -> None:
    if material["absorbed"] is None:
        material["absorbed"] = 1.0 - material["specular"] - material["diffuse"]
    total = material["specular"] + material["diffuse"] + material["absorbed"]
    if abs(total - 1.0) > 1e-6 or material["absorbed"] < -1e-12:
        raise DisturbError(
            f"{where(name)}: specular + diffuse + absorbed = {total:.6g} "
            f"({material['specular']:g} + {material['diffuse']:g} + {material['absorbed']:g}); they must sum to 1"
        )
    material["absorbed"] = max(material["absorbed"], 0.0)


def material_of(config: Config, name: str) -> Material:
    """The `Material` named `name` in the configuration, else the built-in one of that name (`materials.LIBRARY`;
    "default" the tool's default values)."""
    if name in config["materials"]:
        return Material(**config["materials"][name])
    if name == "default":
        return Material()
    if name in LIBRARY:  # as `disturb init` lists them: "ready to give to a group by name"
        return LIBRARY[name]
    known = ", ".join(sorted(config["materials"])) or "none defined"
    raise DisturbError(f"{config.where('groups')}: material {name!r} is neither defined (materials: {known}) nor built in "
                       f"({', '.join(LIBRARY)})")
