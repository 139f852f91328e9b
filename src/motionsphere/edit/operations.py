"""The operations registry: every edit a session records, declared once.

Each :class:`Operation` is one function ``fn(motion, *, model, **params) -> (Motion, info)`` plus
its declaration: the parameters (names and defaults from the function, each with its
:class:`Param`: kind, unit, range, choices — what a control needs and what a server-side check
checks), what it may touch (which joints and whether it keeps the frames), and whether it runs
under the constraints (``props``). :class:`~.session.EditSession`, the scenario steps and their
checks, the fixed-foot mode of scenarios, the CLI's ``motionsphere scenario ops`` and the tests of
every operation read this registry. Adding an operation is one entry of :data:`OPERATIONS` (and
its parameters' entries in :data:`PARAMS` when it brings new ones).
"""

from __future__ import annotations

import functools
import inspect
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .._cache import memoized
from ..errors import MotionValueError
from ..humanoid import Humanoid, humanoid_of
from ..kinematics.limit_modes import Limits
from ..motion import Motion
from . import ops
from .fk import frame_indices, move_root, rotate_joint, set_dofs
from .keyframes import rekey
from .layers import Layer, displace, edit_with_layer, layer_frame, spread_dofs
from .params import BLEND_JOINTS, PARAMS, REKEY_ROOT, Param
from .reach import reach_info, reach_layer
from .repair import project_limits
from .sources import MotionSources, sources_or_default

__all__ = ["FAMILIES", "OPERATIONS", "TOUCHES", "Operation", "operation_named", "run_operation"]


#: The families of operations. ``pose`` edits change poses at some frames and keep the frame count
#: (a scenario's fixed-foot mode pins the feet after them); ``timeline`` edits change the frames;
#: ``whole`` edits remake the motion from it (and another one) frame for frame; ``repair`` brings
#: it inside its limits; ``mode`` runs another step in a mode.
FAMILIES: Mapping[str, str] = MappingProxyType(
    {
        "pose": "changes poses at some frames; keeps the frame count",
        "timeline": "changes which frames there are",
        "whole": "remakes the motion frame for frame (mirrored, blended)",
        "repair": "brings joints inside their limits",
        "mode": "runs another step in a mode",
    }
)

#: What an operation may touch, by the word its declaration uses.
TOUCHES: Mapping[str, str] = MappingProxyType(
    {
        "joint": "the joint of its 'joint' parameter, on the frames it selects",
        "root": "the pelvis position, on the frames it selects",
        "chain": "the effector's IK chain (shoulder/hip, elbow/knee, hand/foot), on the frames it selects",
        "pose": "any joint and the pelvis, on the frames it selects",
        "limb": "the limb opposite its 'limb' parameter, on the frames it selects",
        "joints": "the joints of its 'joints' parameter",
        "frames": "the frames it removes, inserts or remakes",
        "all": "every joint on every frame",
        "step": "what its step touches, and the legs where the feet moved",
    }
)


#: A Sphinx cross-reference, :func:`~a.b.name` or :func:`name`, and the name it shows.
_ROLE = re.compile(r":\w+:`~?(?:[\w.]*\.)?([\w.]+)`")


