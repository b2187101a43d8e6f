"""The command line starts at once: each command imports only the packages it uses.

Checked in a fresh interpreter (this one has imported everything already), by what lands in
`sys.modules`; `scripts/bench_startup.py` measures the time it saves.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from .conftest import CONFIGS, ROOT

# Optional heavy packages: the viewer, the cluster, tables, plots, NRLMSIS.
OPTIONAL = ["rerun", "dask", "distributed", "xarray", "pandas", "matplotlib", "pymsis"]
# What a mesh and its models need; the parser of `disturb --help` needs none of it.
MESH_AND_MODELS = ["scipy", "trimesh", "networkx", "embreex"]


def imported(code: str, names: list[str]) -> list[str]:
    """The packages of `names` that `code` imports, run in a fresh interpreter on this tree."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps([n for n in {names!r} if n in sys.modules]))"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


COMMANDS = ["info", "init", "run", "orbit", "view", "atmosphere", "sweep", "lookup"]


def imported_by_help(argv: list[str]) -> list[str]:
    """The modules numpy, disturb.* and the heavy packages that `disturb ARGV` (a --help) imports."""
    code = (f"import contextlib, io, sys\nfrom disturb.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()) as out:\n    assert main({argv!r}) == 0\n"
            "assert 'usage: disturb' in out.getvalue()\n"
            "print(__import__('json').dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
            f"{['numpy', 'disturb'] + OPTIONAL + MESH_AND_MODELS!r})))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.parametrize("argv", [["--help"], *([c, "--help"] for c in COMMANDS)], ids=" ".join)
def test_help_imports_no_numpy(argv):
    """`disturb --help` and every `disturb COMMAND --help` import no numpy and none of disturb's
    model modules: only the parser, its names (cli_choices) and the error type."""
    assert imported_by_help(argv) == ["disturb", "disturb.cli", "disturb.cli_choices", "disturb.errors"]


def test_help_names_are_the_packages():
    """The names the help and the schema offer before anything heavy is imported are those the
    package implements (the gas-surface models name themselves, and `tpmc.KERNEL_PARAMETERS`
    keeps the kernels' names with their parameters: both are checked against the light lists)."""
    from disturb import atmosphere, cli_choices, geometry, materials
    from disturb.models import gas_surface, tpmc

    assert cli_choices.MESH_UNITS == tuple(geometry.UNITS)
    assert cli_choices.MESH_SUFFIXES == geometry.MESH_SUFFIXES
    assert cli_choices.MATERIALS == tuple(materials.LIBRARY) == tuple(materials.LIBRARY_NOTES)
    assert cli_choices.ATMOSPHERE_MODELS == tuple(atmosphere.MODELS)
    assert cli_choices.GAS_SURFACE_MODELS == tuple(gas_surface.MODELS)
    assert cli_choices.TPMC_KERNELS == ("auto", *tpmc.KERNEL_PARAMETERS)


def test_help_imports_no_heavy_package():
    """`import disturb.cli` and building the whole parser (what `--help` prints) import none of
    the optional packages, nor scipy, trimesh or Embree."""
    code = "import disturb.cli\nhelp = disturb.cli.build_parser().format_help()\nassert 'sweep' in help"
    assert imported(code, OPTIONAL + MESH_AND_MODELS) == []


def _run(*args: str) -> str:
    """Code that runs `disturb run CUBESAT ARGS` in the probe's interpreter."""
    argv = ["run", str(CONFIGS / "cubesat-3u.toml"), *args]
    return ("import contextlib, io\nfrom disturb.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n    assert main({argv!r}) == 0")


def test_run_imports_no_optional_package():
    """`disturb run` on the CubeSat loads the mesh and the models with numpy and Embree alone: no
    trimesh, scipy or networkx (numpy readers, topology and erf), and no viewer, cluster, table or
    plot package (the seed atmosphere needs no NRLMSIS). The check can fail: Embree is there."""
    assert imported(_run(), OPTIONAL + MESH_AND_MODELS) == ["embreex"]
    assert imported(_run("--aoa", "10"), OPTIONAL + MESH_AND_MODELS) == ["embreex"]


# Modules of what `disturb run` on the CubeSat does not do: test molecules, multiple
# reflections, Earth radiation, gravity gradient, and their compiler.
NOT_RUN = ["disturb.models.tpmc", "disturb.models.molecules", "disturb.models.bounces", "disturb.models.bounce_kernels",
           "disturb.models.earth", "disturb.models.gravity", "numba", "concurrent.futures", "threadpoolctl"]


def test_run_imports_no_unused_model():
    """`disturb run` on the CubeSat (panel aerodynamics and single-bounce SRP on a small mesh)
    imports neither TPMC, bounces, the Earth models, gravity gradient nor numba, and makes no
    thread pool nor BLAS limit (every query is one chunk); asking for TPMC does import them, so
    the check can fail."""
    assert imported(_run(), NOT_RUN) == []
    tpmc = imported(_run("--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=2000"), NOT_RUN)
    assert {"disturb.models.tpmc", "numba", "threadpoolctl"} <= set(tpmc)


def test_quaternion_attitude_may_use_scipy():
    """`--quat` turns through scipy's Rotation, imported then only (the probe sees it, so it can see trimesh)."""
    assert imported(_run("--quat", "1,0,0,0"), ["scipy", "trimesh"]) == ["scipy"]


def test_every_package_is_installed():
    """pyproject.toml lists every package of disturb/ (the command handlers are one): an installed
    `disturb` would otherwise fail at its first command."""
    import tomllib

    listed = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "disturb").rglob("__init__.py")}
    assert sorted(listed) == sorted(found)


@pytest.mark.parametrize("argv", [["run", "c.toml", "--aoa=-10", "--set", "a=1", "--json"],
                                  ["sweep", "c.toml", "--sphere", "30", "--out", "t.nc"],
                                  ["atmosphere", "--altitude-km", "0:700:10", "--model", "nrlmsis"]], ids=lambda a: a[0])
def test_one_command_parser_parses_as_the_whole(argv):
    """`main` builds the parser of the command it runs only: the flags come out as the whole
    parser's, and a name that is no command gets the whole parser (its error lists them)."""
    from disturb.cli import build_parser

    assert vars(build_parser(argv[0]).parse_args(argv)) == vars(build_parser().parse_args(argv))
    assert build_parser("bogus").format_help() == build_parser().format_help()
    assert build_parser(argv[0]).format_help() != build_parser().format_help()
