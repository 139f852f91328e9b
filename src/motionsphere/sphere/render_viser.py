"""A live Motion-Sphere in a viser scene, for the editor: :class:`SphereView`.

The view is a small unit sphere placed in the 3D scene (a frame node named ``name``, with every
piece of geometry a child of it), drawn from the same :class:`~motionsphere.sphere.render.SphereScene`
the pictures use:

* the sphere: an icosphere whose vertex colours are KCA (light) or KUA (dark), decided by the
  region's own ``contains`` at each vertex (``trimesh`` carries the colours to the browser);
* the MGRS-like graticule and the KCA boundary (and a limb's dashed proximal KCA) as line
  segments;
* each trajectory as coloured line segments, beads as a point cloud coloured by signed twist,
  direction arrows (the authors' rule), a start ring ○ and an end square □, red rings on
  violating frames, and a comparison motion in grey;
* a current-frame marker (a white ball and a ``"twist° (frame)"`` label, as OpenIA's selected
  bead), moved by :meth:`SphereView.set_frame` without rebuilding anything else.

Coordinates: the sphere's points are in the bone's parent frame (see
:mod:`motionsphere.sphere.trajectory`), drawn as they are (no display flip), so in a Z-up world
whose humanoid faces +X the sphere reads like the body: front to +X, up to +Z. The frame node's
``wxyz`` can turn it. viser is imported only by the caller (``pip install motionsphere[editor]``);
this module needs only what it is handed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionError, MotionValueError
from .scene import (
    ARROW_RGB,
    COMPARE_ARROW_RGB,
    DEFAULT_TOL,
    KCA_RGB,
    KUA_RGB,
    VIOLATION_RGB,
    SphereScene,
    Track,
    direction_arrows,
    graticule,
    region_contains,
    scene_from_trajectories,
    twist_limit,
    twist_rgb,
)

__all__ = ["SphereView", "icosphere"]

_R_LINE, _R_BEAD, _R_MARK = 1.008, 1.015, 1.03


def icosphere(subdivisions: int = 5) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices (V, 3) on the unit sphere and faces (F, 3) of a subdivided icosahedron.

    Each subdivision splits every triangle in four (``subdivisions=5``: 10242 vertices, 20480
    faces, edges of about 2°). Faces are wound counter-clockwise seen from outside.
    """
    if not isinstance(subdivisions, int | np.integer) or not 0 <= subdivisions <= 7:
        raise MotionValueError(f"subdivisions must be an integer 0..7, got {subdivisions!r}")
    t = (1.0 + 5.0**0.5) / 2.0
    v = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=float,
    )  # fmt: skip
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
         [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64,
    )  # fmt: skip
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(int(subdivisions)):
        edges = np.sort(np.concatenate((f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]])), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mid = v[unique[:, 0]] + v[unique[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = inverse.reshape(3, -1).T + len(v)
        v = np.vstack((v, mid))
        a, b, c = f.T
        ab, bc, ca = m.T
        f = np.concatenate(
            (
                np.stack((a, ab, ca), 1),
                np.stack((b, bc, ab), 1),
                np.stack((c, ca, bc), 1),
                np.stack((ab, bc, ca), 1),
            )
        )
    return v, f


def _segments(line: NDArray[np.float64]) -> NDArray[np.float64]:
    """Consecutive points of a polyline as segments (N-1, 2, 3)."""
    return np.stack((line[:-1], line[1:]), axis=1)


def _rings(centres: NDArray[np.float64], radius: float, sides: int) -> NDArray[np.float64]:
    """Small polygons (a ring for sides >= 12, a square for 4) tangent to the sphere at each centre,
    as segments (len(centres) * sides, 2, 3)."""
    c = centres / np.linalg.norm(centres, axis=1, keepdims=True)
    helper = np.where(np.abs(c[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(c, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(c, u)
    a = np.linspace(0.0, 2 * np.pi, sides + 1) + (np.pi / 4 if sides == 4 else 0.0)
    ring = c[:, None] + radius * (
        np.cos(a)[None, :, None] * u[:, None] + np.sin(a)[None, :, None] * w[:, None]
    )
    return np.stack((ring[:, :-1], ring[:, 1:]), axis=2).reshape(-1, 2, 3)


class SphereView:
    """A Motion-Sphere drawn in a viser scene, updated in place.

    Parameters
    ----------
    server_or_scene : viser.ViserServer, viser.ClientHandle or viser.SceneApi
        Where to draw (anything with ``.scene``, or a scene itself).
    name : str
        Scene path of the sphere's frame node; the geometry goes below it.
    position : (x, y, z)
        Where the sphere's centre is [scene units, m].
    scale : float
        The sphere's radius [scene units].
    wxyz : (w, x, y, z)
        Orientation of the sphere in the scene.
    subdivisions : int
        Icosphere detail (5: about 2° per edge).
    """

    def __init__(
        self,
        server_or_scene: Any,
        name: str = "/sphere",
        *,
        position: Sequence[float] = (0.0, 0.0, 0.0),
        scale: float = 0.25,
        wxyz: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        subdivisions: int = 5,
    ) -> None:
        scene = getattr(server_or_scene, "scene", server_or_scene)
        if not hasattr(scene, "add_frame"):
            raise MotionError(
                f"SphereView needs a viser server, client or scene, got {type(server_or_scene).__name__}"
            )
        if not (np.isfinite(scale) and scale > 0):
            raise MotionValueError(f"scale must be a positive number, got {scale!r}")
        self._scene = scene
        self.name = "/" + str(name).strip("/")
        self.scale = float(scale)
        self._mesh = icosphere(subdivisions)
        self._root = scene.add_frame(self.name, show_axes=False, position=tuple(position), wxyz=tuple(wxyz))
        self._nodes: dict[str, Any] = {}
        self._marked: tuple[Track, ...] = ()
        self.scene_data: SphereScene | None = None
        self.frame: int | None = None

    # --- public ---------------------------------------------------------------------------------------

    @property
    def node_names(self) -> tuple[str, ...]:
        """Scene paths of the geometry currently shown."""
        return tuple(self._nodes)

    def show(
        self,
        trajectory: Any,
        region: Any = None,
        *,
        compare: Any = None,
        current_frame: int | None = None,
        violations: Any = None,
        colors: Sequence[tuple[float, float, float]] | None = None,
        tol: float = DEFAULT_TOL,
        grid: bool = True,
    ) -> SphereView:
        """Draw trajectories (replacing what was shown).

        Parameters
        ----------
        trajectory : BoneTrajectory, sequence of them (a limb), or SphereScene
        region : Region, optional
            Shades the sphere (ignored when a SphereScene is given).
        compare : BoneTrajectory or sequence, optional
            Drawn in grey.
        current_frame : int, optional
            Where the current-frame marker starts.
        violations : array of int, or a sequence of them (one per trajectory), optional
            Frames to ring in red; default those outside the region.
        colors : sequence of (r, g, b), optional
            One per trajectory.
        tol : float
            KCA tolerance [rad].
        grid : bool
            Draw the graticule.
        """
        if isinstance(trajectory, SphereScene):
            data = trajectory
        else:
            trajs = list(trajectory) if isinstance(trajectory, list | tuple) else [trajectory]
            comps = (
                [] if compare is None else list(compare) if isinstance(compare, list | tuple) else [compare]
            )
            if violations is not None and len(trajs) == 1:
                violations = [violations]
            data = scene_from_trajectories(
                trajs, region, compare=comps, violations=violations, colors=colors, tol=tol
            )
        self.clear()
        self.scene_data = data
        self._draw_sphere(data, grid)
        limit = twist_limit(data.tracks)
        for k, track in enumerate(data.tracks):
            self._draw_track(f"track{k}", track, limit)
        self._marked = tuple(t for t in data.tracks if t.role == "primary")
        if current_frame is not None:
            self.set_frame(current_frame)
        return self

    def set_frame(self, frame: int) -> None:
        """Move the current-frame marker (a ball and a label ``"twist° (frame)"``) to ``frame``."""
        if not self._marked:
            raise MotionError("nothing shown yet: call show() first")
        n = len(self._marked[0].points)
        if isinstance(frame, bool) or not isinstance(frame, int | np.integer) or not -n <= frame < n:
            raise MotionValueError(f"frame must be an integer in 0..{n - 1}, got {frame!r}")
        f = int(frame) % n
        for k, track in enumerate(self._marked):
            if f >= len(track.points):
                continue
            pos = track.points[f] * _R_MARK * self.scale
            twist = "" if track.twist is None else f"{np.degrees(track.twist[f]):+.0f}° "
            ball, label = f"current{k}", f"current{k}_label"
            if ball in self._nodes:
                self._nodes[ball].position = tuple(pos)
                self._nodes[label].position = tuple(pos * 1.06)
                self._nodes[label].text = f"{twist}({f})"
            else:
                self._add(ball, "add_icosphere", radius=0.045 * self.scale, color=(255, 255, 255),
                          subdivisions=2, position=tuple(pos))  # fmt: skip
                self._add(label, "add_label", text=f"{twist}({f})", position=tuple(pos * 1.06),
                          font_screen_scale=0.8, anchor="bottom-left")  # fmt: skip
        self.frame = f

    def clear(self) -> None:
        """Remove everything drawn (the frame node stays, ready for :meth:`show`)."""
        for handle in reversed(list(self._nodes.values())):
            try:
                handle.remove()
            except Exception:  # noqa: BLE001 - a node the client already dropped
                pass
        self._nodes.clear()
        self._marked = ()
        self.scene_data = None
        self.frame = None

    def remove(self) -> None:
        """Remove the sphere and its frame node from the scene."""
        self.clear()
        self._root.remove()

    # --- drawing ----------------------------------------------------------------------------------------

    def _add(self, key: str, method: str, *args: Any, **kwargs: Any) -> Any:
        handle = getattr(self._scene, method)(f"{self.name}/{key}", *args, **kwargs)
        self._nodes[key] = handle
        return handle

    def _lines(self, key: str, segments: NDArray, colour: Any, thickness: float) -> None:
        if not len(segments):
            return
        c = np.asarray(colour, dtype=float)
        colours = c if c.shape == (3,) else c
        self._add(key, "add_line_segments", segments * self.scale, colours, thickness=thickness * self.scale)

    def _draw_sphere(self, data: SphereScene, grid: bool) -> None:
        import trimesh  # a dependency of viser

        v, f = self._mesh
        inside = region_contains(data.region, v, data.tol)
        rgb = np.where(inside[:, None], np.asarray(KCA_RGB), np.asarray(KUA_RGB))
        rgba = np.concatenate((np.round(rgb * 255), np.full((len(v), 1), 255.0)), axis=1).astype(np.uint8)
        mesh = trimesh.Trimesh(v * self.scale, f, vertex_colors=rgba, vertex_normals=v, process=False)
        _ = mesh.vertex_normals  # cached normals are written to the GLB: smooth shading, not facets
        self._add("surface", "add_mesh_trimesh", mesh)
        if grid:
            for major in (True, False):
                segs = [_segments(line * _R_LINE * 0.997) for line, m in graticule(4.0) if m == major]
                colour = (0.15, 0.17, 0.25) if major else (0.45, 0.47, 0.55)
                key = "grid_major" if major else "grid_minor"
                self._lines(key, np.concatenate(segs), colour, 0.004 if major else 0.002)
        if data.boundaries:
            segs = np.concatenate([_segments(b * _R_LINE) for b in data.boundaries])
            self._lines("boundary", segs, (0.08, 0.08, 0.08), 0.008)
        for k, (outline, colour) in enumerate(data.outlines):
            segs = _segments(outline * _R_LINE)[::2]  # every other segment: dashed
            self._lines(f"outline{k}", segs, colour, 0.006)

    def _draw_track(self, key: str, track: Track, limit: float) -> None:
        compare = track.role == "compare"
        p = track.points
        self._lines(f"{key}/line", _segments(p * _R_LINE), track.color, 0.008 if compare else 0.012)
        if track.beads and track.twist is not None:
            self._add(f"{key}/beads", "add_point_cloud", p * _R_BEAD * self.scale,
                      twist_rgb(track.twist, limit).astype(np.float32), point_size=0.05 * self.scale,
                      point_shape="circle", precision="float32")  # fmt: skip
        idx, dirs = direction_arrows(p, track.arrow_step)
        if len(idx):
            at = p[idx] * _R_MARK
            pts = np.stack((at - 0.05 * dirs, at + 0.05 * dirs), axis=1) * self.scale
            colour = np.asarray(COMPARE_ARROW_RGB if compare else ARROW_RGB, dtype=float)
            self._add(f"{key}/arrows", "add_arrows", pts, colour, shaft_radius=0.006 * self.scale,
                      head_radius=0.022 * self.scale, head_length=0.05 * self.scale)  # fmt: skip
        edge = track.color if compare else (0.05, 0.05, 0.05)
        self._lines(f"{key}/start", _rings(p[:1] * _R_MARK, 0.05, 16), edge, 0.008)
        self._lines(f"{key}/end", _rings(p[-1:] * _R_MARK, 0.06, 4), edge, 0.008)
        if len(track.violations):
            rings = _rings(p[track.violations] * _R_MARK, 0.04, 12)
            self._lines(f"{key}/violations", rings, VIOLATION_RGB, 0.007)
