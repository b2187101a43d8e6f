"""Progress bars on stderr for the slow commands, and a "wrote PATH" line for every file written."""

from __future__ import annotations

import shutil

import pytest

from disturb.cli import main

from .conftest import CONFIGS

ORBIT = ["--duration", "600", "--step", "60"]


@pytest.fixture
def config(tmp_path):
    """The CubeSat configuration copied beside its mesh path, so `view` writes its default .rrd in tmp_path."""
    text = (CONFIGS / "cubesat-3u.toml").read_text().replace('mesh = "../meshes/', f'mesh = "{(CONFIGS.parent / "meshes").as_posix()}/')
    path = tmp_path / "sat.toml"
    path.write_text(text)
    return path


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return out, err


@pytest.mark.parametrize("command, label", [(["orbit", *ORBIT], "orbit loads"), (["view", "--aoa", "0:40:20", "--force"], "recording"),
                                            (["sweep", "--aoa", "0:40:20", "--out", "SWEEP"], "attitudes")])
def test_progress_shows_on_a_terminal_unless_quiet(config, capsys, monkeypatch, command, label):
    name, *flags = command
    flags = [str(config.with_name("t.nc")) if f == "SWEEP" else f for f in flags]
    monkeypatch.setenv("FORCE_COLOR", "1")  # rich takes stderr for a terminal
    assert label in run(capsys, name, config, *flags)[1]
    assert label not in run(capsys, name, config, *flags, "--quiet")[1]
    monkeypatch.delenv("FORCE_COLOR")
    assert label not in run(capsys, name, config, *flags)[1]  # stderr captured, not a terminal: no bar


def test_orbit_confirms_every_file_it_writes(config, tmp_path, capsys):
    nc, csv, png, rrd = (tmp_path / f"o.{k}" for k in ("nc", "csv", "png", "rrd"))
    out, err = run(capsys, "orbit", config, *ORBIT, "--out", nc, "--out", csv, "--plot", png, "--rrd", rrd, "--json")
    for path in (nc, csv, tmp_path / "o.csv.json", png, rrd):
        assert path.is_file() and f"wrote {path}" in err, path
    assert out.lstrip().startswith("{")  # stdout stays the JSON


def test_view_keeps_its_default_recording_unless_forced(config, capsys):
    default = config.with_suffix(".rrd")
    run(capsys, "view", config, "--quiet")
    first = default.stat().st_mtime_ns
    assert main(["view", str(config), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{default} exists" in err and "--force" in err
    assert default.stat().st_mtime_ns == first
    out, _ = run(capsys, "view", config, "--quiet", "--force")
    assert f"wrote {default}" in out
    other = config.with_name("other.rrd")
    shutil.copy(default, other)
    run(capsys, "view", config, "--quiet", "--rrd", other)  # a named --rrd is the user's choice: written


def test_first_compile_is_announced_on_a_terminal_only(tmp_path, monkeypatch):
    """The note shows when numba's cache beside the module is empty and stderr is a terminal; not once cached, not in logs;
    and once a process (two threads starting the same kernels printed it twice)."""
    import io

    from disturb import progress
    from disturb.progress import note_first_compile

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    module = tmp_path / "kernels.py"
    for tty, cached, shown in ((True, False, True), (True, True, False), (False, False, False)):
        if cached:
            (tmp_path / "__pycache__").mkdir(exist_ok=True)
            (tmp_path / "__pycache__" / "kernels.settle-12.py311.nbi").write_bytes(b"")
        err = Terminal() if tty else io.StringIO()
        monkeypatch.setattr("sys.stderr", err)
        monkeypatch.setattr(progress, "_NOTED", set())  # a new process
        note_first_compile(str(module), "TPMC")
        assert ("compiling the TPMC kernels" in err.getvalue()) == shown, (tty, cached)
        note_first_compile(str(module), "TPMC")
        assert err.getvalue().count("compiling") == shown


def test_first_compile_note_looks_where_numba_caches(tmp_path, monkeypatch):
    """With `NUMBA_CACHE_DIR` set numba keeps its cache there, not beside the module: the note looks there too (it
    announced a compile at every run), and says nothing once that cache holds the module's functions."""
    import io

    from numba.core import config

    from disturb import progress
    from disturb.progress import note_first_compile, numba_cache

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    module = tmp_path / "src" / "kernels.py"
    module.parent.mkdir()
    module.write_text("")
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "cache"))
    cache = numba_cache(str(module))
    assert cache.is_relative_to(tmp_path / "cache")
    for cached, shown in ((False, True), (True, False)):
        if cached:
            cache.mkdir(parents=True, exist_ok=True)
            (cache / "kernels.settle-12.py311.nbi").write_bytes(b"")
        err = Terminal()
        monkeypatch.setattr("sys.stderr", err)
        monkeypatch.setattr(progress, "_NOTED", set())  # a new process
        note_first_compile(str(module), "TPMC")
        assert ("compiling the TPMC kernels" in err.getvalue()) == shown, cached
    monkeypatch.setattr(config, "CACHE_DIR", "")
    assert numba_cache(str(module)) == module.parent / "__pycache__"  # a writable folder: beside the module

