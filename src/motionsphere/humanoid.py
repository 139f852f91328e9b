"""The humanoid model: 14 segments (optional head), 18 DoF, scaled from a height.

The DoF axes, joint limits, anthropometric tables and capsule radii live in a readable TOML file
shipped with the package (``motionsphere/data/humanoid.toml``); copy it, change it, and pass it as
``humanoid(config=path)``.

Rest pose: attention (arms hanging), facing +X, Y to the left, Z up; every joint's rest frame is
parallel to the world, so a joint's global rotation is its rotation from the rest pose.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._cache import memoized
from .errors import FormatError, InvalidJointName, MotionValueError, NotOnHumanoid
from .motion import Motion
from .rotations import quat_exp, quat_log, quat_multiply, swing_twist, twist_angle
from .skeleton import Skeleton, frozen_array

if TYPE_CHECKING:
    from pathlib import Path

    from numpy.typing import ArrayLike, NDArray

__all__ = ["SEGMENTS", "Capsule", "Humanoid", "JointSpec", "humanoid", "humanoid_of"]

#: The 14 segments in topological order; ``head`` (optional) comes last.
SEGMENTS: tuple[str, ...] = (
    "pelvis",
    "chest",
    "r_upper_arm",
    "r_lower_arm",
    "r_hand",
    "l_upper_arm",
    "l_lower_arm",
    "l_hand",
    "r_upper_leg",
    "r_lower_leg",
    "r_foot",
    "l_upper_leg",
    "l_lower_leg",
    "l_foot",
)
_PARENTS = {
    "pelvis": None,
    "chest": "pelvis",
    "r_upper_arm": "chest",
    "r_lower_arm": "r_upper_arm",
    "r_hand": "r_lower_arm",
    "l_upper_arm": "chest",
    "l_lower_arm": "l_upper_arm",
    "l_hand": "l_lower_arm",
    "r_upper_leg": "pelvis",
    "r_lower_leg": "r_upper_leg",
    "r_foot": "r_lower_leg",
    "l_upper_leg": "pelvis",
    "l_lower_leg": "l_upper_leg",
    "l_foot": "l_lower_leg",
    "head": "chest",
}
VARIANTS = ("male", "female", "skeletal")


@dataclass(frozen=True, eq=False)
class JointSpec:
    """Degrees of freedom and limits of one joint (the joint at the proximal end of a segment).

    Attributes
    ----------
    name : str
        The segment the joint moves.
    bone_axis : ndarray, shape (3,)
        Unit direction of the segment at rest, in its parent's frame (the twist axis).
    dof : tuple of str
        Names of the free axes, e.g. ``("flexion", "abduction", "rotation")``; empty = rigid.
    axes : ndarray, shape (len(dof), 3)
        Unit rotation axis of each DoF in the parent's frame; positive = the named motion.
    limits : ndarray, shape (len(dof), 2)
        ``[min, max]`` of each DoF [rad].
    free : bool
        The root: unrestricted rotation and translation.
    """

    name: str
    bone_axis: NDArray[np.float64]
    dof: tuple[str, ...]
    axes: NDArray[np.float64]
    limits: NDArray[np.float64]
    free: bool = False

    @property
    def kind(self) -> str:
        """``"free"``, ``"fixed"``, ``"hinge"`` (1 DoF), ``"swing"`` (2 swing DoF) or ``"ball"``."""
        if self.free:
            return "free"
        if not self.dof:
            return "fixed"
        if len(self.dof) == 1:
            return "hinge"
        return "ball" if self._twist_index is not None else "swing"

    @cached_property
    def _twist_index(self) -> int | None:
        for i, a in enumerate(self.axes):
            if abs(abs(float(a @ self.bone_axis)) - 1.0) < 1e-9:
                return i
        return None

    def rotation(self, values: ArrayLike) -> NDArray[np.float64]:
        """Local rotations (..., 4) from DoF values (..., len(dof)) [rad].

        Hinges turn about their axis; other joints are swing ⊗ twist, the swing being the single
        rotation ``exp(Σ value·axis)`` over the swing DoF and the twist a turn about the bone.
        """
        v = np.asarray(values, dtype=np.float64)
        if v.shape[-1:] != (len(self.dof),):
            raise MotionValueError(
                f"joint {self.name!r} has {len(self.dof)} DoF {self.dof}, got values of shape {v.shape}"
            )
        if self.kind == "fixed":
            return np.broadcast_to(np.array([1.0, 0, 0, 0]), v.shape[:-1] + (4,)).copy()
        t = self._twist_index
        swing_ids = [i for i in range(len(self.dof)) if i != t]
        swing = quat_exp(v[..., swing_ids] @ self.axes[swing_ids])
        if t is None:
            return swing
        return quat_multiply(swing, quat_exp(v[..., t : t + 1] * self.axes[t]))

    def values(self, rotations: ArrayLike) -> NDArray[np.float64]:
        """DoF values (..., len(dof)) [rad] of local rotations (..., 4); the inverse of :meth:`rotation`.

        Motion outside the DoF (a sideways knee) is dropped: ``rotation(values(q))`` is the
        nearest rotation the DoF can express only for rotations inside them.
        """
        q = np.asarray(rotations, dtype=np.float64)
        out = np.zeros(q.shape[:-1] + (len(self.dof),))
        if self.kind == "fixed":
            return out
        if self.kind == "hinge":  # the nearest rotation about the axis, as the joint limits take it
            out[..., 0] = twist_angle(q, self.axes[0])
            return out
        t = self._twist_index
        if t is None:
            swing, _ = swing_twist(q, self.bone_axis)
        else:
            swing, twist = swing_twist(q, self.bone_axis)
            out[..., t] = twist_angle(twist, self.axes[t])
        rotvec = quat_log(swing)
        for i in range(len(self.dof)):
            if i != t:
                out[..., i] = rotvec @ self.axes[i]
        return out


@dataclass(frozen=True)
class Capsule:
    """A segment's collision capsule, in the segment's own (joint) frame [m]."""

    segment: str
    radius: float
    start: tuple[float, float, float]
    end: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Humanoid:
    """The humanoid: its skeleton, per-joint DoF and limits, and collision capsules.

    Build one with :func:`humanoid`.
    """

    variant: str
    height: float
    skeleton: Skeleton
    joints: tuple[JointSpec, ...]
    capsules: tuple[Capsule, ...]
    config: str
    anatomy: tuple[JointSpec, ...] = ()

    def __post_init__(self) -> None:
        if not self.anatomy:  # no anatomical ranges given: validation uses the editing limits
            object.__setattr__(self, "anatomy", self.joints)

    @property
    def segment_names(self) -> tuple[str, ...]:
        return self.skeleton.names

    @property
    def num_dof(self) -> int:
        """Degrees of freedom of the joints, the root's six not counted (18 by default)."""
        return sum(len(j.dof) for j in self.joints if not j.free)

    def joint(self, name: str) -> JointSpec:
        """The DoF and limits of one segment's joint (the editing model)."""
        return self.joints[self.skeleton.index(name)]

    def anatomical_joint(self, name: str) -> JointSpec:
        """The anatomical range of motion of one segment's joint, which validation judges against
        (``[anatomy.X]`` in the config; the editing joint where the config gives none)."""
        return self.anatomy[self.skeleton.index(name)]

    def capsule(self, name: str) -> Capsule:
        return self.capsules[self.skeleton.index(name)]

    @property
    def rest_root_position(self) -> NDArray[np.float64]:
        """Pelvis (mid-hip) position at rest, feet on the ground [m]."""
        return self.skeleton.offsets[0].copy()

    def pose(self, dofs: Mapping[str, Mapping[str, float]], *, degrees: bool = True) -> NDArray[np.float64]:
        """Local rotations (J, 4) of a pose given by DoF values, e.g.
        ``{"r_lower_arm": {"flexion": 90}, "pelvis": {"yaw": 20}}``.

        Segments not named stay at rest. The pelvis (free) takes ``roll``/``pitch``/``yaw`` about
        the world X/Y/Z axes, applied in that order (yaw last). Values are degrees unless
        ``degrees=False``. Limits are not enforced here.
        """
        scale = np.pi / 180.0 if degrees else 1.0
        out = np.tile(np.array([1.0, 0, 0, 0]), (self.skeleton.num_joints, 1))
        for name, values in dofs.items():
            spec = self.joint(name)
            if spec.free:
                unknown = set(values) - {"roll", "pitch", "yaw"}
                if unknown:
                    raise MotionValueError(f"the pelvis takes roll, pitch, yaw; got {sorted(unknown)}")
                q = np.array([1.0, 0, 0, 0])
                for key, axis in (("roll", (1, 0, 0)), ("pitch", (0, 1, 0)), ("yaw", (0, 0, 1))):
                    q = quat_multiply(quat_exp(np.multiply(axis, values.get(key, 0.0) * scale)), q)
                out[self.skeleton.index(name)] = q
                continue
            unknown = set(values) - set(spec.dof)
            if unknown:
                raise InvalidJointName(sorted(unknown)[0], spec.dof or ("(none: rigid)",), f"DoF of {name}")
            v = np.array([values.get(d, 0.0) * scale for d in spec.dof])
            out[self.skeleton.index(name)] = spec.rotation(v)
        return out

    def rest_motion(self, num_frames: int = 1, fps: float = 60.0) -> Motion:
        """The attention pose held for ``num_frames`` frames."""
        rot = np.tile(np.array([1.0, 0, 0, 0]), (num_frames, self.skeleton.num_joints, 1))
        root = np.tile(self.rest_root_position, (num_frames, 1))
        return self.motion(root, rot, fps)

    def motion(self, root_positions: ArrayLike, local_rotations: ArrayLike, fps: float) -> Motion:
        """A Motion on this humanoid's skeleton, tagged with its variant and height."""
        return Motion(
            self.skeleton,
            fps,
            root_positions,
            local_rotations,
            metadata={"humanoid": {"variant": self.variant, "height": self.height}},
        )

    def __repr__(self) -> str:
        return (
            f"Humanoid({self.variant}, {self.height:.3f} m, {self.skeleton.num_joints} segments, "
            f"{self.num_dof} DoF)"
        )