@dataclass(frozen=True)
class Operation:
    """A named edit ``fn(motion, *, model, **params) -> (Motion, info)`` and its declaration.

    Parameters
    ----------
    name : str
        The name records and scenario steps use.
    fn : callable
        The function; its keyword parameters (less ``model`` and ``sources``, which the session
        gives) are the operation's parameters, with their defaults.
    family : str
        A key of :data:`FAMILIES`.
    touches : str
        A key of :data:`TOUCHES`: what it may change (all else stays bit for bit).
    options : tuple of str
        The keyword options an ``fn`` with ``**options`` forwards (to the IK, to the FK edit of a
        layered operation), in order.
    needs : tuple of str
        The options a record must give.
    own_params : mapping, optional
        Parameters that mean something else here than in :data:`~.params.PARAMS`.
    """

    name: str
    fn: Callable[..., tuple[Motion, Any]]
    family: str
    touches: str
    options: tuple[str, ...] = ()
    needs: tuple[str, ...] = ()
    own_params: Mapping[str, Param] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        if self.family not in FAMILIES or self.touches not in TOUCHES:
            raise ValueError(f"operation {self.name!r}: family {self.family!r} / touches {self.touches!r}")

    @property
    def parameters(self) -> tuple[str, ...]:
        """The parameters a record may give (``model`` comes from the session)."""
        return tuple(p for p in _signature(self.fn).parameters if p not in ("motion", "model", "sources"))

    @property
    def required(self) -> tuple[str, ...]:
        """The parameters a record must give."""
        sig = _signature(self.fn).parameters
        return self.needs + tuple(
            n
            for n in self.parameters
            if sig[n].kind is sig[n].KEYWORD_ONLY and sig[n].default is sig[n].empty
        )

    @property
    def defaults(self) -> Mapping[str, Any]:
        """The default of every parameter that has one (the options' defaults are the IK's)."""
        sig = _signature(self.fn).parameters
        return MappingProxyType(
            {n: sig[n].default for n in self.parameters if sig[n].default is not sig[n].empty}
        )

    @property
    def constrained(self) -> bool:
        """Whether it can run under the constraints (it takes ``props``)."""
        return "props" in self.parameters or "props" in self.options

    def param(self, name: str) -> Param:
        """What the parameter ``name`` (or option) is; KeyError if the operation has none."""
        if name not in self.parameters and name not in self.options:
            raise KeyError(name)
        return self.own_params.get(name) or PARAMS[name]

    def declared(self) -> dict[str, Param]:
        """Every parameter a record may give, explicit ones then options, with what it is."""
        sig = _signature(self.fn).parameters
        names = [n for n in self.parameters if sig[n].kind is not sig[n].VAR_KEYWORD] + list(self.options)
        return {n: self.param(n) for n in names}

    @property
    def doc(self) -> str:
        return inspect.getdoc(self.fn) or ""

    def describe(self) -> dict[str, Any]:
        """The declaration as JSON data: what a listing, a form or a client's controls show."""
        defaults = self.defaults
        params = {}
        for name, p in self.declared().items():
            entry: dict[str, Any] = {"kind": p.kind, "doc": p.doc, "required": name in self.required}
            if p.unit:
                entry["unit"] = p.unit
            if p.low is not None or p.high is not None:
                entry["range"] = [p.low, p.high]
            if p.choices:
                entry["choices"] = list(p.choices)
            if p.names:
                entry["names"] = list(p.names)
            if name in defaults:
                entry["default"] = defaults[name]
            params[name] = entry
        summary = _ROLE.sub(r"\1", self.doc.split("\n\n")[0].replace("\n", " ")).replace("``", "")
        return {"name": self.name, "family": self.family, "touches": self.touches,
                "constrained": self.constrained, "doc": summary, "params": params}  # fmt: skip


def _rotate_joint(
    motion, *, joint, dof, angle, frames=None, limits="humanoid", degrees=False, props=None, model=None
):
    """Turn a joint about one DoF at some frames (:func:`~motionsphere.edit.fk.rotate_joint`).

    With ``props`` (prop dicts) the turn stops where a segment would enter one, another segment
    or the ground (:func:`motionsphere.edit.constrained.rotate_joint_constrained`).
    """
    if props:
        from .constrained import rotate_joint_constrained

        out, report = rotate_joint_constrained(
            motion, joint, dof, angle, frames=frames, limits=limits, degrees=degrees, model=model, props=props
        )
        return out, report
    return rotate_joint(
        motion,
        joint,
        dof,
        angle,
        frames=frames,
        limits=limits,
        degrees=degrees,
        model=model,
        return_info=True,
    )


def _set_dofs(motion, *, joint, values, frames=None, limits="humanoid", degrees=False, model=None):
    """Set DoF values of a joint at some frames (:func:`~motionsphere.edit.fk.set_dofs`)."""
    return set_dofs(
        motion, joint, values, frames=frames, limits=limits, degrees=degrees, model=model, return_info=True
    )


def _move_root(motion, *, delta, frames=None, model=None):
    """Translate the pelvis [m] at some frames (:func:`~motionsphere.edit.fk.move_root`)."""
    return move_root(motion, delta, frames=frames), None


