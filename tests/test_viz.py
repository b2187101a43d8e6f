"""Seeing the loads: element colours, Rerun recordings read back, PNG plots."""

from __future__ import annotations

import re

import matplotlib
import matplotlib.image
import numpy as np
import pytest
import rerun as rr
import xarray as xr

from disturb import attitude, element_colors, plots, viz
from disturb.analysis import Cases, evaluate
from disturb.cli import main
from disturb.config import load_config
from disturb.environment import from_config
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS, MESHES

ELEVATION = 30.0  # deg: the L-shape's wall (0.5 m) shades the floor over 0.5 / tan(30 deg) = 0.866 m


@pytest.fixture(scope="module")
def cubesat():
    config = load_config(CONFIGS / "cubesat-3u.toml", ["models.srp=false"])
    return build_spacecraft(config), from_config(config)


def sweep(sc, env, aoa, aos=20.0):
    dcm = attitude.from_angles(np.asarray(aoa, float), aos)
    flow = attitude.flow_direction(dcm)
    return evaluate(sc, env, Cases(flow, flow, attitude.nadir_direction(dcm)), ["aero"], keep_elements=True)


@pytest.fixture(scope="module")
def l_shape(tmp_path_factory):
    """The L-shape in a flow from -x at 30 deg elevation: the wall shades the floor."""
    path = tmp_path_factory.mktemp("l") / "l.toml"
    path.write_text(f'[spacecraft]\nmesh = "{(MESHES / "l-shape.obj").as_posix()}"\nmass = 20.0\n'
                    "[environment]\naltitude_km = 300.0\n[models]\naero = true\nsrp = false\n")
    config = load_config(path)
    sc, env = build_spacecraft(config), from_config(config)
    a = np.radians(ELEVATION)
    d = np.array([[-np.cos(a), 0.0, np.sin(a)]])
    return sc, evaluate(sc, env, Cases(d, d, np.array([[0.0, 0.0, 1.0]])), ["aero"], keep_elements=True)


def _cmap(t):
    return np.round(np.asarray(matplotlib.colormaps[element_colors.CMAP](np.asarray(t, float))) * 255).astype(np.uint8)


def test_colour_map_ends_clipping_and_shadow():
    values = np.array([0.0, 0.5, 1.0, 2.0, 0.7])
    dark = np.array([False, False, False, False, True])
    rgba = element_colors.map_colors(values, dark, 0.0, 1.0)
    assert np.array_equal(rgba[0], _cmap(0.0)) and np.array_equal(rgba[2], _cmap(1.0))
    assert np.array_equal(rgba[3], _cmap(1.0))  # above the range: clipped to the top
    assert np.array_equal(rgba[1], _cmap(0.5))
    assert np.array_equal(rgba[4], element_colors.SHADOW)
    # The shadow colour is no colour of the map: at least 40 units from each of its 256 entries.
    table = _cmap(np.linspace(0, 1, 256)).astype(int)
    assert np.abs(table[:, :3] - element_colors.SHADOW[:3].astype(int)).max(axis=1).min() >= 40