@memoized(16)
def _read_config(path: str) -> dict:
    import tomllib  # imported when a config is first read (not by ``import motionsphere``)
    from importlib import resources

    try:
        if path == "":
            text = resources.files("motionsphere.data").joinpath("humanoid.toml").read_text("utf-8")
        else:
            from pathlib import Path

            text = Path(path).read_text("utf-8")
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"at line (\d+)", str(e))  # Python < 3.14 has no e.lineno
        line = int(m[1]) if m else None
        raise FormatError(f"not valid TOML: {e}", path=path or "humanoid.toml", line=line) from None
    except OSError as e:
        raise FormatError(f"cannot read humanoid config: {e.strerror}", path=path) from None


def humanoid(
    variant: str = "male",
    height: float = 1.75,
    *,
    head: bool = False,
    config: str | Path | None = None,
) -> Humanoid:
    """Build the humanoid for a body variant and height.

    Parameters
    ----------
    variant : {"male", "female", "skeletal"}
        Proportions (de Leva 1996 male or female) and capsule radii; "skeletal" is male
        proportions with thin bones.
    height : float
        Stature [m]; the rest pose is exactly this tall (with the head; without it, the top of the
        chest is at the same place).
    head : bool
        Add the optional ``head`` segment (rigid on the chest unless the config frees it).
    config : path, optional
        A humanoid TOML file (a changed copy of the shipped ``humanoid.toml``).
    """
    if variant not in VARIANTS:
        raise MotionValueError(f"unknown humanoid variant {variant!r}; valid: {', '.join(VARIANTS)}")
    try:
        height = float(height)
    except (TypeError, ValueError):
        raise MotionValueError(f"height must be a number [m], got {height!r}") from None
    if not np.isfinite(height) or not 0.3 <= height <= 3.0:
        raise MotionValueError(f"height must be between 0.3 and 3.0 m, got {height!r}")
    return _cached_humanoid(variant, height, bool(head), "" if config is None else str(config))


