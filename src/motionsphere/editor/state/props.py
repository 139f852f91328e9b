"""Props: target spheres, bars and boxes placed around the body, and what touches them.

:class:`PropsPart` is the part of :class:`~.EditorState` that owns ``props``; each change is an
undoable step of the editor's history.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...constraints import check_contacts, prop_from_dict
from ...constraints.props import Bar, Box, Prop, Sphere
from ...errors import MotionValueError
from .pose import effector_of, heading

__all__ = ["PropsPart", "moved_prop"]


def moved_prop(prop: Prop, position: ArrayLike) -> Prop:
    """``prop`` with its centre at ``position`` [m] (a bar keeps its direction and length)."""
    c = np.asarray(position, dtype=float)
    if c.shape != (3,) or not np.isfinite(c).all():
        raise MotionValueError(f"a prop position must be a finite (x, y, z) [m], got {position!r}")
    d = prop.to_dict()
    if isinstance(prop, Bar):
        mid = (np.asarray(prop.start) + np.asarray(prop.end)) / 2
        d["start"] = (np.asarray(prop.start) - mid + c).tolist()
        d["end"] = (np.asarray(prop.end) - mid + c).tolist()
    else:
        d["center"] = c.tolist()
    return prop_from_dict(d)


class PropsPart:
    """Adding, moving, resizing and removing props; contacts at a frame."""

    # --- props ------------------------------------------------------------------------------------------

    def spawn_point(self, effector: str | None = None) -> NDArray[np.float64]:
        """Where a new prop goes [m]: in front of the body, at the height and on the side of
        ``effector`` (default the IK effector of the selected segment), about an arm's length
        from the chest along the body's heading."""
        m = self.motion
        idx = m.skeleton.index
        f = self.frame
        eff = effector or effector_of(self.selected) or "r_hand"
        at = m.global_positions[f, idx(eff if eff in m.skeleton.names else "chest")]
        chest = m.global_positions[f, idx("chest")]
        forward = heading(m, f)
        side = np.cross([0.0, 0.0, 1.0], forward)  # the body's left
        lateral = float(np.dot(at - chest, side))
        reach = 0.55 * self.model.height / 1.75
        out = chest + reach * forward + lateral * side
        out[2] = max(float(at[2]), 0.1)
        return out

    def add_prop(self, kind: str, position: ArrayLike | None = None) -> Prop:
        """Add a target sphere, a bar or a box in front of the body (:meth:`spawn_point`, or at
        ``position`` [m]); one undoable step."""
        with self.lock:
            self.commit()
            n = 1
            while any(p.id == f"{kind}{n}" for p in self.props):
                n += 1
            at = np.asarray(position, dtype=float) if position is not None else self.spawn_point()
            if at.shape != (3,) or not np.isfinite(at).all():
                raise MotionValueError(f"a prop position must be a finite (x, y, z) [m], got {position!r}")
            c = [float(x) for x in at]
            if kind == "sphere":
                prop: Prop = Sphere(f"sphere{n}", c, 0.08)
            elif kind == "bar":
                prop = Bar(f"bar{n}", (c[0], c[1] - 0.3, c[2]), (c[0], c[1] + 0.3, c[2]), 0.025)
            elif kind == "box":
                prop = Box(f"box{n}", (c[0], c[1], c[2]), (0.1, 0.1, 0.1))
            else:
                raise MotionValueError(f"unknown prop kind {kind!r}; valid: sphere, bar, box")
            with self._editor_step(f"added {prop.id}"):
                self.props = [*self.props, prop]
            self.save_settings()
            return prop

    def move_prop(self, prop_id: str, position: ArrayLike) -> Prop:
        """Move a prop's centre to ``position`` [m] (one undoable step)."""
        return self._change_prop(prop_id, "moved", lambda p: moved_prop(p, position))

    def resize_prop(self, prop_id: str, size: float) -> Prop:
        """Set a prop's radius (sphere, bar) or half-size (box) [m] (one undoable step)."""

        def resized(p: Prop) -> Prop:
            d = p.to_dict()
            if isinstance(p, Box):
                d["half_extents"] = [float(size)] * 3
            else:
                d["radius"] = float(size)
            return prop_from_dict(d)

        return self._change_prop(prop_id, "resized", resized)

    def remove_prop(self, prop_id: str) -> None:
        """Remove a prop (one undoable step)."""
        self._change_prop(prop_id, "removed", lambda p: None)

    def _change_prop(self, prop_id: str, verb: str, change: Callable[[Prop], Prop | None]) -> Prop | None:
        """The prop ``prop_id`` replaced by ``change(prop)`` (``None`` removes it), as one undoable
        step named ``"<verb> <prop_id>"``; the settings saved. Returns the new prop."""
        with self.lock:
            self.commit()
            i, p = self._prop(prop_id)
            new = change(p)
            with self._editor_step(f"{verb} {prop_id}"):
                self.props = [*self.props[:i], *([] if new is None else [new]), *self.props[i + 1 :]]
            self.save_settings()
            return new

    def prop_center(self, prop: Prop) -> NDArray[np.float64]:
        if isinstance(prop, Bar):
            return (np.asarray(prop.start) + np.asarray(prop.end)) / 2
        return np.asarray(prop.center, dtype=float)

    def _prop(self, prop_id: str) -> tuple[int, Prop]:
        for i, p in enumerate(self.props):
            if p.id == prop_id:
                return i, p
        raise MotionValueError(f"no prop {prop_id!r}; props: {', '.join(p.id for p in self.props) or 'none'}")

    def touching(
        self, frame: int | None = None, *, moved: Mapping[str, ArrayLike] | None = None
    ) -> dict[str, bool]:
        """Per prop id: does the body touch it at ``frame`` (default the current one)?

        ``moved`` gives props at other centres (a prop being dragged), by id.
        """
        with self.lock:
            if not self.props:
                return {}
            f = self.frame if frame is None else frame
            props = [moved_prop(p, moved[p.id]) if moved and p.id in moved else p for p in self.props]
            report = check_contacts(self.motion[f], props, model=self.model)
            return {k: bool(v[0]) for k, v in report.touching.items()}
