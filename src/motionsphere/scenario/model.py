"""Scenario files: YAML validated into frozen, typed values.

A scenario names the motion to edit (a file or a library entry), the humanoid, the props, a list
of edit steps and the outputs (see ``docs/scenarios.md`` for the whole format). Loading is safe
(``yaml.SafeLoader``), unknown keys are errors, and every error names the file, the line and the
field (``scenario.yaml:14: steps[2].resample.speed: ...``).

Overrides
---------
:func:`load_scenario` (``overrides=``) and :meth:`Scenario.with_overrides` change values by
*dotted path* and return a new, validated Scenario; the file is not touched::

    load_scenario("hook.yaml", overrides={
        "props.target.center": [0.55, -0.25, 1.40],   # a list item by its id ...
        "props.0.radius": 0.06,                        # ... or by its index
        "steps.2.speed": "fast",                       # a step's parameter (by step index)
        "humanoid.height": 1.62,
        "motion": "right-arm/RSS_UM03.txt",
    })

A path is a dot-separated list of keys; list items are addressed by index or, for props and
named entries, by ``id``. For a step (``{op: {params}}``) the path goes straight into its
parameters: ``steps.<i>.<param>``; ``steps.<i>.op`` replaces the operation. A path whose last key
does not exist yet adds it (so a step parameter can be set that the file leaves at its default);
a path through keys that do not exist is an error.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..errors import FormatError, MotionError
from .yamlio import LineDict, LineList, read_yaml, yaml_text

__all__ = [
    "FORMAT",
    "SCENARIO_STEPS",
    "HumanoidSpec",
    "MotionSpec",
    "Output",
    "Scenario",
    "ScenarioError",
    "Step",
    "TouchCheck",
    "WAIVABLE",
    "load_scenario",
    "parse_scenario",
]

FORMAT = "motionsphere-scenario"
VERSION = 1

#: Step kinds the scenario runner adds to the session operations (see ``docs/scenarios.md``):
#: ``reach`` with a ``target`` (a prop id or a point), ``keyframe`` (DoF values at a frame),
#: ``constraints`` (which props later steps respect) and ``feet`` (fixed- or free-foot mode).
SCENARIO_STEPS: tuple[str, ...] = ("reach", "keyframe", "constraints", "feet")

_TOP = {
    "format": "file format tag, 'motionsphere-scenario'",
    "version": "format version (1)",
    "scenario": "the scenario's name",
    "description": "free text",
    "humanoid": "{variant, height}",
    "motion": "the motion to edit: a path, library:<id>, or a name from motions",
    "motions": "named unit motions: {name: path | library:<id> | {path|library, fps, start, stop}}",
    "props": "target spheres, bars, boxes, ground: [{kind, id, ...}]",
    "constraints": "{props: all | none | [ids]}",
    "feet": "free | fixed",
    "steps": "the edit steps: [{op: {params}}]",
    "outputs": "files to write: [path | {path, kind}]",
    "checks": "{touch: [{effector, target}], tolerance: metres}",
    "waive": "checks the verdict leaves out, each with its reason: {check: reason}",
}

#: Checks a scenario may waive (``waive: {check: reason}``): its joint-limit check and the
#: Motion-Sphere validation's checks (:data:`motionsphere.sphere.validate.CHECKS`). Touches and bar
#: crossings are what a scenario is about: they cannot be waived.
WAIVABLE: tuple[str, ...] = (
    "limits", "sphere", "twist", "jumps", "ground", "floating", "skating", "self", "props", "bones", "jerk"
)  # fmt: skip
_OUTPUT_KINDS = ("motion", "report", "history", "scenario")
#: Optional mappings an override may create.
_SECTIONS = ("humanoid", "motions", "constraints", "checks", "waive")


class ScenarioError(FormatError):
    """A scenario file (or override) that is not valid: names the file, line and field."""


# --- values ----------------------------------------------------------------------------------------


def _freeze(value: Any) -> Any:
    if isinstance(value, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


def thaw(value: Any) -> Any:
    """Frozen step parameters back as plain dicts and lists (for JSON and YAML)."""
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [thaw(v) for v in value]
    return value


@dataclass(frozen=True)
class HumanoidSpec:
    """The humanoid the scenario runs on (``motionsphere.humanoid(variant, height)``)."""

    variant: str = "male"
    height: float = 1.75


@dataclass(frozen=True)
class MotionSpec:
    """A unit motion: a file path or ``library:<id>``, reader options, and optionally some frames."""

    name: str
    ref: str
    options: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    start: int | None = None
    stop: int | None = None


@dataclass(frozen=True)
class Step:
    """One edit step: an operation name and its parameters (frozen), with its place in the file."""

    op: str
    params: Mapping[str, Any]
    index: int
    line: int | None = None

    def record(self) -> dict[str, Any]:
        """The step as a plain ``{"op", "params"}`` record."""
        return {"op": self.op, "params": thaw(self.params)}


@dataclass(frozen=True)
class Output:
    """A file to write: the edited motion (any writable format), the report, the history or the
    replayable scenario."""

    path: str
    kind: str


@dataclass(frozen=True)
class TouchCheck:
    """An expectation: the effector's segment touches the target prop (gap <= tolerance)."""

    effector: str
    target: str


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (:func:`load_scenario`).

    Attributes
    ----------
    name, description : str
    source : Path or None
        The file it was read from; relative motion paths and outputs are taken from its folder.
    humanoid : HumanoidSpec
    motion : str
        The motion to edit: a name in ``motions``, a path, or ``library:<id>``.
    motions : mapping of str to MotionSpec
    props : tuple of props (``motionsphere.Sphere``, ``Bar``, ``Box``, ``Ground``)
    constraint_props : tuple of str or None
        Ids of the props constrained steps respect at the start (None: all). Constrained steps
        also keep the body out of itself and above the ground.
    feet : {"free", "fixed"}
        Fixed-foot mode at the start.
    steps : tuple of Step
    outputs : tuple of Output
    touch : tuple of TouchCheck
    tolerance : float
        Touch tolerance [m] (default 0.01).
    waived : mapping of str to str
        Checks the verdict leaves out (:data:`WAIVABLE`), each with the reason the file gives;
        the report still shows their results.
    data : mapping
        The validated plain data (what :meth:`with_overrides` edits and :meth:`to_dict` returns).
    """

    name: str
    source: Path | None
    humanoid: HumanoidSpec
    motion: str
    motions: Mapping[str, MotionSpec]
    props: tuple[Any, ...]
    constraint_props: tuple[str, ...] | None
    feet: str
    steps: tuple[Step, ...]
    outputs: tuple[Output, ...]
    touch: tuple[TouchCheck, ...]
    tolerance: float
    description: str = ""
    waived: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    data: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}), repr=False)

    def prop(self, pid: str) -> Any:
        for p in self.props:
            if p.id == pid:
                return p
        raise MotionError(f"scenario {self.name!r} has no prop {pid!r}; props: {[p.id for p in self.props]}")

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain data (the file's content after validation and overrides)."""
        return thaw(self.data)

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A new Scenario with values changed by dotted path (see the module docstring), validated."""
        data = copy.deepcopy(thaw(self.data))
        for key, value in dict(overrides).items():
            _override(data, key, value, self.source)
        return parse_scenario(data, source=self.source)

    def to_yaml(self) -> str:
        return yaml_text(self.to_dict())

    def save(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the scenario as YAML (atomically)."""
        from ..io.registry import atomic_write

        return atomic_write(path, self.to_yaml(), overwrite=overwrite)

    def __repr__(self) -> str:
        n, p = len(self.steps), len(self.props)
        return f"Scenario({self.name!r}, {n} steps, {p} props, motion {self.motion!r})"