#: The parameters of an operation made at one frame and spread over a scope (:mod:`.layers`), with
#: their defaults: declared once, for every operation :func:`_over_a_scope` makes.
_SCOPE_PARAMS = (("scope", "range"), ("keys", None), ("window", None), ("falloff", "smooth"))


def _over_a_scope(scope: str = "range") -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """A decorator: ``fn(motion, *, ..., spread, ...)`` as an operation that takes the scope
    parameters of :data:`_SCOPE_PARAMS` (``scope``, ``keys``, ``window``, ``falloff``; ``scope``
    defaulting to ``scope``) where ``fn`` takes ``spread``, and hands them to it as that one
    mapping (what :mod:`.layers` takes as keywords).

    The operation's signature (what the registry reads: its parameters, defaults, order) is
    ``fn``'s with ``spread`` replaced by the four.
    """
    defaults = {**dict(_SCOPE_PARAMS), "scope": scope}
    kw = inspect.Parameter.KEYWORD_ONLY
    four = [inspect.Parameter(n, kw, default=d) for n, d in defaults.items()]

    def decorate(fn: Callable[..., Any]) -> Callable[..., Any]:
        sig = inspect.signature(fn)
        params = [q for p in sig.parameters.values() for q in (four if p.name == "spread" else [p])]

        @functools.wraps(fn)
        def op(motion: Motion, **kwargs: Any) -> Any:
            spread = {n: kwargs.pop(n, d) for n, d in defaults.items()}
            return fn(motion, spread=spread, **kwargs)

        op.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
        return op

    return decorate


@_over_a_scope("frame")
def _displace(motion, *, frame, rotations, root_position=None, spread, root=True, limits=None, model=None):
    """Take a pose (J×4 local rotations) at a frame and spread it (:func:`.layers.displace`)."""
    kw = {"root_position": root_position, "root": root, "limits": limits, "model": model}
    return displace(motion, frame, rotations, **kw, **spread), None


def _layered(pose_edit: Callable[..., Any], doc: str) -> Callable[..., Any]:
    """An operation that runs the FK edit ``pose_edit`` at one frame and spreads it over a scope.

    The change it made there (per DoF, after the limits) is spread in DoF space
    (:func:`.layers.spread_dofs`): only that joint changes, on the scope's frames. The free pelvis
    (world-axis turns) is spread as a displacement layer of that one joint.
    """

    def op(motion, *, frame, spread, limits="humanoid", degrees=False, model=None, **params):
        def edit(one: Motion):
            return pose_edit(one, **params, limits=limits, degrees=degrees, model=model, return_info=True)

        if "joint" not in params:
            raise MotionValueError(f"operation: missing parameter 'joint' of {pose_edit.__name__}")
        joint = params["joint"]
        if humanoid_of(motion, model).joints[motion.skeleton.index(joint)].free:
            return edit_with_layer(
                motion, frame, edit, joints=[joint], limits=limits, return_info=True, model=model, **spread
            )
        f = layer_frame(motion, frame, **spread)
        _, info = edit(motion[f])
        changes = dict(zip(info.dofs, info.applied[0].tolist(), strict=True))
        return spread_dofs(motion, f, joint, changes, limits=limits, model=model, **spread), info

    op.__doc__ = doc
    op.__name__ = op.__qualname__ = f"_{pose_edit.__name__}_layer"
    return _over_a_scope()(op)


_rotate_joint_layer = _layered(
    rotate_joint, "Turn a joint at one frame and spread the change over a scope (FK + displacement layer)."
)
_set_dofs_layer = _layered(set_dofs, "Set DoF values at one frame and spread the change over a scope.")


