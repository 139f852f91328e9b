"""MGRS-like grid cells on the Motion-Sphere: ``cell_of(p) -> "31N"``.

The authors textured their sphere with an image called "MGRS" (``mmgrs.tga``, ``worldmgrs.tga``,
``ModifiedMGRS.tga``), which is absent from their published code, so its cell size and labels are
unknown. **This grid is a reconstruction** (MOTION_SPHERE.md §1.4), after the Military Grid
Reference System's zone and band sizes:

* **longitude zones**: 60 zones of 6°, numbered 1..60 from longitude −180°, so zone 31 starts at
  longitude 0;
* **latitude bands**: 20 bands of 8° lettered ``C D E F G H J K L M N P Q R S T U V W X``
  (no I, no O) from latitude −80°; as in MGRS there are no polar letters here, so band C is
  extended down to the pole (−90°..−72°) and band X up to the other pole (72°..90°).

A label is the zone number followed by the band letter: ``"31N"`` is the cell just north-east of
latitude 0, longitude 0.

Coordinates: the grid's north pole is ``axis``; longitude 0 is ``ref`` made perpendicular to the
axis, and longitude +90° is ``axis × ref``. For the default ``axis = +Z``, ``ref = +X`` this is
geographic: +X is (0°, 0°), +Y is (0°, 90°E), +Z the north pole. On a bone's sphere pass its
rest axis (``Region.rest_axis``) as ``axis`` and ``Region.reference`` as ``ref`` for cells about
the rest direction. At the poles the longitude is taken as 0 (zone 31).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import MotionValueError

__all__ = ["BANDS", "NUM_ZONES", "cell_bounds", "cell_of", "latlon"]

#: The latitude band letters, south to north (8° each from −80°; C and X reach the poles).
BANDS = "CDEFGHJKLMNPQRSTUVWX"
#: Number of longitude zones (6° each).
NUM_ZONES = 60

_ZONE_DEG = 6.0
_BAND_DEG = 8.0
_BAND_START = -80.0


def _axes(axis: ArrayLike, ref: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    a = np.asarray(axis, dtype=np.float64)
    r = np.asarray(ref, dtype=np.float64)
    if a.shape != (3,) or r.shape != (3,) or not (np.isfinite(a).all() and np.isfinite(r).all()):
        raise MotionValueError("axis and ref must be finite 3-vectors")
    na = np.linalg.norm(a)
    if na < 1e-12:
        raise MotionValueError("axis must be non-zero")
    a = a / na
    r = r - (r @ a) * a
    nr = np.linalg.norm(r)
    if nr < 1e-9:
        raise MotionValueError("ref must not be parallel to axis")
    e0 = r / nr
    return a, e0, np.cross(a, e0)


def latlon(
    points: ArrayLike, *, axis: ArrayLike = (0.0, 0.0, 1.0), ref: ArrayLike = (1.0, 0.0, 0.0)
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Latitude in [−90, 90] and longitude in [−180, 180) [deg] of points (..., 3) about ``axis``."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 3 or not np.isfinite(p).all():
        raise MotionValueError(f"points must be finite, of shape (..., 3), got shape {p.shape}")
    a, e0, e1 = _axes(axis, ref)
    z, x, y = p @ a, p @ e0, p @ e1
    h = np.hypot(x, y)
    if ((h == 0) & (z == 0)).any():
        raise MotionValueError("points must be non-zero directions")
    lat = np.degrees(np.arctan2(z, h))
    lon = np.degrees(np.arctan2(y, x))
    lon = np.where(lon >= 180.0, lon - 360.0, lon)
    return lat, lon + 0.0


def cell_of(
    points: ArrayLike, *, axis: ArrayLike = (0.0, 0.0, 1.0), ref: ArrayLike = (1.0, 0.0, 0.0)
) -> NDArray[np.str_]:
    """MGRS-like cell labels of points on the sphere (a reconstruction; see the module docstring).

    Parameters
    ----------
    points : array-like, shape (..., 3)
        Directions (normalised here).
    axis : array-like, shape (3,)
        The grid's north pole.
    ref : array-like, shape (3,)
        Longitude 0 (made perpendicular to ``axis``).

    Returns
    -------
    ndarray of str, shape (...)
        Labels such as ``"31N"``: zone 1..60 (6° of longitude from −180°), band C..X (8° of
        latitude from −80°, C and X extended to the poles).

    Examples
    --------
    >>> cell_of([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]]).tolist()
    ['31N', '46N', '31X', '31C']
    """
    lat, lon = latlon(points, axis=axis, ref=ref)
    zone = np.floor((lon + 180.0) / _ZONE_DEG).astype(np.int64) % NUM_ZONES
    band = np.clip(np.floor((lat - _BAND_START) / _BAND_DEG).astype(np.int64), 0, len(BANDS) - 1)
    zones = np.array([str(i + 1) for i in range(NUM_ZONES)])
    letters = np.array(list(BANDS))
    return np.char.add(zones[zone], letters[band])


def cell_bounds(label: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((lon_min, lon_max), (lat_min, lat_max))`` [deg] of a cell label such as ``"31N"``."""
    s = str(label).strip().upper()
    if len(s) < 2 or not s[:-1].isdigit() or s[-1] not in BANDS:
        raise MotionValueError(
            f"not a grid cell label: {label!r} (a zone 1..60 and a band letter C..X, e.g. '31N')"
        )
    zone = int(s[:-1])
    if not 1 <= zone <= NUM_ZONES:
        raise MotionValueError(f"zone {zone} out of range 1..{NUM_ZONES} in {label!r}")
    b = BANDS.index(s[-1])
    lon0 = -180.0 + (zone - 1) * _ZONE_DEG
    lat0 = _BAND_START + b * _BAND_DEG
    lat1 = lat0 + _BAND_DEG
    if b == 0:
        lat0 = -90.0
    if b == len(BANDS) - 1:
        lat1 = 90.0
    return (lon0, lon0 + _ZONE_DEG), (lat0, lat1)