# --- overrides -----------------------------------------------------------------------------------------


def _override(data: dict[str, Any], key: str, value: Any, source: Path | None) -> None:
    if not isinstance(key, str) or not key:
        raise ScenarioError(f"an override key must be a dotted path, got {key!r}", path=source)
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[: i + 1])
        if isinstance(node, list):
            idx = _list_index(node, part)
            if idx is None:
                raise ScenarioError(f"override {key!r}: no item {part!r} in {where}", path=source, field=key)
            if parts[0] == "steps" and i == 1 and not last:
                node = _step_params(node, idx, source, key)
                continue
            if last:
                node[idx] = value
                return
            node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = value
                return
            if part not in node and i == 0 and part in _SECTIONS:
                node[part] = {}  # an optional section the file leaves out
            if part not in node:
                raise ScenarioError(f"override {key!r}: {where} does not exist", path=source, field=key)
            node = node[part]
        else:
            raise ScenarioError(
                f"override {key!r}: {'.'.join(parts[:i])} is not a mapping or list", path=source
            )


def _list_index(items: list[Any], part: str) -> int | None:
    if part.lstrip("-").isdigit():
        idx = int(part)
        return idx if -len(items) <= idx < len(items) else None
    for i, item in enumerate(items):
        if isinstance(item, dict) and item.get("id") == part:
            return i
    return None


