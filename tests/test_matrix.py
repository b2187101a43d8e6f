"""Every command with every non-empty subset of the five models: exit 0, finite numbers,
total = sum of the models, and the same per-model loads whatever the other models are.

Each model alone is validated elsewhere; this matrix finds what breaks in combination
(a model subset with no aero and no SRP had no reference area and crashed `run` and `sweep`).
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from disturb import tables
from disturb.analysis import MODELS
from disturb.cli import main
from disturb.models.gas_surface import MODELS as GAS_MODELS

from .conftest import CONFIGS

SUBSETS = [s for r in range(1, len(MODELS) + 1) for s in itertools.combinations(MODELS, r)]
# Small but complete: the bundled CubeSat with few rays and a coarse Earth cap.
FAST = ["--set", "visibility.samples=4", "--set", "visibility.max_edge=0", "--set", "environment.earth_elements=12"]


def flags(models: tuple[str, ...]) -> list[str]:
    out = list(FAST)
    for m in MODELS:
        out += ["--set", f"models.{m}={'true' if m in models else 'false'}"]
    return out


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


@pytest.fixture(scope="module")
def alone():
    """Each model's loads when it runs alone, at the attitude the `run` cases use."""
    return {}


def run_json(capsys, models, *extra) -> dict:
    rc, out, err = cli(capsys, "run", CONFIGS / "cubesat-3u.toml", "--aoa", 20, "--aos", 10, "--sun", "0.3,0.5,0.8",
                       *flags(models), *extra, "--json")
    assert rc == 0, err
    assert "Traceback" not in err
    return json.loads(out)


def assert_total_is_the_sum(out: dict, models) -> None:
    """`run --json` output: exactly `models`, finite, and the total their sum to 1e-12."""
    assert set(out["by_model"]) == set(models)
    for key in ("force", "torque"):
        parts = np.sum([v[key] for v in out["by_model"].values()], axis=0)
        assert np.all(np.isfinite(out[key])), key
        np.testing.assert_allclose(out[key], parts, rtol=1e-12, atol=1e-30)


@pytest.mark.parametrize("models", SUBSETS, ids=["+".join(s) for s in SUBSETS])
def test_run_every_model_subset(models, capsys):
    out = run_json(capsys, models)
    assert_total_is_the_sum(out, models)
    # Each model's loads do not depend on which others run beside it.
    for m in models:
        single = run_json(capsys, (m,))["by_model"][m]
        np.testing.assert_allclose(out["by_model"][m]["force"], single["force"], rtol=1e-12, atol=1e-30)
        np.testing.assert_allclose(out["by_model"][m]["torque"], single["torque"], rtol=1e-12, atol=1e-30)
    # The human-readable table prints too.
    rc, text, err = cli(capsys, "run", CONFIGS / "cubesat-3u.toml", "--aoa", 20, *flags(models))
    assert rc == 0, err
    assert "total torque" in text


@pytest.mark.parametrize("models", SUBSETS, ids=["+".join(s) for s in SUBSETS])
def test_sweep_every_model_subset(models, capsys, tmp_path):
    out = tmp_path / "t.nc"
    rc, _, err = cli(capsys, "sweep", CONFIGS / "cubesat-3u.toml", "--aoa", "0:40:20", "--aos", "0:10:10",
                     "--sun", "0.3,0.5,0.8", *flags(models), "--out", out, "--quiet")
    assert rc == 0, err
    table = tables.open_table(out)
    for m in models:
        for kind in ("force", "torque"):
            values = table[f"{kind}_{m}"].values
            assert np.all(np.isfinite(values)), (m, kind)
    # A grid point equals `run` there, model by model.
    point = run_json(capsys, models)
    at = table.sel(aoa=20.0, aos=10.0)
    for m in models:
        np.testing.assert_allclose(at[f"force_{m}"].values, point["by_model"][m]["force"], rtol=1e-9, atol=1e-25)
        np.testing.assert_allclose(at[f"torque_{m}"].values, point["by_model"][m]["torque"], rtol=1e-9, atol=1e-25)