def humanoid_of(motion: Motion, model: Humanoid | None = None) -> Humanoid:
    """The humanoid a motion is on: ``model`` if given, else the one ``motion.metadata["humanoid"]``
    names (``{"variant", "height"}``, written by ``to_humanoid`` and every motion the toolkit makes;
    without it, the default male of 1.75 m), with a head if the motion has one.

    This is the one place that decides it: editing, IK, collisions, metrics and the Motion-Sphere
    all ask here, and get the same (cached, immutable) Humanoid.

    Raises
    ------
    MotionValueError
        ``motion`` is not a Motion, ``model`` not a Humanoid, or the metadata names no humanoid
        (an unknown variant, a height that is not a stature in metres).
    NotOnHumanoid
        The motion's joints are not the humanoid's segments (map it first with ``to_humanoid``);
        a ``SkeletonMismatch`` and a ``MotionValueError``.
    """
    if not isinstance(motion, Motion):
        raise MotionValueError(f"expected a Motion, got {type(motion).__name__}")
    if model is None:
        meta = motion.metadata.get("humanoid") or {}
        if not isinstance(meta, Mapping):
            raise MotionValueError(f"metadata['humanoid'] must be {{'variant', 'height'}}, got {meta!r}")
        try:
            head = "head" in motion.skeleton
            model = humanoid(meta.get("variant", "male"), meta.get("height", 1.75), head=head)
        except MotionValueError as e:
            raise MotionValueError(f"metadata['humanoid'] names no humanoid: {e}") from None
    elif not isinstance(model, Humanoid):
        raise MotionValueError(f"model must be a Humanoid, got {type(model).__name__}")
    if not model.skeleton.same_hierarchy(motion.skeleton):
        raise NotOnHumanoid(
            f"the motion's joints ({', '.join(motion.skeleton.names[:4])}, ...) are not the humanoid's "
            f"segments ({', '.join(model.skeleton.names[:4])}, ...); map it first with "
            "motionsphere.to_humanoid(motion), or pass model="
        )
    return model