def _step_params(steps: list[Any], idx: int, source: Path | None, key: str) -> dict[str, Any]:
    """The parameter mapping of step ``idx`` (created when the step has none)."""
    step = steps[idx]
    if isinstance(step, dict) and "op" in step:
        if step.get("params") is None:
            step["params"] = {}
        return _StepView(step, None)
    if isinstance(step, dict) and len(step) == 1:
        (op,) = step
        if step[op] is None:
            step[op] = {}
        if isinstance(step[op], dict):
            return _StepView(step, op)
    raise ScenarioError(f"override {key!r}: step {idx} has no parameters to set", path=source, field=key)


class _StepView(dict):
    """A step's parameters, as a mapping in which the key ``op`` is the operation's name."""

    def __init__(self, step: dict[str, Any], op: str | None) -> None:
        super().__init__()
        self.step, self.op = step, op  # op None: the {op, params} form

    @property
    def _params(self) -> dict[str, Any]:
        return self.step["params"] if self.op is None else self.step[self.op]

    def __contains__(self, key: object) -> bool:
        return key == "op" or key in self._params

    def __getitem__(self, key: str) -> Any:
        if key == "op":
            return self.step["op"] if self.op is None else self.op
        return self._params[key]

    def __setitem__(self, key: str, value: Any) -> None:
        if key != "op":
            self._params[key] = value
        elif self.op is None:
            self.step["op"] = value
        else:
            self.step[value] = self.step.pop(self.op)
            self.op = value


# --- parsing -------------------------------------------------------------------------------------------


class _Where:
    """The file and a field path, to locate errors."""

    def __init__(self, source: Path | None) -> None:
        self.source = source

    def error(
        self, reason: str, node: Any = None, key: Any = None, fieldname: str | None = None
    ) -> ScenarioError:
        line = None
        if key is not None and isinstance(node, LineDict):
            line = node.lines.get(key)
        elif (
            key is not None and isinstance(node, LineList) and isinstance(key, int) and key < len(node.lines)
        ):
            line = node.lines[key]
        elif isinstance(node, LineDict | LineList):
            line = node.line
        return ScenarioError(reason, path=self.source, line=line, field=fieldname)


def _yaml_kind(value: Any) -> str:
    """What a YAML value is, in YAML's words."""
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, str):
        return "text"
    if isinstance(value, bool):
        return "true/false"
    if value is None:
        return "nothing (null)"
    return "a number" if isinstance(value, int | float) else type(value).__name__