@pytest.mark.parametrize("models", SUBSETS, ids=["+".join(s) for s in SUBSETS])
def test_orbit_every_model_subset(models, capsys, tmp_path):
    out = tmp_path / "o.nc"
    rc, text, err = cli(capsys, "orbit", CONFIGS / "cubesat-3u.toml", "--duration", 60, "--step", 30, *flags(models),
                        "--out", out, "--json")
    assert rc == 0, err
    summary = json.loads(text)
    from disturb import table_files

    ds = table_files.read_netcdf(out)  # the model names are the CF label coordinate model_label in the file
    assert list(ds["model"].values) == [*models, "total"]
    for kind in ("force", "torque", "momentum_body"):
        values = ds[kind].values
        assert values.shape == (len(models) + 1, 3, 3) and np.all(np.isfinite(values)), kind
        np.testing.assert_allclose(values[-1], values[:-1].sum(axis=0), rtol=1e-12, atol=1e-30)
    assert set(summary["models"]) >= set(models)


@pytest.mark.parametrize("models", SUBSETS[:: 3] + [SUBSETS[-1]], ids=lambda s: "+".join(s))
def test_view_model_subsets(models, capsys, tmp_path):
    rrd = tmp_path / "v.rrd"
    rc, _, err = cli(capsys, "view", CONFIGS / "cubesat-3u.toml", "--aoa", "0:20:10", *flags(models), "--rrd", rrd)
    assert rc == 0, err
    assert rrd.stat().st_size > 0


METHODS = {
    "tpmc": ["--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=4000"],
    "bounces": ["--set", "radiation.bounces=2", "--set", "radiation.diffuse_rays=2"],
}
# Bounces trace every radiation source: the Sun's light and the Earth cap's (albedo, infrared).
MIXED = [(method, s) for method in METHODS for s in SUBSETS
         if (method == "tpmc" and "aero" in s) or (method == "bounces" and {"srp", "albedo", "earth_ir"} & set(s))]


@pytest.mark.parametrize("models", SUBSETS, ids=["+".join(s) for s in SUBSETS])
def test_every_model_subset_with_the_lit_boxes_is_the_same_run(models, capsys, monkeypatch):
    """The panel models with the lit fractions' boxes from the first ray (`spacecraft.LIT_BOXES_FROM` = 1: the
    elements whose every ray misses the box in front of their face lit whole) against the default (too few rays, no
    boxes): every model subset's `run --json` the same to the bit."""
    from disturb import spacecraft

    plain = run_json(capsys, models)
    monkeypatch.setattr(spacecraft, "LIT_BOXES_FROM", 1)
    assert run_json(capsys, models) == plain


@pytest.mark.parametrize("method, models", MIXED, ids=[f"{m}-" + "+".join(s) for m, s in MIXED])
def test_run_every_model_subset_with_each_method(method, models, capsys):
    """The test-particle aerodynamics and the SRP bounces beside every other model: finite, total = sum."""
    out = run_json(capsys, models, *METHODS[method])
    assert_total_is_the_sum(out, models)
    if method == "tpmc":
        assert np.all(np.isfinite(out["standard_error"]["force_aero"])) and np.all(np.array(out["standard_error"]["force_aero"]) > 0)