@memoized(64)
def _cached_humanoid(variant: str, height: float, head: bool, cfg_path: str) -> Humanoid:
    """The humanoid of checked arguments, built once per process (a Humanoid is immutable).

    Keyed like :func:`_read_config`, which reads a config file once per process too.
    """
    cfg = _read_config(cfg_path)
    where = cfg_path or "humanoid.toml"
    try:
        joints, anatomy = _joint_specs(cfg_path, head), _anatomy_specs(cfg_path, head)
        return _build(cfg, variant, height, head, where, joints, anatomy)
    except KeyError as e:
        raise FormatError(f"missing entry {e.args[0]!r}", path=where) from None


@memoized(8)
def _joint_specs(cfg_path: str, head: bool) -> tuple[JointSpec, ...]:
    """The JointSpecs of a config (they do not depend on the variant or height), in segment order.

    Shared by every humanoid of that config, so caches keyed on ``Humanoid.joints`` (the joint
    limits) serve all body sizes.
    """
    where = cfg_path or "humanoid.toml"
    try:
        joints = _read_config(cfg_path)["joints"]
    except KeyError as e:
        raise FormatError(f"missing entry {e.args[0]!r}", path=where) from None
    names = SEGMENTS + (("head",) if head else ())
    return tuple(_joint_spec(joints, n, where) for n in names)


