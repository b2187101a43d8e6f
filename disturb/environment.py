"""The environment of one evaluation: free stream, solar pressure, orbit radius.

Built from the `[environment]` section: either an altitude with an atmosphere model
(seed, exponential or NRLMSIS) and a speed (default: circular orbit speed), or an explicit
free stream (density, temperature, molar mass, speed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from . import atmosphere
from .config import SCHEMA, Config
from .constants import ASTRONOMICAL_UNIT, EARTH_EQUATORIAL_RADIUS, EARTH_GM, SPEED_OF_LIGHT, UNIVERSAL_GAS_CONSTANT
from .errors import DisturbError
from .flow import flow_parameters, mean_free_path, regime
from .models.accommodation import Accommodation
from .models.aero import FreeStream
from .materials import Material
from .models.gas_surface import gas_surface_model
from .models.mixture import describe, from_number_densities
from .orbit import circular_speed
from .sun import shadow_fraction


@dataclass(frozen=True)
class Environment:
    """What the models need besides the spacecraft and its attitude.

    Attributes
    ----------
    altitude : float
        m above the spherical Earth (equatorial radius 6378.137 km).
    stream : FreeStream
        The atmosphere relative to the spacecraft.
    solar_flux : float
        Solar flux at the spacecraft, W/m^2 (distance and eclipse applied).
    solar_flux_1au : float
        Solar flux at 1 AU, W/m^2.
    mu : float
        Earth's gravitational parameter, m^3/s^2.
    sun_distance_au : float
        Sun distance, AU (4.4).
    shadow : float
        Visible share of the solar disc given by the caller (an orbit), in [0, 1]; already
        applied to `solar_flux`.
    eclipse : str
        Earth's shadow found per case from its Sun and nadir directions and the altitude:
        "none", "cylindrical" or "conical" (`sun.shadow_fraction`). Leave "none" when
        `shadow` comes from an orbit, or the shadow is applied twice.
    albedo : float
        Earth's global albedo `a` (5.2).
    earth_ir_flux : float or None
        Earth's infrared exitance `S_E`, W/m^2; None for `(1 - a) S / 4` (5.18).
    earth_elements : int
        Elements of the visible Earth cap for albedo and infrared (`models.earth`).
    state : AtmosphereState or None
        The atmosphere model's state at the altitude; None for an explicit free stream.
    """

    altitude: float
    stream: FreeStream
    solar_flux: float
    solar_flux_1au: float
    mu: float = EARTH_GM
    sun_distance_au: float = 1.0
    shadow: float = 1.0
    eclipse: str = "none"
    albedo: float = 0.34
    earth_ir_flux: float | None = None
    earth_elements: int = SCHEMA["environment"]["earth_elements"].default
    state: atmosphere.AtmosphereState | None = None

    @property
    def radius(self) -> float:
        """Orbit radius, m."""
        return EARTH_EQUATORIAL_RADIUS + self.altitude

    @property
    def eclipsed_solar_pressure(self) -> float:
        """p_s = S / c (4.5) at the spacecraft, Pa, with the caller's eclipse `shadow` applied:
        what lights the spacecraft (SRP)."""
        return self.solar_flux / SPEED_OF_LIGHT

    @property
    def unobstructed_solar_pressure(self) -> float:
        """p_s = S / c (4.4)-(4.5) at the Sun distance, Pa, no eclipse: what lights the Earth
        (albedo), and the scale of the SRP coefficient and of the tables' normalised SRP."""
        return self.sunlight_flux / SPEED_OF_LIGHT

    def visible_sun(self, nadir: np.ndarray, sun: np.ndarray) -> np.ndarray | float:
        """(m,) visible share of the solar disc per case from `eclipse` (1 where it is "none").

        `nadir` and `sun` are (m, 3) unit directions in body axes: the spacecraft sits at
        `-nadir * radius` from the Earth's centre and the Sun `sun_distance_au` beyond it
        along `sun`; `sun.shadow_fraction` does the geometry.
        """
        if self.eclipse == "none":
            return 1.0
        r_sc = -np.asarray(nadir, float) * self.radius
        r_sun = r_sc + np.asarray(sun, float) * (self.sun_distance_au * ASTRONOMICAL_UNIT)
        return shadow_fraction(r_sc, r_sun, self.eclipse)

    @property
    def sunlight_flux(self) -> float:
        """S = S0 (R0/R)^2 (4.4), W/m^2: the flux that lights the Earth, no eclipse."""
        return self.solar_flux_1au / self.sun_distance_au**2

    @property
    def earth_emission(self) -> float:
        """Earth's infrared exitance S_E, W/m^2: `earth_ir_flux`, else (1 - a) S / 4 (5.18)."""
        if self.earth_ir_flux is not None:
            return self.earth_ir_flux
        return (1.0 - self.albedo) * self.sunlight_flux / 4.0


