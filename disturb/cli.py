"""The `disturb` command: its flags and `main`, a thin layer over the Python API.

The parser imports nothing heavy, so `--help` answers at once; each subcommand's handler
(`disturb.commands.NAME.command`) is imported when that command runs. User mistakes raise
`DisturbError` and come out as one line on stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import re
import signal
import sys
import threading
from pathlib import Path

from . import __version__
from .cli_choices import ATMOSPHERE_MODELS, DEFAULT_DATE, MATERIALS, MESH_SUFFIXES, MESH_UNITS
from .errors import DisturbError

EXAMPLES = """examples:
  disturb run meshes/cubesat-3u.obj --aoa 10 --aos 0      a bare mesh: the defaults it takes go to stderr
  disturb init meshes/cubesat-3u.obj -o my-sat.toml       write them into a configuration to edit
  disturb info configs/cubesat-3u.toml
  disturb run configs/cubesat-3u.toml --aoa 10 --aos 0
  disturb run configs/box-wing.toml --quat 1,0,0,0 --sun 0,1,0 --json
  disturb run configs/cubesat-3u.toml --set environment.altitude_km=300 --set models.srp=false
  disturb orbit configs/cubesat-3u.toml --epoch 2026-06-21T00:00:00 --duration 3orbits --out budget.nc
  disturb view configs/cubesat-3u.toml --aoa 0:90:10 --aos 20    then: rerun configs/cubesat-3u.rrd
  disturb atmosphere --altitude-km 0:700:10 --speed 7700 --length 1