@memoized(8)
def _anatomy_specs(cfg_path: str, head: bool) -> tuple[JointSpec, ...]:
    """The anatomical JointSpecs of a config (``[anatomy.X]``, each joint's ``bone_axis`` from its
    ``[joints.X]``), in segment order; the editing spec of a joint without an anatomy table, the free
    root as it is. Shared by every humanoid of the config, like :func:`_joint_specs`."""
    where = cfg_path or "humanoid.toml"
    cfg = _read_config(cfg_path)
    anatomy = cfg.get("anatomy", {})
    editing = _joint_specs(cfg_path, head)
    out = []
    for spec in editing:
        table = anatomy.get(spec.name)
        if table is None or spec.free:
            out.append(spec)
            continue
        merged = {"bone_axis": cfg["joints"][spec.name].get("bone_axis", (0, 0, -1)), **table}
        try:
            out.append(_joint_spec({spec.name: merged}, spec.name, where))
        except FormatError as e:
            raise FormatError(str(e.reason).replace(f"joints.{spec.name}", f"anatomy.{spec.name}"),
                              path=where, field=f"anatomy.{spec.name}") from None  # fmt: skip
    return tuple(out)


def _build(
    cfg: dict,
    variant: str,
    height: float,
    head: bool,
    where: str,
    joints: tuple[JointSpec, ...],
    anatomy: tuple[JointSpec, ...] = (),
) -> Humanoid:
    anthro = cfg["anthropometry"][variant]
    if "like" in anthro:
        anthro = cfg["anthropometry"][anthro["like"]]
    radii = cfg["radii"][variant]
    stature = float(anthro["stature"])

    def mm(key: str) -> float:  # a length in mm, or a fraction of stature
        v = float(anthro[key])
        return v * stature if v < 1.0 else v

    chain = sum(mm(k) for k in ("ankle_height", "shank", "thigh", "lower_trunk", "middle_trunk"))
    chain += mm("upper_trunk") + mm("head")
    s = height / chain  # metres per table millimetre
    L = {k: mm(k) * s for k in anthro if k not in ("source", "stature")}
    chest_len = L["middle_trunk"] + L["upper_trunk"]
    hip_z = L["ankle_height"] + L["shank"] + L["thigh"]
    sw, hw = L["shoulder_width"] / 2, L["hip_width"] / 2
    toe = 0.75 * L["foot"]

    offsets = {
        "pelvis": (0, 0, hip_z),
        "chest": (0, 0, L["lower_trunk"]),
        "r_upper_arm": (0, -sw, chest_len - L["shoulder_drop"]),
        "r_lower_arm": (0, 0, -L["upper_arm"]),
        "r_hand": (0, 0, -L["forearm"]),
        "l_upper_arm": (0, sw, chest_len - L["shoulder_drop"]),
        "l_lower_arm": (0, 0, -L["upper_arm"]),
        "l_hand": (0, 0, -L["forearm"]),
        "r_upper_leg": (0, -hw, 0),
        "r_lower_leg": (0, 0, -L["thigh"]),
        "r_foot": (0, 0, -L["shank"]),
        "l_upper_leg": (0, hw, 0),
        "l_lower_leg": (0, 0, -L["thigh"]),
        "l_foot": (0, 0, -L["shank"]),
        "head": (0, 0, chest_len),
    }
    tips = {
        "r_hand": (0, 0, -L["hand"]),
        "l_hand": (0, 0, -L["hand"]),
        "r_foot": (toe, 0, -L["ankle_height"]),
        "l_foot": (toe, 0, -L["ankle_height"]),
    }
    if head:
        tips["head"] = (0, 0, L["head"])
    else:
        tips["chest"] = (0, 0, chest_len)
    names = SEGMENTS + (("head",) if head else ())
    index = {n: i for i, n in enumerate(names)}
    parents = [-1 if _PARENTS[n] is None else index[_PARENTS[n]] for n in names]
    tip_joints = [index[n] for n in names if n in tips]
    skeleton = Skeleton(
        names,
        np.array(parents),
        np.array([offsets[n] for n in names], dtype=float),
        np.array(tip_joints, dtype=np.int64),
        np.array([tips[names[i]] for i in tip_joints], dtype=float).reshape(-1, 3),
    )

    def bone(n: str) -> tuple[float, float, float]:
        kids = [c for c in names if _PARENTS[c] == n and c != "head"]
        if n in tips:
            return tips[n]
        return offsets[kids[0]]

    capsules = []
    for n in names:
        key = n[2:] if n[:2] in ("r_", "l_") else n
        r = float(radii[key]) * height
        if n == "pelvis":
            a, b = (0, -hw, 0.4 * L["lower_trunk"]), (0, hw, 0.4 * L["lower_trunk"])
        elif n == "chest":
            a, b = (0, 0, min(r, chest_len / 2)), (0, 0, max(chest_len - 0.5 * r, min(r, chest_len / 2)))
        elif n == "head":
            a, b = (0, 0, 0.45 * L["head"]), (0, 0, max(0.45 * L["head"], L["head"] - r))
        elif n.endswith("foot"):
            z = -L["ankle_height"] + r
            a, b = (-0.25 * L["foot"] + r, 0, z), (toe - r, 0, z)
        else:
            a, b = (0.0, 0.0, 0.0), bone(n)
        capsules.append(
            Capsule(n, r, tuple(float(x) for x in a), tuple(float(x) for x in b))  # type: ignore[arg-type]
        )
    return Humanoid(variant, height, skeleton, joints, tuple(capsules), where, anatomy)