class Environments(Sequence):
    """One environment per case, evaluated as one batch (the steps of an orbit).

    The per-case values the models use are arrays over the m cases (`altitude`, `radius`,
    `eclipsed_solar_pressure`, `unobstructed_solar_pressure`, `sunlight_flux`, `dynamic_pressure`); the free streams are the distinct
    ones (`streams`) with each case's index into them (`stream_index`), so the cases that
    share a stream share its gas-surface work while every case's rays are cast together.
    Indexing gives one case's `Environment`; `take` a sub-batch.
    """

    def __init__(self, cases: Sequence[Environment]) -> None:
        self.cases = tuple(cases)
        if not self.cases:
            raise DisturbError("no environment: expected one per case")
        self.altitude = np.array([e.altitude for e in self.cases], float)
        self.solar_flux = np.array([e.solar_flux for e in self.cases], float)
        self.sun_distance_au = np.array([e.sun_distance_au for e in self.cases], float)
        keys: dict[object, int] = {}
        self.stream_index = np.array([keys.setdefault(_key(e.stream), len(keys)) for e in self.cases])
        first = np.unique(self.stream_index, return_index=True)[1]
        self.streams = tuple(self.cases[i].stream for i in first)

    @classmethod
    def of(cls, env: "Environment | Sequence[Environment]", m: int) -> "Environments":
        """`env` for each of m cases: one environment repeated, or one per case."""
        if isinstance(env, Environments):
            out = env
        elif isinstance(env, Environment):
            out = cls([env] * m)
        else:
            out = cls(list(env))
        if len(out) != m:
            raise DisturbError(f"{len(out)} environments for {m} attitudes: expected one per attitude")
        return out

    def __len__(self) -> int:
        return len(self.cases)

    def __getitem__(self, i):
        return self.cases[i]

    def take(self, index: np.ndarray) -> "Environments":
        return Environments([self.cases[i] for i in np.asarray(index)])

    @property
    def radius(self) -> np.ndarray:
        """(m,) orbit radius, m."""
        return EARTH_EQUATORIAL_RADIUS + self.altitude

    @property
    def eclipsed_solar_pressure(self) -> np.ndarray:
        """(m,) p_s = S / c (4.5) at the spacecraft, Pa, with each case's `shadow` (eclipsed)."""
        return self.solar_flux / SPEED_OF_LIGHT

    @property
    def unobstructed_solar_pressure(self) -> np.ndarray:
        """(m,) p_s = S / c (4.4)-(4.5) at each case's Sun distance, Pa, no eclipse."""
        return self.sunlight_flux / SPEED_OF_LIGHT

    @property
    def sunlight_flux(self) -> np.ndarray:
        """(m,) S = S0 (R0/R)^2 (4.4), W/m^2: unobstructed, the flux that lights the Earth."""
        return np.array([e.sunlight_flux for e in self.cases])

    @property
    def earth_elements(self) -> int:
        """Elements of the visible Earth cap, which every case of a batch shares."""
        counts = {e.earth_elements for e in self.cases}
        if len(counts) > 1:
            raise DisturbError(f"environment.earth_elements varies within one batch ({sorted(counts)})")
        return counts.pop()

    @property
    def albedo(self) -> np.ndarray:
        """(m,) Earth's global albedo (5.2)."""
        return np.array([e.albedo for e in self.cases])

    @property
    def earth_emission(self) -> np.ndarray:
        """(m,) Earth's infrared exitance S_E, W/m^2 (`Environment.earth_emission`)."""
        return np.array([e.earth_emission for e in self.cases])

    @property
    def dynamic_pressure(self) -> np.ndarray:
        """(m,) q = rho v^2 / 2, Pa."""
        return np.array([s.dynamic_pressure for s in self.streams])[self.stream_index]

    def visible_sun(self, nadir: np.ndarray, sun: np.ndarray) -> np.ndarray:
        """(m,) visible share of the solar disc per case from its `eclipse` setting (`Environment.visible_sun`)."""
        out = np.ones(len(self))
        for model in {e.eclipse for e in self.cases} - {"none"}:
            rows = np.flatnonzero([e.eclipse == model for e in self.cases])
            out[rows] = self.take(rows)._shadow(nadir[rows], sun[rows], model)
        return out

    def _shadow(self, nadir: np.ndarray, sun: np.ndarray, model: str) -> np.ndarray:
        r_sc = -np.asarray(nadir, float) * self.radius[:, None]
        r_sun = r_sc + np.asarray(sun, float) * (self.sun_distance_au * ASTRONOMICAL_UNIT)[:, None]
        return shadow_fraction(r_sc, r_sun, model)

    def groups(self, *names: str) -> list[tuple[Environment, np.ndarray]]:
        """The cases that agree on the attributes `names`, as (one of their environments, their indices)."""
        keys: dict[tuple, list[int]] = {}
        for i, e in enumerate(self.cases):
            keys.setdefault(tuple(_key(getattr(e, n)) for n in names), []).append(i)
        return [(self.cases[idx[0]], np.array(idx)) for idx in keys.values()]


