"""Tags of library entries: ``key=value`` pairs, parsed, checked, and guessed from file names.

Keys are lower-case identifiers (``body_part``, ``action``, ``range``, ``speed``...); values are
any non-empty text without ``=`` at the start. :func:`infer_tags` reads what the authors' OpenIA
file names say (``right-arm/RHS_UM05.txt``: right arm, hook, short range) and, for any file, its
format.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path

from ..errors import MotionValueError

__all__ = ["check_tags", "infer_tags", "parse_tags"]

_KEY = re.compile(r"^[a-z][a-z0-9_.-]*$")

#: OpenIA arm unit motions ``{R,L}{code}_UMnn``: code -> (action, range).
_ARM_CODES = {
    "JS": ("jab", "short"),
    "JL": ("jab", "long"),
    "SS": ("straight", "short"),
    "SL": ("straight", "long"),
    "HS": ("hook", "short"),
    "HL": ("hook", "long"),
    "UHS": ("upper_hook", "short"),
    "UHL": ("upper_hook", "long"),
}

#: OpenIA chest unit motions, measured (not named in the files): the chest's rotation from frame 0
#: to its furthest pose, on the humanoid (Z up, facing +X), is about +Y in CH_UM01 (forward bend),
#: -Y in CH_UM04 (backward), -X in CH_UM02 (leaning left) and +X in CH_UM03 (leaning right).
_CHEST = {
    "CH_UM01": {"action": "flexion"},
    "CH_UM02": {"action": "lateral_bend", "direction": "left"},
    "CH_UM03": {"action": "lateral_bend", "direction": "right"},
    "CH_UM04": {"action": "extension"},
}

_ARM = re.compile(r"^(?P<side>[RL])(?P<code>UHS|UHL|JS|JL|SS|SL|HS|HL)_UM(?P<n>\d+)$")
_FOOT = re.compile(r"^(?P<side>[RL])F_UM(?P<n>\d+)$")
_CH = re.compile(r"^CH_UM(?P<n>\d+)$")


def check_tags(tags: Mapping[str, object], *, where: str = "tag") -> dict[str, str]:
    """``tags`` with keys checked and values as text.

    Raises
    ------
    MotionValueError
        Naming the bad key or value.
    """
    out: dict[str, str] = {}
    for key, value in tags.items():
        if not isinstance(key, str) or not _KEY.match(key):
            raise MotionValueError(
                f"{where} key {key!r} is not a lower-case name "
                "(letters, digits, _ . -, starting with a letter)"
            )
        text = str(value).strip()
        if not text:
            raise MotionValueError(f"{where} {key!r} has an empty value")
        out[key] = text
    return out


def parse_tags(items: Iterable[str], *, where: str = "tag") -> dict[str, str]:
    """``["body_part=right_arm", "speed=fast"]`` -> ``{"body_part": "right_arm", "speed": "fast"}``."""
    pairs: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise MotionValueError(f"{where} {item!r} is not KEY=VALUE (e.g. body_part=right_arm)")
        pairs[key.strip()] = value
    return check_tags(pairs, where=where)


def infer_tags(path: str | Path, format_name: str | None = None) -> dict[str, str]:
    """Tags that a file's name tells: for the OpenIA unit motions, body part, side, action, range.

    Parameters
    ----------
    path : path
        The file (only its name and folder are read).
    format_name : str, optional
        The format it was read as; becomes the ``format`` tag.

    Examples
    --------
    >>> infer_tags("right-arm/RHS_UM05.txt", "openia")["action"]
    'hook'
    """
    path = Path(path)
    stem = path.stem
    tags: dict[str, str] = {}
    if format_name:
        tags["format"] = format_name
    if m := _ARM.match(stem):
        side = "right" if m["side"] == "R" else "left"
        action, reach = _ARM_CODES[m["code"]]
        tags.update(body_part=f"{side}_arm", side=side, action=action, range=reach, unit=f"UM{m['n']}")
    elif m := _FOOT.match(stem):
        side = "right" if m["side"] == "R" else "left"
        tags.update(body_part=f"{side}_leg", side=side, unit=f"UM{m['n']}")
    elif m := _CH.match(stem):
        tags.update(body_part="chest", unit=f"UM{m['n']}", **_CHEST.get(stem, {}))
    if "body_part" in tags and format_name == "openia":
        tags["source"] = "openia"
    return tags
