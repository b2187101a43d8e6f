"""`disturb atmosphere`: the command prints what the atmosphere API computes, and rejects bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from disturb import atmosphere as atm
from disturb.cli import main
from disturb.commands.atmosphere import ATMOSPHERE_COLUMNS, FLOW_COLUMNS
from disturb.flow import flow_parameters

MSIS = ["--model", "nrlmsis", "--f107", "150", "--f107a", "140", "--ap", "7", "--date", "2024-03-20T12:00:00",
        "--lat", "30", "--lon", "-60"]


def atmosphere_cli(capsys, *args):
    code = main(["atmosphere", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_same(data: dict, state, flow=None, i=None):
    """JSON fields equal the API's, to 1e-12 relative (JSON keeps every digit of a float)."""
    pick = (lambda v: v) if i is None else (lambda v: v[i])
    for key, _, _ in ATMOSPHERE_COLUMNS:
        assert pick(data[key]) == pytest.approx(float(pick(np.asarray(getattr(state, key)))), rel=1e-12), key
    for key, _, _ in FLOW_COLUMNS if flow is not None else []:
        assert pick(data[key]) == pytest.approx(float(pick(np.asarray(getattr(flow, key)))), rel=1e-12), key


@pytest.mark.parametrize(
    ("args", "model", "kwargs"),
    [
        (["--altitude-km", "400"], "seed", {}),
        (["--altitude-km", "30", "--model", "exponential"], "exponential", {}),
        (["--altitude-km", "400", *MSIS], "nrlmsis",
         {"f107": 150.0, "f107a": 140.0, "ap": 7.0, "date": "2024-03-20T12:00:00", "latitude_deg": 30.0, "longitude_deg": -60.0}),
    ],
)
def test_json_equals_the_api(capsys, args, model, kwargs):
    code, out, err = atmosphere_cli(capsys, *args, "--json", "--speed", "7600", "--length", "1.5")
    assert code == 0, err
    data = json.loads(out)
    h = float(args[1]) * 1000.0
    state = atm.atmosphere(h, model=model, **kwargs)
    flow = flow_parameters(state, 7600.0, 1.5)
    assert data["model"] == model and data["altitude_km"] == float(args[1])
    assert_same(data, state, flow)
    assert data["regime"] == flow.regime == ("continuum" if model == "exponential" else "free-molecular")


def test_range_table_rows_and_values(capsys):
    code, out, err = atmosphere_cli(capsys, "--altitude-km", "0:700:10")
    assert code == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1 + 71  # heading + 0, 10, ..., 700 km
    assert all(len(line.split()) == 1 + len(ATMOSPHERE_COLUMNS) for line in lines[1:])
    # The 10 km row is the API's, to the 5 digits printed.
    row = lines[1 + 1].split()
    assert float(row[0]) == 10.0
    state = atm.standard_atmosphere(10e3)
    for value, (key, _, _) in zip(row[1:], ATMOSPHERE_COLUMNS):
        assert float(value) == pytest.approx(float(getattr(state, key)), rel=1e-4), key


def test_range_json_is_columns(capsys):
    code, out, err = atmosphere_cli(capsys, "--altitude-km", "100:300:50", "--json", "--speed", "7700", "--length", "2")
    assert code == 0, err
    data = json.loads(out)
    h = np.array([100.0, 150.0, 200.0, 250.0, 300.0])
    np.testing.assert_array_equal(data["altitude_km"], h)
    state = atm.standard_atmosphere(h * 1000.0)
    flow = flow_parameters(state, 7700.0, 2.0)
    for i in range(len(h)):
        assert_same(data, state, flow, i)
    assert data["regime"] == list(flow.regime)


def test_range_table_with_flow_numbers_has_every_column(capsys):
    code, out, err = atmosphere_cli(capsys, "--altitude-km", "80:120:20", "--speed", "7800", "--length", "1")
    assert code == 0, err
    rows = [line.split() for line in out.strip().splitlines()[1:]]
    assert len(rows) == 3 and all(len(r) == 2 + len(ATMOSPHERE_COLUMNS) + len(FLOW_COLUMNS) for r in rows)
    flow = flow_parameters(atm.standard_atmosphere(np.array([80e3, 100e3, 120e3])), 7800.0, 1.0)
    assert [r[-1] for r in rows] == list(flow.regime)
    np.testing.assert_allclose([float(r[-5]) for r in rows], flow.knudsen, rtol=1e-4)


def test_flow_numbers_show_in_the_single_altitude_table(capsys):
    code, out, err = atmosphere_cli(capsys, "--altitude-km", "90", "--speed", "7800", "--length", "1")
    assert code == 0, err
    regime = flow_parameters(atm.standard_atmosphere(90e3), 7800.0, 1.0).regime
    assert regime == "transition" and f"regime    {regime}" in out


def test_plot_writes_a_png(capsys, tmp_path):
    path = tmp_path / "profile.png"
    code, out, err = atmosphere_cli(capsys, "--plot", str(path))
    assert code == 0, err
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    assert [p.name for p in tmp_path.iterdir()] == ["profile.png"]  # no temporary left behind


def test_plot_over_a_range_prints_the_rows_only_when_asked(capsys, tmp_path):
    path = tmp_path / "profile.png"
    code, out, err = atmosphere_cli(capsys, "--altitude-km", "0:200:1", "--plot", str(path))
    assert code == 0 and out == "" and f"wrote {path}" in err
    code, out, err = atmosphere_cli(capsys, "--altitude-km", "0:200:1", "--plot", str(path), "--table")
    assert code == 0 and len(out.splitlines()) == 1 + 201


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--altitude-km", "10:0:5"], ["--altitude-km", "'10:0:5'", "below START"]),
        (["--altitude-km", "0:10:0"], ["STEP must be positive"]),
        (["--altitude-km", "ten"], ["--altitude-km", "'ten'"]),
        (["--altitude-km", "-1"], ["--altitude-km", "[0, 2000] km"]),
        (["--altitude-km", "400", "--model", "nrlmsis"], ["--f107", "--f107a", "--ap"]),
        (["--altitude-km", "400", "--model", "nrlmsis", "--f107", "150", "--f107a", "150"], ["missing --ap"]),
        (["--altitude-km", "400", "--f107", "150"], ["--f107", "nrlmsis"]),
        (["--altitude-km", "400", "--speed", "0", "--length", "1"], ["speed", "> 0"]),
        (["--altitude-km", "400", "--speed", "7600"], ["--speed and --length"]),
        (["--plot", "profile.pdf"], ["--plot", ".png"]),
        ([], ["--altitude-km"]),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, args, words):
    code, out, err = atmosphere_cli(capsys, *args)
    assert code == 2 and out == ""
    assert err.startswith("disturb: error:") and err.count("\n") == 1, err
    for w in words:
        assert w in err, (w, err)