def test_colour_follows_pressure_and_shadow(l_shape):
    sc, result = l_shape
    s = sc.surface
    col = element_colors.coloring(sc, result, "pressure")
    force = result.elements["aero"].force[0]
    assert np.allclose(col.values[0], np.linalg.norm(force, axis=1) / s.areas, rtol=1e-12)
    rgba = col.colors()[0]
    top = int(np.argmax(col.values[0]))
    assert np.array_equal(rgba[top], _cmap(1.0))
    assert col.vmax == col.values[0, top]

    # Floor top elements (normal +z at z = 0): entirely within the closed-form shadow -> shadow colour;
    # entirely beyond it -> lit, coloured by the map at their own pressure.
    edge = 0.5 / np.tan(np.radians(ELEVATION))
    top_face = (s.normals[:, 2] > 0.999) & (np.abs(s.centroids[:, 2]) < 1e-9) & (s.group == s.group_names.index("floor"))
    x = s.triangles[:, :, 0]
    shaded = top_face & (x.max(axis=1) < edge - 1e-3)
    lit = top_face & (x.min(axis=1) > edge + 1e-3)
    assert shaded.sum() > 100 and lit.sum() > 10
    assert np.all(result.lit_fraction["flow"][0, shaded] == 0.0)
    assert np.all(rgba[shaded] == element_colors.SHADOW)
    assert not np.any(np.all(rgba[lit] == element_colors.SHADOW, axis=1))
    assert np.array_equal(rgba[lit], _cmap(col.values[0, lit] / col.vmax))

    frac = element_colors.coloring(sc, result, "lit")
    assert np.all(frac.colors()[0][shaded] == element_colors.SHADOW)
    assert np.allclose(frac.values[0, lit], 1.0)


def test_torque_colour_is_moment_about_the_centre_of_mass(l_shape):
    sc, result = l_shape
    e = result.elements["aero"]
    col = element_colors.coloring(sc, result, "torque")
    expected = np.linalg.norm(np.cross(sc.surface.centroids - sc.center_of_mass, e.force[0]), axis=1)
    # The force acts at the lit centroid, not the element centroid: equal for fully lit elements only.
    full = result.lit_fraction["flow"][0] == 1.0
    assert np.allclose(col.values[0, full], expected[full], rtol=1e-9, atol=1e-15)
    # Summed, they are the total torque's parts: |sum| <= sum of magnitudes.
    assert np.linalg.norm(result.total.torque[0]) <= col.values[0].sum() * (1 + 1e-12)


def test_material_colours(cubesat):
    sc, env = cubesat
    result = sweep(sc, env, [30.0])
    col = element_colors.coloring(sc, result, "material")
    assert col.categories == ["aluminium", "cfrp", "solar_cell"]
    names = np.array(col.categories)[col.values[0]]
    s = sc.surface
    panel = s.group != s.group_names.index("bus")
    assert np.all(names[~panel] == "aluminium")
    assert np.all(names[panel & ~sc.back] == "solar_cell") and np.all(names[panel & sc.back] == "cfrp")
    rgba = col.colors()[0]
    assert len({tuple(c) for c in rgba}) == 3


def test_bad_colour_names(l_shape):
    sc, result = l_shape
    with pytest.raises(viz.DisturbError, match="model:aero"):
        element_colors.coloring(sc, result, "model:srp")
    with pytest.raises(viz.DisturbError, match="lit:flow"):
        element_colors.coloring(sc, result, "lit:sun")
    with pytest.raises(viz.DisturbError, match="expected pressure"):
        element_colors.coloring(sc, result, "heat")


def _chunks(path):
    """{(entity path, static): [record batches]} of a recording read back with the Rerun SDK."""
    out = {}
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        out.setdefault((chunk.entity_path, chunk.is_static), []).append(chunk.to_record_batch())
    return out


def _column(batches, name):
    return [row for b in batches for row in b.column(name).to_pylist()]


def _rgba(packed):
    """Rerun's packed 0xRRGGBBAA colours -> (k, 4) uint8."""
    p = np.asarray(packed, np.uint32)
    return np.stack([(p >> 24) & 255, (p >> 16) & 255, (p >> 8) & 255, p & 255], axis=-1).astype(np.uint8)