# Every gas-surface model, a Sun-tracking hinge and SRP bounces through sweep -> lookup:
# each option was validated on its own; here it crosses the table and interpolation paths.
OPTIONS = {
    **{f"gas-{name}": (CONFIGS / "cubesat-3u.toml", ["--set", f"models.gas_surface={name}"]) for name in GAS_MODELS},
    "hinge-tracking": (CONFIGS / "box-wing-tracking.toml", ["--set", "models.gravity_gradient=false"]),
    # A chain: the tracking array carried by a turned boom (its angle found in the boom's frame).
    "hinge-chain-tracking": (CONFIGS / "box-wing-tracking.toml", ["--set", "models.gravity_gradient=false",
                                                                  "--set", "groups.boom.hinge.axis=[0.0, 0.0, 1.0]",
                                                                  "--set", "groups.boom.hinge.point=[0.0, 0.5, 0.0]",
                                                                  "--set", "groups.boom.hinge.angle=15.0",
                                                                  "--set", 'groups.array.hinge.parent="boom"']),
    "bounces": (CONFIGS / "cubesat-3u.toml", ["--set", "radiation.bounces=2", "--set", "radiation.diffuse_rays=2"]),
    "tpmc": (CONFIGS / "cubesat-3u.toml", ["--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=4000"]),
    "bounces-earth": (CONFIGS / "cubesat-3u.toml", ["--set", "radiation.bounces=2", "--set", "radiation.diffuse_rays=2",
                                                    "--set", "models.albedo=true", "--set", "models.earth_ir=true"]),
    # The isothermal body's emission of bounced light, through the cached Earth-cap loads and per element alike.
    "bounces-earth-isothermal": (CONFIGS / "cubesat-3u.toml", ["--set", "radiation.bounces=2", "--set", "radiation.diffuse_rays=2",
                                                               "--set", "models.albedo=true", "--set", "models.earth_ir=true",
                                                               *(a for m in ("aluminium", "solar_cell", "cfrp")
                                                                 for a in ("--set", f'materials.{m}.reemission="isothermal"')),
                                                               "--set", "materials.cfrp.emissivity=0.3"]),
    # Each source's elements in several blocks of their own generators (`bounces.FIRST_RAYS` set small by the test).
    "bounces-earth-blocks": (CONFIGS / "cubesat-3u.toml", ["--set", "radiation.bounces=3", "--set", "radiation.diffuse_rays=2",
                                                           "--set", "models.albedo=true", "--set", "models.earth_ir=true"]),
    "bounces-sun-only": (CONFIGS / "cubesat-3u.toml", ["--set", "radiation.bounces=2", "--set", "radiation.earth_bounces=false",
                                                       "--set", "models.albedo=true", "--set", "models.earth_ir=true"]),
    # Molecules and bounced light among parts that turn with the attitude (several Embree scenes, posed per case).
    "tpmc-bounces-hinge-tracking": (CONFIGS / "box-wing-tracking.toml", ["--set", "models.gravity_gradient=false",
                                                                         "--set", "models.aero_method=tpmc",
                                                                         "--set", "tpmc.molecules=4000", "--set", "radiation.bounces=2",
                                                                         "--set", "radiation.diffuse_rays=2"]),
    # The panel models with the lit fractions' boxes from the first ray (`spacecraft.LIT_BOXES_FROM` set to 1 by the
    # test): every model, the Earth cap's lit directions too.
    "panel-lit-boxes": (CONFIGS / "cubesat-3u.toml", ["--set", "models.albedo=true", "--set", "models.earth_ir=true"]),
    "tpmc-mixture-dria": (CONFIGS / "cubesat-3u.toml", ["--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=4000",
                                                        "--set", "models.gas_surface=dria", "--set", "environment.accommodation=goodman",
                                                        "--set", "environment.composition={O = 0.7, N2 = 0.3}"]),
}


@pytest.mark.parametrize("option", list(OPTIONS))
def test_each_option_table_point_equals_run_and_both_lookups(option, capsys, tmp_path, monkeypatch):
    config, extra = OPTIONS[option]
    if option.endswith("-blocks"):
        from disturb.models import bounces

        monkeypatch.setattr(bounces, "FIRST_RAYS", 48)  # 4 elements a block (4 samples, 2 diffuse rays): a dozen lit a source
    if option == "panel-lit-boxes":
        from disturb import spacecraft

        monkeypatch.setattr(spacecraft, "LIT_BOXES_FROM", 1)
    extra = [*FAST, *extra]
    out = tmp_path / "t.nc"
    rc, _, err = cli(capsys, "sweep", config, "--aoa", "-30:60:30", "--aos", "-20:20:10", *extra, "--out", out, "--quiet")
    assert rc == 0, err
    rc, text, err = cli(capsys, "run", config, "--aoa", 30, "--aos", 10, *extra, "--json")
    assert rc == 0, err
    run = json.loads(text)
    for method in ("linear", "cubic"):
        rc, text, err = cli(capsys, "lookup", out, "--aoa", 30, "--aos", 10, "--method", method, "--json")
        assert rc == 0, err
        looked = json.loads(text)
        assert set(looked["by_model"]) == set(run["by_model"]), method
        for model, loads in run["by_model"].items():
            for key in ("force", "torque"):
                expected = np.array(loads[key])
                np.testing.assert_allclose(looked["by_model"][model][key], expected, rtol=0,
                                           atol=1e-9 * np.abs(expected).max(), err_msg=(method, model, key))
        # The totals, coefficients and (TPMC) standard errors cross the same paths: each must equal run's.
        for key in ("force", "torque"):
            np.testing.assert_allclose(looked["total"][key], run[key], rtol=0, atol=1e-9 * np.abs(run[key]).max(),
                                       err_msg=(method, "total", key))
        # A table has one reference area for every attitude, run the projected area at its own: C A_ref agrees.
        area = run["reference_area"] / looked["reference_area"]
        for name, value in run["coefficients"].items():
            assert looked["coefficients"][name] == pytest.approx(value * area, rel=1e-9, abs=1e-12), (method, name)
        assert set(looked.get("standard_error", {})) == set(run.get("standard_error", {})), method
        for name, value in run.get("standard_error", {}).items():
            scaled = np.array(value) * (area if name[0] == "C" else 1.0)
            np.testing.assert_allclose(looked["standard_error"][name], scaled, rtol=1e-9, atol=0, err_msg=(method, name))


