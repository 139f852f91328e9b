"""Benchmark the Motion-Sphere renderers against baselines timed in the same run.

Run: ``.venv/bin/python benchmarks/bench_render.py [--repeat 3] [--data ../shared/data]``

Motion: the authors' right-arm hook ``RHS_UM05`` (104 frames), mapped onto the humanoid.

Cases (best wall time of ``--repeat`` runs, after one warm-up):

* baseline: an empty matplotlib figure of the bone view's size saved to PNG (the fixed cost of
  a figure, text and PNG encoding);
* bone view PNG: ``render_bone`` (trajectory, KCA, validation, two views, file) at 150 dpi;
* bone view, drawing only: ``scene_figure`` + ``savefig`` to memory for a prebuilt scene;
* full-body sheet PNG: ``render_body`` (5 spheres, 10 views);
* baseline: an empty plotly figure written as a self-contained HTML string (plotly.js inlined);
* body HTML: ``render_html(..., body=True)``;
* viser: ``SphereView.show`` of one bone on a loopback server, against one ``add_mesh_simple``
  of the same icosphere (the cost of sending a mesh at all).
"""

from __future__ import annotations

import argparse
import io
import socket
import tempfile
from pathlib import Path

import numpy as np
from timing import best_of

import motionsphere as ms
from motionsphere.sphere import render as R
from motionsphere.sphere import render_html as H

ROOT = Path(__file__).resolve().parents[1]


def empty_png(width: float, height: float) -> bytes:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150)
    return buf.getvalue()


def empty_html() -> str:
    import plotly.graph_objects as go

    return go.Figure(go.Scatter3d(x=[0], y=[0], z=[0])).to_html(include_plotlyjs=True, full_html=True)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    args = ap.parse_args(argv)
    path = args.data / "openia-unit-motions" / "right-arm" / "RHS_UM05.txt"
    if not path.is_file():
        raise SystemExit(
            f"bench_render: {path} not found (the shared data folder must sit next to the project)"
        )
    motion = ms.to_humanoid(ms.load(path))
    scene = R.bone_scene(motion, "r_upper_arm")
    fig_size = R.scene_figure([scene]).get_size_inches()
    rows: list[tuple[str, float, float | None]] = []

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        base_png = best_of(lambda: empty_png(*fig_size), args.repeat)
        rows.append((f"baseline: empty {fig_size[0]:.1f}x{fig_size[1]:.1f} in figure -> PNG", base_png, None))
        t = best_of(
            lambda: R.render_bone(motion, "r_upper_arm", out / "bone.png", overwrite=True), args.repeat
        )
        rows.append(("bone view PNG (render_bone)", t, base_png))

        def draw_only() -> None:
            R.scene_figure([scene]).savefig(io.BytesIO(), format="png", dpi=150)

        rows.append(("bone view, drawing only (prebuilt scene)", best_of(draw_only, args.repeat), base_png))
        t = best_of(lambda: R.render_body(motion, out / "body.png", overwrite=True), args.repeat)
        rows.append(("full-body sheet PNG (render_body, 10 views)", t, base_png))

        base_html = best_of(empty_html, args.repeat)
        rows.append(("baseline: empty plotly figure -> inline HTML", base_html, None))
        t = best_of(lambda: H.render_html(motion, out / "body.html", body=True, overwrite=True), args.repeat)
        rows.append(("full-body HTML (render_html)", t, base_html))

    import viser

    from motionsphere.sphere.regions import regions_for
    from motionsphere.sphere.render_viser import SphereView, icosphere
    from motionsphere.sphere.trajectory import trajectories

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        traj = trajectories(motion, bones=["r_upper_arm"])["r_upper_arm"]
        region = regions_for(motion)["r_upper_arm"]
        v, f = icosphere(5)
        view = SphereView(server, "/bench")
        base_mesh = best_of(lambda: server.scene.add_mesh_simple("/baseline", v, f), args.repeat)
        rows.append(("baseline: viser add_mesh_simple (icosphere 5)", base_mesh, None))
        rows.append(
            (
                "viser SphereView.show (one bone)",
                best_of(lambda: view.show(traj, region), args.repeat),
                base_mesh,
            )
        )
        frames = iter(np.arange(10_000) % traj.num_frames)
        t = best_of(lambda: view.set_frame(int(next(frames))), args.repeat * 20)
        rows.append(("viser SphereView.set_frame", t, base_mesh))
    finally:
        server.stop()

    print(f"{'case':52s} {'ms':>9s} {'x baseline':>11s}")
    for name, t, base in rows:
        ratio = f"{t / base:11.1f}" if base else f"{'':>11s}"
        print(f"{name:52s} {t * 1e3:9.1f} {ratio}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
