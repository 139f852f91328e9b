"""Constraints: collision geometry, self-contact, ground, props, and edits that stop at contact.

* :mod:`.geometry` — closed-form distances (segment–segment, point–segment, segment–box, ground).
* :mod:`.props` — :class:`Sphere`, :class:`Bar`, :class:`Box`, :class:`Ground`; ``to_dict`` /
  :func:`prop_from_dict`.
* :mod:`.body` — the humanoid's capsules in the world, hand and sole boxes, the :class:`Allowance`
  matrix of pairs that touch at rest.
* :mod:`.contacts` — :func:`check_contacts` → :class:`ContactReport` (all frames × pairs at once).
* :mod:`.stops` — :func:`constrained`, the search that runs any edit as far as the contacts admit
  (the constrained edits built on it are :mod:`motionsphere.edit.constrained`).
* :mod:`.plants` — :func:`detect_plants`, :func:`lock_plants`.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from .body import Allowance, BodyGeometry, body_boxes
from .contacts import CollisionScene, ContactReport, check_contacts
from .geometry import point_segment, segment_box, segment_plane_z, segment_segment
from .props import PROP_KINDS, Bar, Box, Ground, Prop, Sphere, prop_from_dict

if TYPE_CHECKING:
    from .plants import blend_motions, detect_plants, lock_plants
    from .stops import StopReport, constrained

#: Names of the edits' modules, imported on first access: a validation (``check_contacts``) does not
#: pay for them.
_ON_USE = {name: ".stops" for name in ("StopReport", "constrained")} | {
    name: ".plants" for name in ("blend_motions", "detect_plants", "lock_plants")
}


def __getattr__(name: str) -> Any:
    if name in _ON_USE:
        value = getattr(import_module(_ON_USE[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "PROP_KINDS",
    "Allowance",
    "Bar",
    "BodyGeometry",
    "Box",
    "CollisionScene",
    "ContactReport",
    "Ground",
    "Prop",
    "Sphere",
    "StopReport",
    "blend_motions",
    "body_boxes",
    "check_contacts",
    "constrained",
    "detect_plants",
    "lock_plants",
    "point_segment",
    "prop_from_dict",
    "segment_box",
    "segment_plane_z",
    "segment_segment",
]