def _reach(motion, *, effector, targets, frames=None, limits="humanoid", model=None, **options):
    """Move a hand or foot to targets [m] by two-bone IK (:func:`motionsphere.kinematics.ik.reach`).

    With ``props`` the effector travels the straight line to each target and stops at contact
    (:func:`motionsphere.edit.constrained.reach_constrained`). Reports a :class:`~.reach.ReachInfo`.
    """
    from ..kinematics.ik import reach

    idx = frame_indices(motion, frames)
    kw = _reach_options(reach, options, limits, model)
    _check_params(reach, motion, effector, targets, frames=idx, **_without_props(kw))
    stopped_by = None
    if kw.get("props"):
        from .constrained import reach_constrained

        out, hit, rep = reach_constrained(motion, effector, targets, frames=idx, **kw)
        stopped_by, fraction = [rep.reasons[int(f)] for f in idx], rep.fraction[idx]
    else:
        out, hit = reach(motion, effector, targets, frames=idx, **kw)
        fraction = None
    tgt = np.broadcast_to(np.asarray(targets, dtype=np.float64), (len(idx), 3))
    info = reach_info(motion, out, effector, idx, tgt, hit, stopped_by=stopped_by, fraction=fraction,
                      limits=kw["limits"], model=model)  # fmt: skip
    return out, info


@_over_a_scope()
def _reach_layer(motion, *, frame, effector, target, spread, limits="humanoid", model=None, **options):
    """Reach a target [m] at one frame by IK and spread the change over a scope
    (:func:`~motionsphere.edit.reach.reach_layer`).

    With ``props`` (prop dicts: spheres, bars, boxes, the ground) the effector travels the straight
    line toward the target and stops at the last admissible point (a target sphere: the hand on
    its surface), and every frame of the window keeps as much of the change as the constraints
    admit. Reports a :class:`~.reach.ReachInfo` naming what stopped it.
    """
    from ..kinematics.ik import reach

    kw = _reach_options(reach, options, limits, model)
    _check_params(reach, motion, effector, target, **_without_props(kw))
    kw.pop("model", None)
    props = kw.pop("props", ())
    return reach_layer(motion, frame, effector, target, **spread, props=props, model=model, **kw)


def _layer(motion, *, layer, limits=None, model=None):
    """Add a stored displacement layer (:meth:`~motionsphere.edit.layers.Layer.to_dict` form)."""
    if not isinstance(layer, Mapping):
        raise MotionValueError(f"layer must be a Layer's to_dict() form, got {type(layer).__name__}")
    return Layer.from_dict(layer).apply(motion, limits=limits, model=model), None


def _rekey(
    motion, *, key_frames, intermediate=None, rotation="slerp", root="linear", easing="linear", model=None
):
    """Keep the poses at key frames and fill between again (:func:`~motionsphere.edit.keyframes.rekey`)."""
    out = rekey(motion, key_frames, intermediate=intermediate, rotation=rotation, root=root, easing=easing)
    return out, None


def _reach_options(
    fn: Callable[..., Any], options: dict[str, Any], limits: Limits, model: Humanoid | None
) -> dict[str, Any]:
    """IK keyword options: a session records ``limits`` as 'humanoid' or None (no limits)."""
    if limits != "humanoid" and limits is not None:
        raise MotionValueError(f"reach takes limits 'humanoid' or None, got {limits!r}")
    kw = {**options, "limits": limits}
    if model is not None and "model" in _signature(fn).parameters:
        kw.setdefault("model", model)
    return kw


def _without_props(options: dict[str, Any]) -> dict[str, Any]:
    """IK options less ``props`` (which the constrained reach takes, not the IK)."""
    return {k: v for k, v in options.items() if k != "props"}


def _signature(fn: Callable[..., Any]) -> inspect.Signature:
    """``inspect.signature(fn)``, worked out once per (hashable) function: operations run often."""
    try:
        return _cached_signature(fn)
    except TypeError:  # an unhashable callable
        return inspect.signature(fn)


@memoized(128)
def _cached_signature(fn: Callable[..., Any]) -> inspect.Signature:
    return inspect.signature(fn)