def _key(value: object) -> object:
    """`value` itself where it is hashable (equal streams group together), else its identity."""
    try:
        hash(value)
    except TypeError:
        return id(value)
    return value


@dataclass(frozen=True)
class Flow:
    """Flow numbers of the free stream around the spacecraft (seed 000, section 3.2).

    Attributes
    ----------
    knudsen : float
        `lambda / l_c`.
    regime : str
        "free-molecular" (Kn >= 10), "transition", "continuum" (Kn <= 0.01), or "vacuum"
        above the atmosphere models (Kn and the mean free path infinite).
    mach : float
        Speed over the speed of sound `sqrt(gamma R T)` at the kinetic temperature.
    speed_ratio : float
        Molecular speed ratio `s` (3.76).
    mean_free_path : float
        `lambda` (45), m.
    length : float
        Characteristic length `l_c`, m.
    """

    knudsen: float
    regime: str
    mach: float
    speed_ratio: float
    mean_free_path: float
    length: float

    @property
    def free_molecular(self) -> bool:
        """True where the free-molecular models are valid (Kn >= 10, seed 001 Table 3.1), or there is no gas."""
        return self.regime in ("free-molecular", "vacuum")

    def to_dict(self) -> dict[str, float | str | None]:
        """JSON-ready: the infinite Knudsen number and mean free path of a vacuum are None."""
        value = lambda v: None if isinstance(v, float) and not np.isfinite(v) else v
        return {k: value(getattr(self, k)) for k in ("knudsen", "regime", "mach", "speed_ratio", "mean_free_path", "length")}


def flow_regime(env: Environment, length: float) -> Flow:
    """Knudsen and Mach numbers, speed ratio and regime around a body of characteristic `length` (m).

    With an atmosphere model these are `flow.flow_parameters` of its state; an explicit
    free stream gets the mean free path (45) from its density and molar mass and the speed
    of sound `sqrt(gamma R T)` from its molar mass and kinetic temperature.
    """
    s = env.stream
    if s.density == 0.0:
        sound = np.sqrt(atmosphere.GAMMA * UNIVERSAL_GAS_CONSTANT / s.molar_mass * s.temperature)
        return Flow(np.inf, "vacuum", float(s.speed / sound), float(s.speed_ratio), np.inf, float(length))
    if env.state is not None:
        p = flow_parameters(env.state, s.speed, length)
        return Flow(float(p.knudsen), str(p.regime), float(p.mach), float(p.speed_ratio),
                    float(env.state.mean_free_path), float(length))
    lam = float(mean_free_path(s.density, s.molar_mass))
    knudsen = lam / length
    sound = np.sqrt(atmosphere.GAMMA * UNIVERSAL_GAS_CONSTANT / s.molar_mass * s.temperature)
    return Flow(float(knudsen), regime(knudsen), float(s.speed / sound), float(s.speed_ratio), float(lam), float(length))


