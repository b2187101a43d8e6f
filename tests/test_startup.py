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
    """The names the help offers before anything heavy is imported are those the package accepts."""
    from disturb import atmosphere, cli_choices, geometry, materials

    assert cli_choices.MESH_UNITS == tuple(geometry.UNITS)
    assert cli_choices.MESH_SUFFIXES == geometry.MESH_SUFFIXES
    assert cli_choices.MATERIALS == tuple(materials.LIBRARY)
    assert cli_choices.ATMOSPHERE_MODELS == tuple(atmosphere.MODELS)


def test_help_imports_no_heavy_package():
    """`import disturb.cli` and building the whole parser (what `--help` prints) import none of
    the optional packages, nor scipy, trimesh or Embree."""
    code = "import disturb.cli\nhelp = disturb.cli.build_parser().format_help()\nassert 'sweep' in help"
    assert imported(code, OPTIONAL + MESH_AND_MODELS) == []


def test_run_imports_no_optional_package():
    """`disturb run` on the CubeSat loads the mesh and the models but no viewer, cluster, table or plot
    package (the seed atmosphere needs no NRLMSIS); the check itself can fail: the mesh packages are there."""
    code = ("import contextlib, io\nfrom disturb.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n    assert main(['run', {str(CONFIGS / 'cubesat-3u.toml')!r}]) == 0")
    assert imported(code, OPTIONAL + MESH_AND_MODELS) == MESH_AND_MODELS


def test_every_package_is_installed():
    """pyproject.toml lists every package of disturb/ (the command handlers are one): an installed
    `disturb` would otherwise fail at its first command."""
    import tomllib

    listed = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "disturb").rglob("__init__.py")}
    assert sorted(listed) == sorted(found)
