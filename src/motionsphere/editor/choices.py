"""The choices the editor's dropdowns offer, read from the operations registry.

Each list of values comes from the declaration of the operation the control feeds
(:func:`motionsphere.edit.operations.operation_named`): the edit scopes and falloffs of the layered
edits, the IK effectors, the limbs of ``mirror_limb``, the named speeds of ``resample``, the
segment groups of ``blend``, the interval speeds of ``rekey``. Only what is the editor's own stays
here: the words a dropdown shows for a value (``"window with falloff"`` for the ``range`` scope)
and choices that are no operation's (``"keep"`` an interval's frames, ``"whole body"``: no mask).
Adding a value to an operation's declaration adds it to its dropdown.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from ..edit.operations import operation_named

__all__ = ["BLEND_MASKS", "EFFECTORS", "FALLOFFS", "FOOT_MODES", "KEY_SPEEDS", "LIMBS", "RESAMPLE_SPEEDS",
           "SCOPES", "declared"]  # fmt: skip


def declared(op: str, param: str) -> tuple[str, ...]:
    """The named values the operation ``op`` declares for ``param``: its choices, or for a
    structured parameter the names it takes (``None``, "no value", left out)."""
    p = operation_named(op).param(param)
    return tuple(c for c in (p.choices or p.names) if c is not None)


#: The words the scope dropdown shows for each scope of the layered edits.
_SCOPE_WORDS = {"frame": "this frame", "range": "window with falloff", "interval": "between keyframes",
                "all": "whole motion"}  # fmt: skip


def _scope_order(scope: str) -> int:
    return list(_SCOPE_WORDS).index(scope) if scope in _SCOPE_WORDS else len(_SCOPE_WORDS)


#: Edit scopes as the dropdown names them -> the layered edits' ``scope`` values.
SCOPES: Mapping[str, str] = MappingProxyType(
    {_SCOPE_WORDS.get(s, s): s for s in sorted(declared("reach_layer", "scope"), key=_scope_order)}
)
#: The falloffs of a window scope.
FALLOFFS: tuple[str, ...] = declared("reach_layer", "falloff")
#: The hands and feet the IK mode drags.
EFFECTORS: tuple[str, ...] = declared("reach_layer", "effector")
#: The limbs ``mirror_limb`` copies from.
LIMBS: tuple[str, ...] = declared("mirror_limb", "limb")
#: The named speeds of a ``resample`` (a factor is typed instead).
RESAMPLE_SPEEDS: tuple[str, ...] = declared("resample", "speed")
#: Speeds of a key interval: the named counts of ``rekey``'s ``intermediate``, or keep its frames.
KEY_SPEEDS: tuple[str, ...] = (*declared("rekey", "intermediate"), "keep")
#: Segment masks of a blend as the dropdown names them -> ``blend``'s ``joints`` groups (None: all):
#: the whole body, the groups, then the single limbs.
BLEND_MASKS: Mapping[str, str | None] = MappingProxyType(
    {
        "whole body": None,
        **{g.replace("_", " "): g for g in declared("blend", "joints") if g not in LIMBS},
        **{g: g for g in declared("blend", "joints") if g in LIMBS},
    }
)
#: What a pelvis or chest edit does with the feet: keep them planted (``fixed_feet``) or not.
FOOT_MODES: tuple[str, ...] = ("fixed", "free")