def atmosphere_state(env_cfg: dict, altitude_m: float) -> atmosphere.AtmosphereState | None:
    """State of the configured atmosphere model at `altitude_m`.

    None for an explicit free stream, and above the models' top (`atmosphere.MAX_ALTITUDE_M`,
    2,000 km), where `free_stream` is a vacuum.
    """
    if env_cfg["density"] is not None or altitude_m > atmosphere.MAX_ALTITUDE_M:
        return None
    model = env_cfg["atmosphere"]
    kwargs = {}
    if model == "nrlmsis":
        kwargs = {k: env_cfg[k] for k in ("date", "latitude_deg", "longitude_deg", "f107", "f107a", "ap")}
        atmosphere.check_space_weather(kwargs, 'environment.atmosphere = "nrlmsis"', prefix="environment.")
    try:
        return atmosphere.atmosphere(altitude_m, model=model, **kwargs)
    except ValueError as exc:
        raise DisturbError(f"environment.altitude_km = {altitude_m / 1000.0:g} (atmosphere \"{model}\"): {exc}") from None


def free_stream(
    env_cfg: dict, altitude_m: float, speed: float | None = None, state: atmosphere.AtmosphereState | None = None
) -> FreeStream:
    """Free stream at `altitude_m` from the `[environment]` settings.

    `state` is `atmosphere_state(env_cfg, altitude_m)` where the caller has it already. The
    gas is `environment.composition` where given, else NRLMSIS's species, else one mean gas.
    """
    speed = speed or env_cfg["speed"] or float(circular_speed(EARTH_EQUATORIAL_RADIUS + altitude_m))
    if env_cfg["density"] is not None:
        return _with_gas(FreeStream(env_cfg["density"], env_cfg["temperature"], env_cfg["molar_mass"], speed), env_cfg, None)
    if state is None:
        state = atmosphere_state(env_cfg, altitude_m)
    if state is None:
        # Above the atmosphere models: no gas (the density at their top, 2,000 km, is ~1e-15
        # kg/m^3). The top's temperature and molar mass keep the speed ratio defined.
        top = atmosphere_state(env_cfg, atmosphere.MAX_ALTITUDE_M)
        return _with_gas(FreeStream(0.0, float(top.temperature), float(top.molar_mass), speed), env_cfg, top)
    return _with_gas(FreeStream(float(state.density), float(state.temperature), float(state.molar_mass), speed), env_cfg, state)


def _with_gas(stream: FreeStream, env_cfg: dict, state: atmosphere.AtmosphereState | None) -> FreeStream:
    """`stream` with its composition and the accommodation settings of `env_cfg`."""
    composition = env_cfg["composition"] or ()
    if not composition and state is not None and state.species_density is not None:
        composition = from_number_densities({k: float(n) for k, n in state.species_density.items()})
    accommodation = Accommodation(env_cfg["accommodation"], env_cfg["goodman_ks"], env_cfg["langmuir_k"])
    if accommodation.kind == "langmuir" and not composition:
        raise DisturbError(
            'environment.accommodation = "langmuir" needs the atomic-oxygen density: use environment.atmosphere = "nrlmsis" '
            "or give [environment.composition]"
        )
    return replace(stream, composition=tuple(composition), accommodation=accommodation)


def gas_surface_report(config: Config, env: Environment, materials: dict[str, Material]) -> dict:
    """`mixture.describe` of the configured gas-surface model in `env` for `materials`, with
    where the composition came from."""
    env_cfg, stream = config["environment"], env.stream
    if env_cfg["composition"]:
        source = "environment.composition"
    elif stream.composition:
        source = "NRLMSIS species"
    else:
        where = "explicit free stream" if env_cfg["density"] is not None else f"{env_cfg['atmosphere']} atmosphere"
        source = f"one mean gas of {stream.molar_mass:.5g} g/mol ({where})"
    return describe(gas_surface_model(config["models"]["gas_surface"]), stream, materials, source)


def from_config(config: Config, shadow: float = 1.0) -> Environment:
    """The environment a configuration describes; `shadow` scales the solar flux (eclipse)."""
    env = config["environment"]
    altitude = env["altitude_km"] * 1000.0
    flux_1au = env["solar_flux"]
    if not 0.0 <= shadow <= 1.0:
        raise DisturbError(f"shadow = {shadow!r}: expected the visible share of the Sun, in [0, 1]")
    state = atmosphere_state(env, altitude)
    return Environment(
        altitude=altitude,
        stream=free_stream(env, altitude, state=state),
        solar_flux=shadow * flux_1au / env["sun_distance_au"] ** 2,
        solar_flux_1au=flux_1au,
        sun_distance_au=env["sun_distance_au"],
        shadow=shadow,
        eclipse=env["eclipse"],
        albedo=env["albedo"],
        earth_ir_flux=env["earth_ir_flux"],
        earth_elements=env["earth_elements"],
        state=state,
    )