def test_recording_holds_a_colour_bar_image_with_its_scale(cubesat, tmp_path):
    """A static image at COLOR_BAR: the colour map's own colours run across it, from its bottom to its top colour."""
    sc, env = cubesat
    result = sweep(sc, env, np.array([0.0, 40.0]))
    path = viz.record(sc, result, tmp_path / "bar.rrd")
    chunks = _chunks(path)
    image = chunks[("/" + viz.COLOR_BAR, True)]
    fmt = _column(image, "Image:format")[0][0]
    pixels = np.frombuffer(bytes(_column(image, "Image:buffer")[0][0]), np.uint8).reshape(fmt["height"], fmt["width"], 3)
    expected = element_colors.color_bar_image(element_colors.coloring(sc, result))
    assert np.array_equal(pixels, expected)
    lut = np.round(np.asarray(matplotlib.colormaps[element_colors.CMAP](np.linspace(0, 1, 256)))[:, :3] * 255)
    # The bar: a row of pixels whose colours are the map's (within antialiasing), both ends present.
    row = pixels[pixels.shape[0] // 3].astype(float)
    distance = np.abs(row[:, None, :] - lut[None]).sum(axis=-1)
    on_map = distance.min(axis=1) <= 6
    assert on_map.sum() > 0.5 * pixels.shape[1]
    hits = distance[on_map].argmin(axis=1)
    assert hits.min() <= 8 and hits.max() >= 247


def test_sweep_plots_say_what_was_held_fixed_and_name_euler_axes(cubesat, tmp_path, monkeypatch):
    labels, fixed = plots.sweep_axis_names(attitude.parse_euler_grid("ZYX:0:90:30,20,-10:10:10"))
    assert labels == {"euler1": "yaw (Z) [deg]", "euler2": "pitch (Y) [deg]", "euler3": "roll (X) [deg]"} and fixed == "pitch (Y) = 20 deg"
    labels, fixed = plots.sweep_axis_names(attitude.parse_euler_grid("XYZ:0,0:90:30,0"))
    assert labels["euler2"] == "euler2 about Y [deg]" and fixed == "euler1 about X = 0 deg, euler3 about Z = 0 deg"
    sc, env = cubesat
    grid = attitude.angle_grid(attitude.parse_range("0:60:20", "--aoa"), np.array([20.0]))
    seen = {}
    monkeypatch.setattr(plots, "plot_coefficients", lambda x, curves, path, **kw: seen.update(kw))
    plots.plot_sweep(sweep(sc, env, grid.coords["aoa"][1]), grid, tmp_path / "c.png")
    assert seen["title"] == "held fixed: aos = 20 deg" and seen["xlabel"] == "aoa [deg]"


def test_tpmc_coefficient_curves_carry_their_standard_errors(cubesat, tmp_path, monkeypatch):
    """A TPMC sweep's coefficient plot gets each coefficient's standard error (CR, SRP's, none), drawn as +-1 SE bars
    on its curve."""
    from disturb.raytrace import TraceSettings

    sc, env = cubesat
    aoa = np.array([0.0, 30.0, 60.0])
    grid = attitude.angle_grid(aoa, np.array([20.0]))
    dcm = attitude.from_angles(aoa, 20.0)
    flow = attitude.flow_direction(dcm)
    result = evaluate(sc, env, Cases(flow, flow, attitude.nadir_direction(dcm)), ["aero", "srp"],
                      tracing=TraceSettings(aero_method="tpmc", molecules=2000))
    seen = {}
    monkeypatch.setattr(plots, "plot_coefficients", lambda x, curves, path, **kw: seen.update(kw, curves=curves))
    plots.plot_sweep(result, grid, tmp_path / "c.png")
    assert set(seen["errors"]) == {"CD", "CL", "Cmx", "Cmy", "Cmz"} and "CR" in seen["curves"]
    np.testing.assert_array_equal(seen["errors"]["CD"], result.standard_error["CD"])
    fig = plots.coefficient_figure(aoa, seen["curves"], errors=seen["errors"])
    forces, moments = fig.axes[0].containers, fig.axes[1].containers
    assert len(forces) == 2 and len(moments) == 3  # CD, CL; Cmx, Cmy, Cmz: not CR
    assert [line.get_label() for line in fig.axes[0].lines if not line.get_label().startswith("_")] == ["CD ± SE", "CL ± SE", "CR"]
    heights = [np.ptp(segment[:, 1]) for segment in forces[0].lines[2][0].get_segments()]  # CD's bars
    np.testing.assert_allclose(heights, 2 * result.standard_error["CD"], rtol=1e-12)



def test_coefficient_legends_lie_above_every_curve():
    """On a sweep of three attitudes each panel's legend lies wholly above its curves (the vertices, and so the
    straight lines between them): matplotlib's "best" placement had put it across the lines between the points."""
    aoa = np.array([0.0, 45.0, 90.0])
    curves = {"CD": np.array([2.22, 2.14, 2.22]), "CL": np.array([0.02, 0.01, 0.01]), "CR": np.array([1.22, 1.16, 1.21]),
              "Cmx": np.array([0.0, 0.014, 0.004]), "Cmy": np.array([-0.03, -0.015, -0.033]),
              "Cmz": np.array([-0.035, -0.015, 0.0])}
    fig = plots.coefficient_figure(aoa, curves, errors={"CD": np.full(3, 0.01), "Cmx": np.full(3, 0.001)})
    fig.canvas.draw()
    for ax in fig.axes:
        bottom = ax.get_legend().get_window_extent().y0
        for line in ax.lines:
            assert ax.transData.transform(line.get_xydata())[:, 1].max() < bottom, line.get_label()
        for bars in ax.collections:  # the standard-error bars
            for segment in bars.get_segments():
                assert ax.transData.transform(segment)[:, 1].max() < bottom

def test_flow_and_sun_arrows_are_apart_when_they_coincide():
    com, length = np.zeros(3), 1.0
    d = np.array([1.0, 0.0, 0.0])
    (_, o_flow, v_flow), (_, o_sun, v_sun) = viz.source_arrows(d, d, com, length)
    assert np.allclose(v_flow, v_sun)  # same direction, drawn side by side
    assert np.linalg.norm(o_sun - o_flow) == pytest.approx(viz.SOURCE_OFFSET * length)
    (_, o_flow, _), (_, o_sun, _) = viz.source_arrows(d, np.array([0.0, 1.0, 0.0]), com, length)
    assert np.allclose(o_flow, 1.6 * d) and np.allclose(o_sun, [0.0, 1.6, 0.0])  # distinct: not moved


def test_recording_holds_mesh_colours_arrows_and_series(cubesat, tmp_path):
    sc, env = cubesat
    aoa = np.array([0.0, 20.0, 40.0, 60.0])
    result = sweep(sc, env, aoa)
    path = viz.record(sc, result, tmp_path / "sweep.rrd", steps={"aoa": aoa, "aos": 20.0})
    assert path.is_file() and not list(tmp_path.glob(".*.tmp"))
    chunks = _chunks(path)
    n, m = len(sc), len(aoa)

    static_mesh = chunks[("/" + viz.MESH, True)]
    positions = np.array(_column(static_mesh, "Mesh3D:vertex_positions")[0])
    assert positions.shape == (3 * n, 3)
    assert np.allclose(positions.reshape(n, 3, 3), sc.surface.triangles, atol=1e-6)
    assert "Mesh3D:vertex_colors" not in static_mesh[0].schema.names  # static would hide the per-step colours

    steps = chunks[("/" + viz.MESH, False)]
    assert sorted(_column(steps, "step")) == list(range(m))
    assert all(set(b.schema.names) <= {"rerun.controls.RowId", "step", "Mesh3D:vertex_colors"} for b in steps)
    colours = dict(zip(_column(steps, "step"), _column(steps, "Mesh3D:vertex_colors")))
    expected = element_colors.coloring(sc, result, "pressure").colors()
    for i in range(m):
        assert np.array_equal(_rgba(colours[i]), np.repeat(expected[i], 3, axis=0))

    for key in ("force", "torque", "flow", "sun", "nadir"):
        assert len(_column(chunks[("/" + viz.ARROWS[key], False)], "step")) == m
    force = chunks[("/" + viz.ARROWS["force"], False)]
    order = np.argsort(_column(force, "step"))
    vectors = np.array(_column(force, "Arrows3D:vectors"))[order, 0]
    labels = np.array(_column(force, "Arrows3D:labels"))[order, 0]
    total = result.total.force
    # Arrows point along the force, scaled so the largest is half the mesh diagonal.
    assert np.allclose(vectors, total / np.linalg.norm(total, axis=1).max() * 0.5 * sc.surface.scale, rtol=1e-5, atol=1e-7)
    for label, f in zip(labels, total):
        assert float(re.search(r"([-+0-9.e]+) N", label).group(1)) == pytest.approx(np.linalg.norm(f), rel=1e-3)

    series = chunks[("/series/force/total", False)]
    order = np.argsort(_column(series, "step"))
    values = np.array(_column(series, "Scalars:scalars"))[order]
    assert np.allclose(values[:, :3], total) and np.allclose(values[:, 3], np.linalg.norm(total, axis=1))
    for key in ("/series/force/aero", "/series/torque/aero", "/series/torque/total", "/series/coefficients/CD",
                "/" + viz.PANEL_TABLE, "/" + viz.REFERENCE, "/" + viz.SCALE_MAX):
        assert len(_column(chunks[(key, False)], "step")) == m, key
    angles = chunks[("/series/attitude/aoa", False)]
    assert sorted(np.array(_column(angles, "Scalars:scalars"))[:, 0]) == aoa.tolist()
    # One bar chart per panel, named by the panel's group, each at its own abscissa.
    for g, panel in enumerate(result.total.groups):
        bars = chunks[(f"/{viz.PANEL_BARS}/{panel}", False)]
        first = int(np.argmin(_column(bars, "step")))
        assert np.allclose(_column(bars, "BarChart:values")[first][0]["buffer"], np.linalg.norm(result.total.panel_force[0, g]))
        assert _column(bars, "BarChart:abscissa")[first][0]["buffer"] == [float(g)]
    scale = _column(chunks[("/" + viz.SCALE, True)], "TextDocument:text")[0][0]
    assert f"top = {element_colors.coloring(sc, result).vmax:.4g}" in scale


def test_recording_grows_by_the_colour_payload_only(cubesat, tmp_path):
    """The mesh is logged once: each extra step adds its colours (LZ4-compressed in the file,
    so at most their raw bytes) plus under 2 kB of arrows, scalars and text. The file's chunks do not depend on how
    fast the machine logs: the same recording again is within 1 % of the size (Rerun's default batcher also cut a
    chunk every 0.2 s, and under load a 20-step file came out smaller than a 10-step one)."""
    sc, env = cubesat
    sizes = {}
    for m in (10, 20):
        aoa = np.linspace(0.0, 90.0, m)
        sizes[m] = viz.record(sc, sweep(sc, env, aoa), tmp_path / f"s{m}.rrd", steps={"aoa": aoa}).stat().st_size
    aoa = np.linspace(0.0, 90.0, 10)
    again = viz.record(sc, sweep(sc, env, aoa), tmp_path / "again.rrd", steps={"aoa": aoa}).stat().st_size
    assert abs(again - sizes[10]) <= 0.01 * sizes[10]
    per_step = (sizes[20] - sizes[10]) / 10
    colour_bytes = 3 * len(sc) * 4  # one RGBA per vertex
    mesh_bytes = 3 * len(sc) * 3 * 4 * 2  # float32 positions and normals
    assert 0 < per_step <= colour_bytes + 2048
    assert per_step < 0.05 * mesh_bytes
    assert sizes[10] > 0.5 * mesh_bytes / 2  # the mesh itself is in the file (compressed)


def _png(path, size):
    image = matplotlib.image.imread(path)
    assert image.shape[:2] == (size[1], size[0])
    # Non-empty: many distinct colours, not a blank canvas.
    assert len(np.unique(image.reshape(-1, image.shape[-1]), axis=0)) > 20
    return image


def test_plots_are_images_of_the_requested_size(cubesat, l_shape, tmp_path):
    sc, env = cubesat
    aoa = np.linspace(0.0, 90.0, 7)
    result = sweep(sc, env, aoa)
    _png(plots.plot_coefficients(aoa, result.coefficients, tmp_path / "c.png", xlabel="aoa (deg)", size=(640, 480)), (640, 480))

    aos = np.array([-10.0, 0.0, 10.0])
    table = xr.DataArray(np.add.outer(aoa, aos), dims=("aoa", "aos"), coords={"aoa": aoa, "aos": aos}, name="CD")
    _png(plots.plot_heatmap(table, tmp_path / "h.png", size=(500, 300)), (500, 300))
    with pytest.raises(viz.DisturbError, match="exactly two"):
        plots.plot_heatmap(table.isel(aos=0), tmp_path / "bad.png")

    sc_l, result_l = l_shape
    image = _png(plots.render_loads_png(sc_l, result_l, tmp_path / "l.png", size=(400, 300)), (400, 300))
    # The shadowed floor shows: the shadow colour covers a visible part of the picture.
    grey = np.all(np.abs(image[..., :3] - element_colors.SHADOW[:3] / 255.0) < 2 / 255.0, axis=-1)
    assert grey.mean() > 0.01


def test_view_command_writes_recording_beside_config(tmp_path, capsys):
    text = (CONFIGS / "cubesat-3u.toml").read_text().replace('"../meshes/', f'"{MESHES.as_posix()}/')
    config = tmp_path / "sat.toml"
    config.write_text(text)
    code = main(["view", str(config), "--aoa", "0:20:10", "--aos", "5", "--set", "models.srp=false",
                 "--plot", str(tmp_path / "cd.png"), "--color", "model:aero"])
    out = capsys.readouterr().out
    assert code == 0
    assert f"rerun {tmp_path / 'sat.rrd'}" in out
    steps = _chunks(tmp_path / "sat.rrd")[("/" + viz.MESH, False)]
    assert sorted(_column(steps, "step")) == [0, 1, 2]
    _png(tmp_path / "cd.png", (800, 500))

    assert main(["view", str(config), "--set", "models.srp=false", "--plot", str(tmp_path / "x.png")]) == 2
    assert main(["view", str(config), "--set", "models.srp=false", "--color", "model:srp"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("disturb: error: ") for e in err)
    assert not (tmp_path / "x.png").exists()


def test_screenshot_script_reads_the_recordings_own_colours(cubesat, tmp_path):
    """scripts/render_recording.py takes the colours, arrows and colour bar of a step from the .rrd itself."""
    import importlib.util

    from .conftest import ROOT

    spec = importlib.util.spec_from_file_location("render_recording", ROOT / "scripts" / "render_recording.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    sc, env = cubesat
    aoa = np.array([0.0, 30.0, 60.0])
    result = sweep(sc, env, aoa)
    path = viz.record(sc, result, tmp_path / "r.rrd")
    data = script.read_recording(path, 1)
    assert np.allclose(data["triangles"], sc.surface.triangles, atol=1e-6)
    assert np.array_equal(np.round(data["rgba"] * 255).astype(np.uint8), element_colors.coloring(sc, result).colors()[1])
    origin, vector, label = data["arrows"]["flow"]
    assert np.allclose(-vector / np.linalg.norm(vector), result.cases.flow[1], atol=1e-6) and label == "flow"
    assert np.array_equal(data["color_bar"], element_colors.color_bar_image(element_colors.coloring(sc, result)))
    png = script.render(data, tmp_path / "shot.png")
    assert matplotlib.image.imread(png).shape[:2] == (720, 800)
