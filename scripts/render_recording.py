"""Render one step of a `disturb view` / `disturb orbit --rrd` recording to a PNG, from what it logged.

The recording is read back with the Rerun SDK (no viewer needed): the static mesh, the
element colours of the chosen step, the flow, sunlight, force and torque arrows of that
step and the colour-bar image. They are drawn with matplotlib the way the viewer's 3-D view
shows them, with the colour bar underneath: a screenshot where no viewer can run (the
README's figure of a recording is made so).

    python scripts/render_recording.py configs/cubesat-3u.rrd docs/recording-cubesat.png --step 6
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def read_recording(path: str | Path, step: int) -> dict:
    """The mesh triangles (n, 3, 3), their RGBA (n, 4) at `step`, the arrows {name: (origin, vector, label)}
    and the colour-bar image of a recording."""
    import rerun as rr

    from disturb import viz

    static, at_step = {}, {}
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        entity = chunk.entity_path.lstrip("/")
        columns = {name: batch.column(name).to_pylist() for name in batch.schema.names}
        if chunk.is_static:
            static.setdefault(entity, {}).update({k: v[0] for k, v in columns.items()})
            continue
        for row, s in enumerate(columns.get("step", [])):
            if s == step:
                at_step.setdefault(entity, {}).update({k: v[row] for k, v in columns.items()})
    if viz.MESH not in at_step:
        raise SystemExit(f"{path}: no step {step} in the recording")
    positions = np.asarray(static[viz.MESH]["Mesh3D:vertex_positions"], float).reshape(-1, 3, 3)
    packed = np.asarray(at_step[viz.MESH]["Mesh3D:vertex_colors"], np.uint32)[::3]  # one colour per element
    rgba = np.stack([(packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=-1) / 255.0
    arrows = {}
    for name, entity in viz.ARROWS.items():
        if entity in at_step:
            row = at_step[entity]
            arrows[name] = (np.asarray(row["Arrows3D:origins"][0], float), np.asarray(row["Arrows3D:vectors"][0], float),
                            row.get("Arrows3D:labels", [name])[0])
    bar = static[viz.COLOR_BAR]
    fmt = bar["Image:format"][0]
    image = np.frombuffer(bytes(bar["Image:buffer"][0]), np.uint8).reshape(fmt["height"], fmt["width"], 3)
    return {"triangles": positions, "rgba": rgba, "arrows": arrows, "color_bar": image}


def render(data: dict, out: str | Path, elev: float = 25.0, azim: float = -55.0, title: str = "") -> Path:
    """Draw `read_recording`'s data: faces turned to the eye, arrows in their recorded colours, the colour bar below."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from disturb import viz

    tri, rgba = data["triangles"], data["rgba"]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    e, a = np.radians(elev), np.radians(azim)
    front = normals @ np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]) > 0.0
    fig = Figure(figsize=(8, 7.2), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax, bar = fig.subplots(2, 1, height_ratios=[5, 1])
    ax.remove()
    ax = fig.add_subplot(2, 1, 1, projection="3d", proj_type="ortho")
    ax.add_collection3d(Poly3DCollection(tri[front], facecolors=rgba[front], edgecolors=rgba[front], linewidths=0.3))
    points = [tri.reshape(-1, 3)]
    for name, (origin, vector, label) in data["arrows"].items():
        if name == "nadir":
            continue
        colour = np.array(viz.ARROW_COLORS[name]) / 255.0
        ax.quiver(*origin, *vector, color=colour, linewidth=2, arrow_length_ratio=0.2)
        ax.text(*(origin + (vector if name in ("force", "torque") else 0.0)), label, color=colour, fontsize="small")
        points += [origin[None], (origin + vector)[None]]
    lo, hi = np.min(np.concatenate(points), axis=0), np.max(np.concatenate(points), axis=0)
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]), xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set_box_aspect(np.maximum(hi - lo, 1e-9))
    ax.view_init(elev=elev, azim=azim)
    ax.tick_params(labelsize="x-small")
    bar.imshow(data["color_bar"])
    bar.axis("off")
    if title:
        fig.suptitle(title, fontsize="medium")
    out = Path(out)
    fig.savefig(out, format="png")
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("out", type=Path, help="PNG to write")
    parser.add_argument("--step", type=int, default=0, help="step of the `step` timeline (default 0)")
    parser.add_argument("--title", default="")
    args = parser.parse_args(argv)
    render(read_recording(args.recording, args.step), args.out, title=args.title or f"{args.recording.name}, step {args.step}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