def _joint_spec(joints: dict, name: str, where: str) -> JointSpec:
    j = joints.get(name)
    if j is None:
        raise FormatError(f"no [joints.{name}] section", path=where, field=name)
    if j.get("free", False):
        return JointSpec(name, frozen_array([0.0, 0.0, 1.0]), (), frozen_array(np.zeros((0, 3))),
                         frozen_array(np.zeros((0, 2))), free=True)  # fmt: skip
    bone_axis = np.asarray(j.get("bone_axis", (0, 0, -1)), dtype=float)
    if bone_axis.shape != (3,) or np.linalg.norm(bone_axis) < 1e-9:
        raise FormatError("bone_axis must be a non-zero 3-vector", path=where, field=f"joints.{name}")
    dof = tuple(j.get("dof", ()))
    axes, limits = [], []
    for d in dof:
        try:
            axis = np.asarray(j["axes"][d], dtype=float)
            lo, hi = (float(x) for x in j["limits"][d])
        except (KeyError, TypeError, ValueError):
            raise FormatError(
                f"DoF {d!r} needs axes.{d} = [x, y, z] and limits.{d} = [min, max]",
                path=where,
                field=f"joints.{name}",
            ) from None
        if axis.shape != (3,) or np.linalg.norm(axis) < 1e-9:
            raise FormatError(f"axes.{d} must be a non-zero 3-vector", path=where, field=f"joints.{name}")
        if not lo <= hi:
            raise FormatError(f"limits.{d} has min > max: [{lo}, {hi}]", path=where, field=f"joints.{name}")
        axes.append(axis / np.linalg.norm(axis))
        limits.append(np.radians([lo, hi]))
    unit_bone = bone_axis / np.linalg.norm(bone_axis)
    swing = [a for a in axes if abs(abs(a @ unit_bone) - 1.0) > 1e-9]
    if len(dof) > 1 and (
        any(abs(a @ unit_bone) > 1e-9 for a in swing) or (len(swing) == 2 and abs(swing[0] @ swing[1]) > 1e-9)
    ):
        raise FormatError(
            "swing axes must be perpendicular to the bone axis and to each other (a twist axis must be "
            "the bone axis)",
            path=where,
            field=f"joints.{name}",
        )
    return JointSpec(
        name,
        frozen_array(bone_axis / np.linalg.norm(bone_axis)),
        dof,
        frozen_array(np.reshape(axes, (-1, 3))),
        frozen_array(np.reshape(limits, (-1, 2))),
    )