def _mapping(w: _Where, node: Any, name: str, parent: Any = None, key: Any = None) -> Mapping[str, Any]:
    if node is None:
        return LineDict()
    if not isinstance(node, Mapping):
        raise w.error(f"must be a mapping, got {_yaml_kind(node)}", parent, key, name)
    return node


def _list(w: _Where, node: Mapping[str, Any], key: str, name: str, items: str) -> list[Any]:
    """``node[key]`` as a list (empty when absent or null); ``items`` says what it lists in the error."""
    value = node.get(key) or LineList()
    if not isinstance(value, list):
        raise w.error(f"must be a list of {items}", node, key, name)
    return value


def _known(w: _Where, node: Mapping[str, Any], allowed: Sequence[str], name: str) -> None:
    for k in node:
        if k not in allowed:
            raise w.error(
                f"unknown key {k!r}; valid: {', '.join(allowed)}", node, k, f"{name}.{k}" if name else str(k)
            )


def _string(w: _Where, node: Mapping[str, Any], key: str, name: str, default: Any = ...) -> Any:
    if key not in node:
        if default is ...:
            raise w.error(f"missing {key!r}", node, None, name)
        return default
    v = node[key]
    if not isinstance(v, str) or not v.strip():
        raise w.error(f"must be a non-empty string, got {v!r}", node, key, f"{name}.{key}" if name else key)
    return v


def parse_scenario(data: Any, *, source: str | Path | None = None) -> Scenario:
    """Validate plain scenario data (from :func:`read_yaml` or a dict) into a :class:`Scenario`."""
    src = None if source is None else Path(source)
    w = _Where(src)
    if not isinstance(data, Mapping):
        raise ScenarioError(
            f"a scenario file holds a mapping of {', '.join(_TOP)}; got {_yaml_kind(data)}", path=src
        )
    _known(w, data, tuple(_TOP), "")
    if "format" in data and data["format"] != FORMAT:
        raise w.error(f"format must be {FORMAT!r}, got {data['format']!r}", data, "format", "format")
    if "version" in data and data["version"] != VERSION:
        raise w.error(
            f"this motionsphere reads version {VERSION}, got {data['version']!r}", data, "version", "version"
        )
    name = _string(w, data, "scenario", "", default=None) or (src.stem if src else "scenario")
    description = data.get("description") or ""
    if not isinstance(description, str):
        raise w.error("must be text", data, "description", "description")
    body = _humanoid_spec(w, data)
    motions = _motion_specs(w, data)
    motion = _string(w, data, "motion", "")
    props = _props(w, data)
    ids = [p.id for p in props]

    cnode = _mapping(w, data.get("constraints"), "constraints", data, "constraints")
    _known(w, cnode, ("props",), "constraints")
    cprops = _constraint_props(w, cnode, ids, "constraints")
    feet = data.get("feet", "free")
    if feet not in ("free", "fixed"):
        raise w.error(f"must be free or fixed, got {feet!r}", data, "feet", "feet")

    snode = _list(w, data, "steps", "steps", "steps")
    steps = tuple(_step(w, snode, i, ids) for i in range(len(snode)))
    outputs = _outputs(w, data)
    touch, tol = _checks(w, data, ids)
    waived = _waived(w, data)
    return Scenario(
        name=name,
        source=src,
        humanoid=body,
        motion=motion,
        motions=MappingProxyType(motions),
        props=tuple(props),
        constraint_props=cprops,
        feet=feet,
        steps=steps,
        outputs=tuple(outputs),
        touch=tuple(touch),
        tolerance=float(tol),
        description=description,
        waived=MappingProxyType(waived),
        data=_freeze(data),
    )