"""


def add_common_flags(p: argparse.ArgumentParser, mesh_only: bool = False) -> None:
    """--units, --com, --altitude-km, --material: a bare mesh's defaults, a configuration's overrides."""
    title = "settings instead of the defaults" if mesh_only else \
        "common settings (for a bare mesh instead of its defaults; for a configuration, overrides)"
    group = p.add_argument_group(title)
    group.add_argument("--units", choices=MESH_UNITS, help="length unit of the mesh (default: guessed from its size)")
    group.add_argument("--com", metavar="X,Y,Z", help="centre of mass, body frame, m (default: from the mesh)")
    group.add_argument("--altitude-km", type=float, metavar="H", help="altitude, km (default 400)")
    group.add_argument("--material", metavar="NAME", help=f"built-in material of every group{'' if mesh_only else ', bare mesh only'}: "
                       f"{', '.join(MATERIALS)}")


def add_attitude_flags(p: argparse.ArgumentParser) -> None:
    group = p.add_argument_group("attitude (reference frame: +x along the velocity, +z nadir)")
    group.add_argument("--aoa", type=float, help="angle of attack, degrees (default 0)")
    group.add_argument("--aos", type=float, help="angle of sideslip, degrees (default 0)")
    group.add_argument("--quat", metavar="W,X,Y,Z", help="attitude quaternion, scalar first, reference to body")
    group.add_argument("--euler", metavar="SEQ:A,B,C", help="Euler angles in degrees, e.g. ZYX:yaw,pitch,roll")
    p.add_argument("--sun", metavar="X,Y,Z", help="direction to the Sun, body frame (default: environment.sun, else the flow direction)")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or with `only` naming one, of that command alone (what
    `main` parses a command with: building the others' flags is a tenth of a small run).
    An `only` that names no command gives the whole parser, whose error lists them."""
    parser = _Parser(
        prog="disturb",
        description="Environmental disturbance forces and torques on a spacecraft from its surface mesh.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"disturb {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    parser.commands = sub.choices  # each command's parser, for `main` to report flags it does not know

    built = []

    def command(name: str, help: str, example: str) -> argparse.ArgumentParser:
        if only is not None and name != only:
            return _Unbuilt()
        built.append(name)
        return sub.add_parser(name, help=help, description=help, epilog=f"example:\n  {example}",
                              formatter_class=argparse.RawDescriptionHelpFormatter)

    def config_flags(p: argparse.ArgumentParser) -> None:
        p.add_argument("config", type=Path, metavar="CONFIG",
                       help=f"configuration file (TOML), or a bare mesh ({' '.join(MESH_SUFFIXES)}) run with defaults printed on stderr")
        p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a configuration key, e.g. environment.altitude_km=300")
        add_common_flags(p)

    p = command("info", "describe the spacecraft model: elements, groups, materials, mass",
                "disturb info configs/cubesat-3u.toml\n  disturb info meshes/cubesat-3u-mm.stl      (a bare mesh: units guessed, mm here)")
    config_flags(p)

    p = command("init", "write a commented starter configuration for a mesh, to edit",
                "disturb init meshes/cubesat-3u.obj -o my-sat.toml --material aluminium")
    p.add_argument("mesh", type=Path, metavar="MESH", help=f"the mesh ({' '.join(MESH_SUFFIXES)})")
    p.add_argument("-o", "--output", type=Path, metavar="CONFIG", help="configuration to write (default: MESH's name with .toml, here)")
    p.add_argument("--force", action="store_true", help="overwrite CONFIG if it exists")
    add_common_flags(p, mesh_only=True)

    p = command("run", "forces and torques at one attitude",
                "disturb run configs/cubesat-3u.toml --aoa 10 --aos 0 --json\n"
                "  disturb run meshes/cubesat-3u.obj --aoa 10 --material aluminium   (a bare mesh with defaults)")
    config_flags(p)
    add_attitude_flags(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")

    p = command("orbit", "disturbance torques and accumulated angular momentum over an orbit",
                "disturb orbit configs/cubesat-3u.toml --epoch 2026-06-21T00:00:00 --duration 1orbit --step 10 "
                "--attitude lvlh --out budget.nc --plot budget.png")
    config_flags(p)
    p.add_argument("--epoch", metavar="ISO", help="UTC epoch of the orbit elements, e.g. 2026-06-21T00:00:00 (default orbit.epoch)")
    p.add_argument("--duration", default="1orbit", metavar="SECONDS|Norbits", help="how long, s or orbits, e.g. 3orbits (default 1orbit)")
    p.add_argument("--step", type=float, default=10.0, metavar="SECONDS", help="time step, s (default 10)")
    p.add_argument("--attitude", default="lvlh", metavar="LAW",
                   help="lvlh, inertial, sun-pointing or FILE.csv of t,qw,qx,qy,qz (s since the epoch; ECI to body) (default lvlh)")
    p.add_argument("--offset-euler", metavar="SEQ:A,B,C", help="lvlh: offset rotation LVLH to body; inertial: the attitude (degrees)")
    p.add_argument("--quat", metavar="W,X,Y,Z", help="lvlh: offset quaternion LVLH to body; inertial: ECI to body (scalar first)")
    p.add_argument("--sun-axis", metavar="X,Y,Z", help="sun-pointing: body axis on the Sun (default 0,0,1)")
    p.add_argument("--align-axis", metavar="X,Y,Z", help="sun-pointing: body axis kept closest to --align-to (default 1,0,0)")
    p.add_argument("--align-to", metavar="REF", help="sun-pointing: north, nadir, zenith, velocity, orbit-normal or X,Y,Z in ECI (default north)")
    p.add_argument("--out", type=Path, action="append", metavar="FILE.nc|FILE.csv", help="write every step (repeatable)")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="plot torques and momentum")
    p.add_argument("--rrd", type=Path, metavar="FILE.rrd", help="also write a Rerun recording: elements coloured by load over the orbit")
    p.add_argument("--color", default="pressure", metavar="QUANTITY", help="what colours the elements in --rrd (as for disturb view)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = command("view", "a Rerun recording of the loads over a sweep: elements coloured by load, arrows, series",
                "disturb view configs/cubesat-3u.toml --aoa 0:90:5 --aos 20 --color pressure")
    config_flags(p)
    group = p.add_argument_group("attitudes (reference frame: +x along the velocity, +z nadir)")
    group.add_argument("--aoa", metavar="DEG|START:STOP:STEP", help="angle(s) of attack, degrees (default 0)")
    group.add_argument("--aos", metavar="DEG|START:STOP:STEP", help="angle(s) of sideslip, degrees (default 0)")
    group.add_argument("--quat", metavar="W,X,Y,Z", help="one attitude quaternion, scalar first, reference to body")
    group.add_argument("--euler", metavar="SEQ:R1,R2,R3", help="Euler angles or START:STOP:STEP ranges, degrees, e.g. ZYX:0:90:10,0,0")
    p.add_argument("--sun", metavar="X,Y,Z", help="direction to the Sun, body frame (default: environment.sun, else the flow direction)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--rrd", type=Path, metavar="FILE.rrd", help="recording to write (default: the config's name with .rrd, beside it)")
    out.add_argument("--spawn", action="store_true", help="start the Rerun viewer and stream to it instead of writing a file")
    p.add_argument("--color", default="pressure", metavar="QUANTITY",
                   help="element colours: pressure (default), force, torque, lit, lit:sun, material or model:NAME (e.g. model:srp)")
    p.add_argument("--plot", type=Path, metavar="FILE.png",
                   help="also plot the coefficients against the angle (one varying axis) or heat maps (two)")
    p.add_argument("--force", action="store_true", help="overwrite the default recording CONFIG.rrd if it exists")
    p.add_argument("--quiet", action="store_true", help="no progress bars")

    p = command("atmosphere", "atmosphere state and flow numbers at an altitude or over a range",
                "disturb atmosphere --altitude-km 0:700:10 --model seed")
    p.add_argument("--altitude-km", metavar="H|START:STOP:STEP", help="geometric altitude, km, or a range (a table)")
    p.add_argument("--model", choices=ATMOSPHERE_MODELS, default="seed", help="atmosphere model (default seed)")
    p.add_argument("--json", action="store_true", help="print one JSON object (lists for a range)")
    p.add_argument("--plot", type=Path, metavar="FILE.png",
                   help="plot density, pressure and temperature over the range (default 0-200 km, the seed's Example 9.1)")
    p.add_argument("--table", action="store_true", help="with --plot: print the rows too")
    p.add_argument("--speed", type=float, metavar="M/S", help="vehicle speed: adds Mach, Knudsen, Reynolds, s, regime")
    p.add_argument("--length", type=float, metavar="M", help="characteristic length l_c for Knudsen and Reynolds, m")
    msis = p.add_argument_group("NRLMSIS (--model nrlmsis; F10.7, F10.7a and Ap are required, nothing is downloaded)")
    msis.add_argument("--f107", type=float, help="daily F10.7 of the previous day, sfu")
    msis.add_argument("--f107a", type=float, help="81-day mean F10.7, sfu")
    msis.add_argument("--ap", type=float, help="daily Ap index")
    msis.add_argument("--date", help=f"UTC date, ISO 8601 (default {DEFAULT_DATE})")
    msis.add_argument("--lat", type=float, help="geodetic latitude, degrees (default 0)")
    msis.add_argument("--lon", type=float, help="longitude, degrees (default 0)")

    p = command("sweep", "a lookup table over an attitude sweep (NetCDF, CSV or Basilisk SRP XML)",
                "disturb sweep configs/cubesat-3u.toml --aoa -180:180:5 --aos -90:90:5 --out table.nc")
    config_flags(p)
    group = p.add_argument_group("sweep (one of; angles in degrees; the Sun follows the source direction unless --sun)")
    group.add_argument("--aoa", metavar="START:STOP:STEP", help="angles of attack (STOP included when on the grid)")
    group.add_argument("--aos", metavar="START:STOP:STEP", help="angles of sideslip")
    group.add_argument("--sphere", type=float, metavar="STEP", help="every direction: aoa -180..180-STEP x aos -90..90")
    group.add_argument("--fibonacci", type=int, metavar="N", help="N near-uniform directions")
    group.add_argument("--euler", metavar="SEQ:R1,R2,R3", help="Euler-angle grid, e.g. ZYX:-180:180:30,0,-90:90:30")
    group.add_argument("--quat-csv", type=Path, metavar="FILE", help="CSV of unit quaternions w,x,y,z (reference to body)")
    p.add_argument("--sun", metavar="X,Y,Z", help="fix the Sun direction, body frame")
    p.add_argument("--axis", action="append", metavar="KEY=V1,V2,...", help="a configuration axis, e.g. environment.altitude_km=300,400,500 "
                   "or groups.array.hinge.angle=0:90:15")
    p.add_argument("--out", required=True, type=Path, metavar="FILE", help="output: .nc (CF NetCDF), .csv (one row per attitude, metadata in FILE.csv.json) or .xml (Basilisk SRP lookup)")
    p.add_argument("--dask", metavar="ADDRESS|local", help="run on a Dask scheduler at ADDRESS, or on a new local cluster")
    p.add_argument("--chunk", type=int, metavar="N", help="attitudes per task (default: by mesh size)")
    p.add_argument("--no-resume", action="store_true", help="do not keep or reuse finished chunks in FILE.partial/")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = command("lookup", "interpolate a lookup table at an attitude",
                "disturb lookup table.nc --aoa 12.5 --aos 3 --json")
    p.add_argument("table", type=Path, help="table written by disturb sweep (.nc or .csv)")
    p.add_argument("--aoa", type=float, help="angle of attack, degrees")
    p.add_argument("--aos", type=float, help="angle of sideslip, degrees")
    p.add_argument("--at", action="append", metavar="NAME=VALUE", help="another axis of the table, e.g. euler1=30")
    p.add_argument("--method", choices=("linear", "cubic"), default="linear", help="interpolation (default linear)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return parser if built else build_parser()


def attach_negative_values(argv: list[str]) -> list[str]:
    """`--aoa -180:180:5` -> `--aoa=-180:180:5`: argparse takes such values for flags."""
    out: list[str] = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and re.match(r"-\.?\d", token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


class _Unbuilt:
    """Stands for the parser of a command `build_parser` leaves out: its flags go nowhere."""

    def add_argument(self, *args, **kwargs) -> None:
        pass

    def add_argument_group(self, *args, **kwargs) -> "_Unbuilt":
        return self

    add_mutually_exclusive_group = add_argument_group


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line naming the command, like every other user mistake."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


# Flags a newcomer guesses for a command's output, each command naming its own: `view` writes its recording with --rrd.
_OUTPUT_GUESSES = ("--out", "--output", "-o", "--rrd", "--file")
_OUTPUT_FLAGS = ("--out", "--rrd", "-o")


def _did_you_mean(parser: argparse.ArgumentParser, unknown: list[str]) -> str:
    """For the first unknown flag, the command's nearest one as "; did you mean X?" (its output flag for a guessed
    output flag, else the nearest spelling), or ""."""
    import difflib

    flags = [flag for action in parser._actions for flag in action.option_strings]
    for token in unknown:
        if not token.startswith("-") or token[1:2].isdigit():
            continue
        name = token.split("=", 1)[0]
        near = [flag for flag in _OUTPUT_FLAGS if flag in flags][:1] if name in _OUTPUT_GUESSES else []
        near = near or difflib.get_close_matches(name, flags, n=1, cutoff=0.7)
        if near:
            return f"; did you mean {near[0]}?"
    return ""


def _interrupt(signum, frame) -> None:
    """The first Ctrl-C stops the command; the rest are ignored while it unwinds, and so is what other threads log
    meanwhile (Dask's event loop, cancelling the futures the interrupted wait held, logs its own tracebacks)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.disable(logging.CRITICAL)
    _INTERRUPTED.set()
    raise KeyboardInterrupt


# Set by `_interrupt`: its KeyboardInterrupt can land where Python swallows exceptions (distributed's gc callback printed
# "Exception ignored in ... KeyboardInterrupt" and the sweep ran on to exit 0), so `main` checks this too.
_INTERRUPTED = threading.Event()


def _unraisable(info) -> None:
    """`sys.unraisablehook` while a command runs: after a Ctrl-C nothing is reported (`main` ends the command as
    interrupted): its KeyboardInterrupt swallowed in a callback, nor what that leaves behind (distributed's gc
    callback, cut off between its two halves, then fails its own assertion: "Exception ignored in ... GCDiagnosis",
    1 run in 10 of `test_repeated_ctrl_c_prints_only_interrupted`); before it, everything is, as Python does."""
    if not _INTERRUPTED.is_set():
        sys.__unraisablehook__(info)


def main(argv: list[str] | None = None) -> int:
    """Run `disturb ARGV` (default: the process's arguments); return the exit status.

    The subcommand's handler module is imported only now, so `--help` and argparse's errors
    never import numpy or a model.
    """
    tokens = attach_negative_values(sys.argv[1:] if argv is None else argv)
    parser = build_parser(tokens[0] if tokens and not tokens[0].startswith("-") else None)
    try:
        args, unknown = parser.parse_known_args(tokens)
        if unknown:  # named by the command's parser, whose --help lists what it takes (the top one's does not)
            command = parser.commands[args.command]
            command.error(f"unrecognized arguments: {' '.join(unknown)}{_did_you_mean(command, unknown)}")
    except SystemExit as exc:  # --help, --version and argparse's errors
        return int(exc.code or 0)
    if threading.current_thread() is threading.main_thread():
        _INTERRUPTED.clear()
        previous = signal.signal(signal.SIGINT, _interrupt)
        previous_hook, sys.unraisablehook = sys.unraisablehook, _unraisable
    try:
        try:
            status = importlib.import_module(f"{__package__}.commands.{args.command}").command(args)
        except Exception:
            # Library code can turn Ctrl-C's KeyboardInterrupt into an error of its own: zipfile's close, cut off
            # inside `np.savez`, raised "Can't close the ZIP file" and the user saw its traceback.
            if _INTERRUPTED.is_set():
                raise KeyboardInterrupt from None
            raise
        if _INTERRUPTED.is_set():  # its KeyboardInterrupt was swallowed on the way: still a Ctrl-C
            raise KeyboardInterrupt
        return status
    except DisturbError as exc:
        print(f"disturb: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):  # output piped into `head`: not an error of ours
            sys.stderr.close()
            return 0
        if exc.filename is None:
            raise
        print(f"disturb: error: {exc.filename}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("disturb: interrupted", file=sys.stderr)
        sys.stderr.flush()
        if argv is None:
            # A command-line run ends here: worker threads and Dask processes would print
            # their own shutdown tracebacks while the interpreter waits for them.
            _end_children()
            os._exit(130)
        logging.disable(logging.NOTSET)  # called from Python, which goes on
        return 130
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, previous)
            sys.unraisablehook = previous_hook


def _end_children() -> None:
    try:
        import psutil
    except ImportError:
        return
    for child in psutil.Process().children(recursive=True):
        try:
            child.kill()
        except psutil.Error:
            pass


if __name__ == "__main__":
    sys.exit(main())