def orbit_and_view(capsys, tmp_path, config, extra: list):
    """`orbit` (two steps) and `view` (two attitudes) of `config` with the flags `extra`: the orbit's table, whose
    per-step loads are finite and whose total is the sum of the models, once a recording was written."""
    from disturb import table_files

    out = tmp_path / "o.nc"
    rc, _, err = cli(capsys, "orbit", config, "--duration", 60, "--step", 30, *extra, "--out", out, "--quiet")
    assert rc == 0, err
    ds = table_files.read_netcdf(out)
    for kind in ("force", "torque"):
        values = ds[kind].values
        assert np.all(np.isfinite(values)), kind
        np.testing.assert_allclose(values[-1], values[:-1].sum(axis=0), rtol=1e-12, atol=1e-30)
    rrd = tmp_path / "v.rrd"
    rc, _, err = cli(capsys, "view", config, "--aoa", "0:20:20", *extra, "--rrd", rrd, "--quiet")
    assert rc == 0, err
    assert rrd.stat().st_size > 0
    return ds


@pytest.mark.parametrize("method", list(METHODS))
def test_orbit_and_view_with_each_method_and_every_model(method, capsys, tmp_path):
    """TPMC and bounces (Sun and Earth light) beside all five models through `orbit` and `view`:
    finite per-step loads, total = sum of the models, and a recording written."""
    orbit_and_view(capsys, tmp_path, CONFIGS / "cubesat-3u.toml", [*flags(SUBSETS[-1]), *METHODS[method]])


def test_orbit_and_view_with_molecules_and_bounces_among_tracking_parts(capsys, tmp_path):
    """TPMC and SRP bounces on the box-wing whose arrays track the Sun, through `orbit` (a new pose each step: the
    arrays' Embree scene placed anew, not rebuilt) and `view`: finite per-step loads, total = sum of the models,
    positive TPMC standard errors, and a recording written."""
    extra = [*FAST, "--set", "models.gravity_gradient=false", *METHODS["tpmc"], *METHODS["bounces"]]
    ds = orbit_and_view(capsys, tmp_path, CONFIGS / "box-wing-tracking.toml", extra)
    assert np.all(ds["torque_aero_se"].values > 0) and ds.attrs["aero_method"] == "tpmc"


def test_orbit_and_view_with_the_lit_boxes_are_those_without(capsys, tmp_path, monkeypatch):
    """Every model through `orbit` and `view` with the lit fractions' boxes from the first ray (`LIT_BOXES_FROM` = 1),
    on the CubeSat and on the box-wing whose arrays track the Sun (a pose a step, each deciding its own boxes): the
    orbit's table the same to the bit as without them."""
    from disturb import spacecraft

    default = spacecraft.LIT_BOXES_FROM
    for config, extra in ((CONFIGS / "cubesat-3u.toml", flags(SUBSETS[-1])),
                          (CONFIGS / "box-wing-tracking.toml", [*flags(SUBSETS[-1]), "--set", "models.gravity_gradient=false"])):
        tables = {}
        for name, threshold in (("plain", default), ("boxed", 1)):
            monkeypatch.setattr(spacecraft, "LIT_BOXES_FROM", threshold)
            folder = tmp_path / config.stem / name
            folder.mkdir(parents=True)
            ds = orbit_and_view(capsys, folder, config, extra)
            tables[name] = {kind: ds[kind].values.copy() for kind in ("force", "torque")}
        for kind in ("force", "torque"):
            assert np.array_equal(tables["boxed"][kind], tables["plain"][kind]), (config.name, kind)


def test_orbit_and_view_with_bounces_in_blocks(capsys, tmp_path, monkeypatch):
    """Bounced Sun and Earth light with each source's elements in several blocks (`bounces.FIRST_RAYS` small) beside
    every model through `orbit` and `view`: finite per-step loads, total = sum of the models, a recording written."""
    from disturb.models import bounces

    monkeypatch.setattr(bounces, "FIRST_RAYS", 48)
    orbit_and_view(capsys, tmp_path, CONFIGS / "cubesat-3u.toml", [*flags(SUBSETS[-1]), *METHODS["bounces"]])