def _humanoid_spec(w: _Where, data: Mapping[str, Any]) -> HumanoidSpec:
    """``humanoid: {variant, height}`` (default the 1.75 m male)."""
    from ..humanoid import VARIANTS

    hm = _mapping(w, data.get("humanoid"), "humanoid", data, "humanoid")
    _known(w, hm, ("variant", "height"), "humanoid")
    variant = hm.get("variant", "male")
    if variant not in VARIANTS:
        raise w.error(
            f"must be one of {', '.join(VARIANTS)}, got {variant!r}", hm, "variant", "humanoid.variant"
        )
    height = hm.get("height", 1.75)
    if isinstance(height, bool) or not isinstance(height, int | float) or not 0.3 <= height <= 3.0:
        raise w.error(
            f"must be a stature in metres (0.3 to 3.0), got {height!r}", hm, "height", "humanoid.height"
        )
    return HumanoidSpec(variant, float(height))


def _motion_specs(w: _Where, data: Mapping[str, Any]) -> dict[str, MotionSpec]:
    """``motions:``, by name: a path, or ``{path | library, fps, options, start, stop}``."""
    motions: dict[str, MotionSpec] = {}
    mnode = _mapping(w, data.get("motions"), "motions", data, "motions")
    for mname, spec in mnode.items():
        f = f"motions.{mname}"
        if not isinstance(mname, str) or mname in ("self",) or mname.startswith("library:"):
            raise w.error("a motion name must be a word (not 'self' or library:...)", mnode, mname, f)
        if isinstance(spec, str):
            motions[mname] = MotionSpec(mname, spec)
            continue
        spec = _mapping(w, spec, f, mnode, mname)
        _known(w, spec, ("path", "library", "fps", "options", "start", "stop"), f)
        refs = [k for k in ("path", "library") if k in spec]
        if len(refs) != 1:
            raise w.error("give exactly one of path or library", spec, None, f)
        ref = _string(w, spec, refs[0], f)
        if refs[0] == "library":
            ref = "library:" + ref
        opts = dict(_mapping(w, spec.get("options"), f"{f}.options", spec, "options"))
        if "fps" in spec:
            fps = spec["fps"]
            if isinstance(fps, bool) or not isinstance(fps, int | float) or fps <= 0:
                raise w.error(f"must be a positive frame rate [Hz], got {fps!r}", spec, "fps", f"{f}.fps")
            opts["fps"] = fps
        for k in ("start", "stop"):
            if k in spec and (isinstance(spec[k], bool) or not isinstance(spec[k], int)):
                raise w.error(f"must be a frame number, got {spec[k]!r}", spec, k, f"{f}.{k}")
        motions[mname] = MotionSpec(mname, ref, _freeze(opts), spec.get("start"), spec.get("stop"))
    return motions


def _props(w: _Where, data: Mapping[str, Any]) -> list[Any]:
    """``props:``, each checked alone (an error names its index) and then together."""
    from ..constraints.props import check_props, prop_from_dict

    props = []
    pnode = _list(w, data, "props", "props", "props")
    for i, p in enumerate(pnode):
        try:
            props.append(prop_from_dict(p))
        except MotionError as e:
            raise w.error(str(e), pnode, i, f"props[{i}]") from None
    try:
        return list(check_props(props))
    except MotionError as e:
        raise w.error(str(e), pnode, None, "props") from None


def _outputs(w: _Where, data: Mapping[str, Any]) -> list[Output]:
    """``outputs:``, each a path (its kind from the ending) or ``{path, kind}``."""
    outputs = []
    onode = _list(w, data, "outputs", "outputs", "files")
    for i, o in enumerate(onode):
        f = f"outputs[{i}]"
        if isinstance(o, str):
            outputs.append(Output(o, _output_kind(o)))
            continue
        o = _mapping(w, o, f, onode, i)
        _known(w, o, ("path", "kind"), f)
        path = _string(w, o, "path", f)
        kind = o.get("kind", _output_kind(path))
        if kind not in _OUTPUT_KINDS:
            raise w.error(f"must be one of {', '.join(_OUTPUT_KINDS)}, got {kind!r}", o, "kind", f"{f}.kind")
        outputs.append(Output(path, kind))
    return outputs