def _check_params(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
    """MotionValueError unless ``fn`` takes these arguments."""
    try:
        _signature(fn).bind(*args, **kwargs)
    except TypeError as e:
        raise MotionValueError(f"{fn.__name__}: {e}") from None


def _trim(motion, *, start=0, stop=None, model=None):
    """Keep frames ``[start, stop)`` (:func:`~motionsphere.edit.ops.trim`)."""
    return ops.trim(motion, start, stop), None


def _remove_frames(motion, *, start, stop=None, model=None):
    """Remove frames ``[start, stop)`` (:func:`~motionsphere.edit.ops.remove_frames`)."""
    return ops.remove_frames(motion, start, stop), None


def _insert_frames(motion, *, at, chunk, start=None, stop=None, model=None, sources=None):
    """Insert the frames ``[start, stop)`` of the motion ``chunk`` (a reference) before frame ``at``."""
    other = sources_or_default(sources).resolve(chunk, motion, what="chunk")
    if start is not None or stop is not None:
        other = ops.trim(other, start, stop)
    return ops.insert_frames(motion, at, other), None


def _join(motion, *, other, blend_frames=0, align="position_heading", start=None, stop=None, model=None,
          sources=None):  # fmt: skip
    """Append the motion ``other`` (a reference; optionally its frames ``[start, stop)``), aligned and
    blended at the seam (:func:`~motionsphere.edit.ops.join`)."""
    second = sources_or_default(sources).resolve(other, motion, what="other")
    if start is not None or stop is not None:
        second = ops.trim(second, start, stop)
    return ops.join(motion, second, blend_frames=blend_frames, align=align), None


def _duplicate(motion, *, start, stop=None, times=1, pingpong=False, model=None):
    """Repeat a pose or a chunk (:func:`~motionsphere.edit.ops.duplicate`)."""
    return ops.duplicate(motion, start, stop, times=times, pingpong=pingpong), None


def _resample(motion, *, num_frames=None, speed=None, fps=None, model=None):
    """Change the speed or frame rate (:func:`~motionsphere.edit.ops.resample`)."""
    return ops.resample(motion, num_frames, speed=speed, fps=fps), None


def _mirror(motion, *, plane="world", pairs=None, model=None):
    """Mirror the whole body across the sagittal plane (:func:`~motionsphere.edit.ops.mirror`)."""
    return ops.mirror(motion, plane=plane, pairs=pairs), None


def _mirror_limb(motion, *, limb, frames=None, shift=0, pairs=None, model=None):
    """Copy a limb's motion, mirrored, onto the opposite limb (:func:`~motionsphere.edit.ops.mirror_limb`)."""
    return ops.mirror_limb(motion, limb, frames=frames, shift=shift, pairs=pairs), None


def _blend(motion, *, other, weight=0.5, joints=None, match_length=False, model=None, sources=None):
    """Blend with the motion ``other`` (a reference) by weight and segment mask
    (:func:`~motionsphere.edit.ops.blend`)."""
    second = sources_or_default(sources).resolve(other, motion, what="other")
    return ops.blend(motion, second, weight, joints=joints, match_length=match_length), None


def _reverse(motion, *, model=None):
    """Play the motion backwards (:func:`~motionsphere.edit.ops.reverse`)."""
    return ops.reverse(motion), None


def _project_limits(
    motion, *, joints=None, frames=None, falloff_frames=0, falloff="smooth", limits="humanoid", model=None
):
    """Bring joints inside their limits on some frames, the correction fading out over
    ``falloff_frames`` (:func:`~motionsphere.edit.repair.project_limits`): a declared, local repair."""
    kw = {"frames": frames, "falloff_frames": falloff_frames, "falloff": falloff, "limits": limits}
    return project_limits(motion, joints, model=model, **kw), None


def _fixed_feet(motion, *, step, model=None, sources=None):
    """Run one recorded step (``{"op", "params"}``) in fixed-foot mode: afterwards both feet are
    pinned where they were before it, on every frame, by two-bone IK."""
    from ..kinematics.ik import fixed_feet

    if not isinstance(step, Mapping) or set(step) - {"op", "params"} or "op" not in step:
        raise MotionValueError(f'fixed_feet: step must be {{"op": name, "params": {{...}}}}, got {step!r}')
    inner = operation_named(step["op"])
    edited, info = run_operation(inner, motion, dict(step.get("params", {})), model, sources)
    if edited.num_frames != motion.num_frames:
        raise MotionValueError(
            f"fixed_feet: the step {inner.name!r} changes the frame count; run it free-foot"
        )
    pinned, _ = fixed_feet(edited, motion, model=model)
    return pinned, info


#: The keyword options ``reach`` and ``reach_layer`` forward to :func:`motionsphere.kinematics.ik.reach`
#: (and ``props`` to :mod:`.constrained`).
_REACH_OPTIONS = ("pole", "keep_end_orientation", "soft", "weight", "tol", "props")
#: The IK takes joint limits or none (:func:`_reach_options`).
_REACH_PARAMS = MappingProxyType(
    {"limits": Param("choice", "the joint limits the IK keeps the limb inside", choices=("humanoid", None))}
)
#: ``blend``'s mask takes segment groups too.
_BLEND_PARAMS = MappingProxyType({"joints": BLEND_JOINTS})
#: The parameters the layered operations hand to their FK edit (:func:`_layered`).
_TURN, _SET = ("joint", "dof", "angle"), ("joint", "values")

#: Every operation a session can record, by name (read-only).
OPERATIONS: Mapping[str, Operation] = MappingProxyType(
    {
        op.name: op
        for op in (
            Operation("rotate_joint", _rotate_joint, "pose", "joint"),
            Operation("set_dofs", _set_dofs, "pose", "joint"),
            Operation("move_root", _move_root, "pose", "root"),
            Operation("displace", _displace, "pose", "pose"),
            Operation("rotate_joint_layer", _rotate_joint_layer, "pose", "joint", _TURN, needs=_TURN),
            Operation("set_dofs_layer", _set_dofs_layer, "pose", "joint", _SET, needs=_SET),
            Operation("reach", _reach, "pose", "chain", _REACH_OPTIONS, own_params=_REACH_PARAMS),
            Operation("reach_layer", _reach_layer, "pose", "chain", _REACH_OPTIONS, own_params=_REACH_PARAMS),
            Operation("layer", _layer, "pose", "pose"),
            Operation("rekey", _rekey, "pose", "pose", own_params=MappingProxyType({"root": REKEY_ROOT})),
            Operation("trim", _trim, "timeline", "frames"),
            Operation("remove_frames", _remove_frames, "timeline", "frames"),
            Operation("insert_frames", _insert_frames, "timeline", "frames"),
            Operation("join", _join, "timeline", "frames"),
            Operation("duplicate", _duplicate, "timeline", "frames"),
            Operation("resample", _resample, "timeline", "frames"),
            Operation("mirror", _mirror, "whole", "all"),
            Operation("mirror_limb", _mirror_limb, "whole", "limb"),
            Operation("blend", _blend, "whole", "joints", own_params=_BLEND_PARAMS),
            Operation("reverse", _reverse, "timeline", "frames"),
            Operation("project_limits", _project_limits, "repair", "joints"),
            Operation("fixed_feet", _fixed_feet, "mode", "step"),
        )
    }
)


def operation_named(name: Any) -> Operation:
    try:
        return OPERATIONS[name]
    except (KeyError, TypeError):
        raise MotionValueError(f"unknown operation {name!r}; valid: {', '.join(OPERATIONS)}") from None


def run_operation(
    op: Operation,
    motion: Motion,
    params: Mapping[str, Any],
    model: Humanoid | None,
    sources: MotionSources | None = None,
) -> tuple[Motion, Any]:
    if "sources" in params:
        raise MotionValueError(f"operation {op.name!r}: 'sources' is not a parameter")
    extra = {"sources": sources} if "sources" in _signature(op.fn).parameters else {}
    try:
        _signature(op.fn).bind(motion, model=model, **params, **extra)
    except TypeError:
        given = sorted(set(params) - set(op.parameters)) if "options" not in op.parameters else []
        sig = _signature(op.fn).parameters
        need = [n for n, p in sig.items() if p.default is p.empty and p.kind is p.KEYWORD_ONLY]
        missing = [n for n in need if n not in params]
        what = (
            f"unknown parameter(s) {', '.join(given)}"
            if given
            else f"missing parameter(s) {', '.join(missing)}"
        )
        raise MotionValueError(
            f"operation {op.name!r}: {what}; it takes {', '.join(op.parameters)}"
        ) from None
    out = op.fn(motion, model=model, **params, **extra)
    if not (isinstance(out, tuple) and len(out) == 2 and isinstance(out[0], Motion)):
        raise MotionValueError(f"operation {op.name!r} did not return (Motion, info)")  # pragma: no cover
    return out