def _checks(w: _Where, data: Mapping[str, Any], ids: list[str]) -> tuple[list[TouchCheck], float]:
    """``checks: {touch: [{effector, target}], tolerance}``: the touches (targets among the props
    ``ids``) and their tolerance [m] (default 0.01)."""
    chk = _mapping(w, data.get("checks"), "checks", data, "checks")
    _known(w, chk, ("touch", "tolerance"), "checks")
    touch = []
    tnode = _list(w, chk, "touch", "checks.touch", "{effector, target}")
    for i, t in enumerate(tnode):
        f = f"checks.touch[{i}]"
        t = _mapping(w, t, f, tnode, i)
        _known(w, t, ("effector", "target"), f)
        eff, tgt = _string(w, t, "effector", f), _string(w, t, "target", f)
        if tgt not in ids:
            raise w.error(f"no prop {tgt!r}; props: {', '.join(ids) or 'none'}", t, "target", f"{f}.target")
        touch.append(TouchCheck(eff, tgt))
    tol = chk.get("tolerance", 0.01)
    if isinstance(tol, bool) or not isinstance(tol, int | float) or tol < 0:
        raise w.error(f"must be a distance >= 0 [m], got {tol!r}", chk, "tolerance", "checks.tolerance")
    return touch, tol


def _waived(w: _Where, data: Mapping[str, Any]) -> dict[str, str]:
    """``waive: {check: reason}``: validation checks the scenario waives, each with its reason."""
    wnode = _mapping(w, data.get("waive"), "waive", data, "waive")
    waived = {}
    for check, reason in wnode.items():
        f = f"waive.{check}"
        if check not in WAIVABLE:
            why = " (a scenario is about its touches and bars)" if check in ("touch", "bars") else ""
            raise w.error(f"cannot waive {check!r}{why}; waivable: {', '.join(WAIVABLE)}", wnode, check, f)
        if not isinstance(reason, str) or not reason.strip():
            raise w.error("give the reason the check is waived (text)", wnode, check, f)
        waived[check] = reason.strip()
    return waived


def _constraint_props(
    w: _Where, node: Mapping[str, Any], ids: list[str], name: str
) -> tuple[str, ...] | None:
    sel = node.get("props", "all")
    if sel == "all":
        return None
    if sel == "none" or sel is None:
        return ()
    if isinstance(sel, str):
        sel = [sel]
    if not isinstance(sel, list):
        raise w.error("must be all, none, or a list of prop ids", node, "props", f"{name}.props")
    for pid in sel:
        if pid not in ids:
            raise w.error(
                f"no prop {pid!r}; props: {', '.join(ids) or 'none'}", node, "props", f"{name}.props"
            )
    return tuple(sel)


def _output_kind(path: str) -> str:
    low = path.lower()
    if low.endswith(".history.json"):
        return "history"
    if low.endswith(".json"):
        return "report"
    if low.endswith((".yaml", ".yml")):
        return "scenario"
    return "motion"


def _step(w: _Where, steps: list[Any], i: int, ids: list[str]) -> Step:
    from ..edit.session import OPERATIONS

    node = steps[i]
    line = steps.lines[i] if isinstance(steps, LineList) else None
    f = f"steps[{i}]"
    if isinstance(node, str):
        op, params = node, LineDict()
    elif isinstance(node, Mapping) and "op" in node:
        _known(w, node, ("op", "params"), f)
        op = _string(w, node, "op", f)
        params = _mapping(w, node.get("params"), f"{f}.params", node, "params")
    elif isinstance(node, Mapping) and len(node) == 1:
        ((op, params),) = node.items()
        params = _mapping(w, params, f"{f}.{op}", node, op)
    else:
        raise w.error(
            "a step is {operation: {parameters}} (one key) or {op: name, params: {...}}", steps, i, f
        )
    valid = tuple(OPERATIONS) + tuple(s for s in SCENARIO_STEPS if s not in OPERATIONS)
    if op not in valid:
        raise w.error(f"unknown operation {op!r}; valid: {', '.join(valid)}", steps, i, f)
    f = f"{f}.{op}"
    for k in params:
        if not isinstance(k, str):
            raise w.error(f"parameter names are text, got {k!r}", params, k, f)
    if op in SCENARIO_STEPS and not (op == "reach" and "targets" in params):
        _check_scenario_step(w, op, params, ids, f)
    else:
        spec = OPERATIONS[op]
        declared = spec.declared()
        for k in params:
            if k not in declared:
                what = f"unknown parameter {k!r}; {op} takes {', '.join(declared)}"
                raise w.error(what, params, k, f"{f}.{k}")
        missing = [n for n in spec.required if n not in params]
        if missing:
            raise w.error(f"missing parameter(s) {', '.join(missing)}", steps, i, f)
    return Step(op, _freeze(params), i, line)


_SCENARIO_PARAMS = {
    "reach": ("effector", "target", "frame", "frames", "window", "scope", "falloff", "constrained", "pole",
              "soft", "weight", "tol", "keep_end_orientation"),
    "keyframe": ("frame", "dofs", "window", "scope", "falloff", "keys"),
    "constraints": ("props",),
    "feet": ("mode",),
}  # fmt: skip


def _check_scenario_step(w: _Where, op: str, params: Mapping[str, Any], ids: list[str], f: str) -> None:
    _known(w, params, _SCENARIO_PARAMS[op], f)
    if op == "reach":
        _string(w, params, "effector", f)
        if "target" not in params:
            raise w.error("missing 'target' (a prop id or [x, y, z] in metres)", params, None, f)
        t = params["target"]
        if isinstance(t, str):
            if t not in ids:
                raise w.error(
                    f"no prop {t!r}; props: {', '.join(ids) or 'none'}", params, "target", f"{f}.target"
                )
        elif not (isinstance(t, list) and len(t) == 3 and all(isinstance(x, int | float) for x in t)):
            raise w.error(f"must be a prop id or [x, y, z] [m], got {t!r}", params, "target", f"{f}.target")
        if "frame" in params and "frames" in params:
            raise w.error(
                "give frame (a key frame spread over a window) or frames, not both", params, None, f
            )
    elif op == "keyframe":
        if "frame" not in params or "dofs" not in params:
            raise w.error("a keyframe needs frame and dofs ({joint: {dof: degrees}})", params, None, f)
        if not isinstance(params["dofs"], Mapping):
            raise w.error("must be {joint: {dof: degrees}}", params, "dofs", f"{f}.dofs")
    elif op == "constraints":
        _constraint_props(w, params, ids, f)
    elif op == "feet":
        if params.get("mode") not in ("free", "fixed"):
            raise w.error(
                f"mode must be free or fixed, got {params.get('mode')!r}", params, "mode", f"{f}.mode"
            )


def load_scenario(
    path: str | Path,
    *,
    overrides: Mapping[str, Any] | None = None,
) -> Scenario:
    """Read and validate a scenario file (YAML), optionally with dotted-path ``overrides``.

    Raises
    ------
    FormatError (ScenarioError)
        Bad YAML, unknown keys, bad values: the message names the file, line and field.
    """
    path = Path(path)
    data = read_yaml(path)
    scenario = parse_scenario(data, source=path)
    if overrides:
        scenario = scenario.with_overrides(overrides)
    return scenario


def replace_steps(scenario: Scenario, steps: Sequence[Mapping[str, Any]]) -> Scenario:
    """A copy with other steps (``{"op", "params"}`` records), validated."""
    data = thaw(scenario.data)
    data["steps"] = [{"op": s["op"], "params": thaw(s.get("params", {}))} for s in steps]
    return dataclasses.replace(parse_scenario(data, source=scenario.source))
