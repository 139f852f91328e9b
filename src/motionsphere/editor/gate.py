"""What the editor accepts from a browser: every GUI value and every upload, checked on the server.

The page's controls limit what a user can pick, but anything can send websocket messages, and
viser applies a GUI update to the control as it comes (cast to the control's type: a dropdown
takes any text, a number any magnitude, a slider ignores its range) and buffers upload parts
beyond the size the upload declared. A :class:`Gate` stands in front of viser's handlers of one
client's GUI messages and lets a message through only when :func:`check_value` accepts it:

* only a control's ``value`` may be set, never its options, range, label or state, and not
  while it is disabled;
* a dropdown or button-group value is one of the control's options; a button sends ``True``;
  a checkbox a bool;
* a number or slider value is a finite number within the control's current ``[min, max]``
  (whole for whole-number controls); a vector has the control's length and each component
  within its bounds; a range slider's values are as many, each within the bounds, in order;
* a command (a keyboard shortcut) is one this page was given, and not disabled;
* a text is at most :data:`MAX_TEXT_CHARS` characters without control characters;
* an upload declares at most its limit, at most :data:`MAX_UPLOADS` run at once per tab, and
  its received bytes are counted: one byte beyond what it declared drops the transfer.

A refused value never reaches the control or the editor state: the control is set back to the
server's value in the page and the error is shown. What a control's value becomes is checked once
more where it meets an operation: :func:`check_operation` holds every value the editor hands to a
registered operation to that operation's declared parameters (choices, ranges). :func:`path_inside`
is the same care for what the editor writes: the final path, resolved, must be inside the output
folder.
"""

from __future__ import annotations

import functools
import math
import unicodedata
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..errors import MotionValueError

__all__ = [
    "MAX_DRAG_M",
    "MAX_TEXT_CHARS",
    "MAX_UPLOADS",
    "Gate",
    "RefusedValue",
    "check_operation",
    "check_pose",
    "check_value",
    "path_inside",
]

#: Longest text a text box accepts [characters].
MAX_TEXT_CHARS = 256
#: Uploads one tab may have under way at once.
MAX_UPLOADS = 2
_REL_TOL = 1e-9  # numbers this close outside a bound are on it (float steps)


class RefusedValue(MotionValueError):
    """A value a page sent that the control does not allow."""


def _number(v: Any, lo: Any, hi: Any, whole: bool, what: str) -> int | float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise RefusedValue(f"{what}: expected a number, got {type(v).__name__}")
    x = float(v)
    if not math.isfinite(x):
        raise RefusedValue(f"{what}: {v!r} is not a finite number")
    if lo is not None and x < lo - _REL_TOL * (1 + abs(lo)):
        raise RefusedValue(f"{what}: {x:g} is below the minimum {lo:g}")
    if hi is not None and x > hi + _REL_TOL * (1 + abs(hi)):
        raise RefusedValue(f"{what}: {x:g} is above the maximum {hi:g}")
    if whole:
        if not x.is_integer():
            raise RefusedValue(f"{what}: {x:g} is not a whole number")
        return int(x)
    return x


def _text(v: Any, multiline: bool, what: str) -> str:
    if not isinstance(v, str):
        raise RefusedValue(f"{what}: expected text, got {type(v).__name__}")
    if len(v) > MAX_TEXT_CHARS:
        raise RefusedValue(f"{what}: {len(v)} characters; at most {MAX_TEXT_CHARS}")
    allowed = "\n\t" if multiline else ""
    if any(unicodedata.category(c) in ("Cc", "Cs") and c not in allowed for c in v):
        raise RefusedValue(f"{what}: control characters are not allowed")
    return v


@functools.cache
def _kind(cls: type) -> str:
    """What kind of control a viser handle class is (looked up once per class)."""
    from viser import _gui_handles as gh

    kinds = (
        (gh.GuiButtonHandle, "button"),
        (gh.GuiDropdownHandle, "choice"),
        (gh.GuiButtonGroupHandle, "choice"),
        (gh.GuiCheckboxHandle, "bool"),
        (gh.GuiTextHandle, "text"),
        (gh.GuiSliderHandle, "number"),
        (gh.GuiNumberHandle, "number"),
        (gh.GuiVector2Handle, "vector"),
        (gh.GuiVector3Handle, "vector"),
        (gh.GuiMultiSliderHandle, "range"),
    )
    return next((kind for base, kind in kinds if issubclass(cls, base)), "none")


def check_value(handle: Any, updates: Any) -> Any:
    """The value a page may set on viser control ``handle`` with ``updates`` (the message's
    ``{"value": ...}``), as the control's type; :class:`RefusedValue` otherwise (see the module
    docstring)."""
    what = str(getattr(handle, "label", "") or type(handle).__name__)
    if not isinstance(updates, dict) or len(updates) != 1 or "value" not in updates:
        names = ", ".join(sorted(map(str, updates))) if isinstance(updates, dict) else "?"
        raise RefusedValue(f"{what}: a page may set only a control's value, not {names}")
    if getattr(handle, "disabled", False):
        raise RefusedValue(f"{what}: the control is disabled")
    v, kind = updates["value"], _kind(type(handle))
    if kind == "button":
        if v is not True:
            raise RefusedValue(f"{what}: a button click carries True, got {v!r}")
        return True
    if kind == "choice":
        if not isinstance(v, str) or v not in handle.options:
            raise RefusedValue(f"{what}: {str(v)[:40]!r} is not one of its choices")
        return v
    if kind == "bool":
        if not isinstance(v, bool):
            raise RefusedValue(f"{what}: expected true or false, got {type(v).__name__}")
        return v
    if kind == "text":
        return _text(v, bool(getattr(handle, "multiline", False)), what)
    if kind == "number":
        current = handle.value
        whole = isinstance(current, int) and not isinstance(current, bool)
        return _number(v, handle.min, handle.max, whole, what)
    if kind == "vector":
        n = len(handle.value)
        if not isinstance(v, list | tuple) or len(v) != n:
            raise RefusedValue(f"{what}: expected {n} numbers")
        lo = handle.min if handle.min is not None else (None,) * n
        hi = handle.max if handle.max is not None else (None,) * n
        return tuple(float(_number(x, a, b, False, what)) for x, a, b in zip(v, lo, hi, strict=True))
    if kind == "range":
        n = len(handle.value)
        if not isinstance(v, list | tuple) or len(v) != n:
            raise RefusedValue(f"{what}: expected {n} numbers")
        whole = all(isinstance(x, int) and not isinstance(x, bool) for x in handle.value)
        out = tuple(_number(x, handle.min, handle.max, whole, what) for x in v)
        if any(b < a for a, b in zip(out, out[1:], strict=False)):
            raise RefusedValue(f"{what}: the values must be in increasing order")
        return out
    raise RefusedValue(f"{what}: this control takes no value from the page")


def check_operation(name: str, params: Mapping[str, Any]) -> Any:
    """The registered operation ``name`` (:func:`motionsphere.edit.operations.operation_named`),
    once every value of ``params`` passes its declared parameter's check (:meth:`Param.check
    <motionsphere.edit.params.Param.check>`: a choice among the declared choices, a number finite and
    in its declared range, a flag a bool); :class:`RefusedValue` naming the operation and the
    parameter otherwise. Names it does not declare are left to the operation, which refuses them.
    """
    from ..edit.operations import operation_named

    op = operation_named(name)
    declared = op.declared()
    for key, value in params.items():
        if key in declared:
            try:
                declared[key].check(value, f"{name}: {key}")
            except RefusedValue:
                raise
            except MotionValueError as e:
                raise RefusedValue(str(e)) from None
    return op


class Gate:
    """Checks on one client's GUI messages, installed in front of viser's own handlers.

    Parameters
    ----------
    gui : viser GuiApi
        The client's ``client.gui``.
    on_refused : callable ``(message) -> None``
        Shows a refusal (called on viser's event loop: it must not block).
    max_upload_bytes : int
        The largest upload accepted.

    Raises
    ------
    RuntimeError
        If viser does not route these messages through the handlers this class replaces (another
        viser version): the editor must not run without its input checks.
    """

    def __init__(self, gui: Any, on_refused: Callable[[str], None], max_upload_bytes: int) -> None:
        from viser import _messages

        self.gui = gui
        self.on_refused = on_refused
        self.max_upload_bytes = int(max_upload_bytes)
        self.refused = 0  # how many messages were refused (for tests and the log)
        self._received: dict[str, list[int]] = {}  # transfer -> [declared, received] bytes
        handlers = gui._websock_interface._incoming_handlers
        self._update = self._swap(
            handlers, _messages.GuiUpdateMessage, gui._handle_gui_updates, self._gui_update
        )
        self._start = self._swap(
            handlers, _messages.FileTransferStartUpload, gui._handle_file_transfer_start, self._upload_start
        )
        self._part = self._swap(
            handlers, _messages.FileTransferPart, gui._handle_file_transfer_part, self._upload_part
        )
        self._command = self._swap(
            handlers, _messages.CommandTriggerMessage, gui._handle_command_trigger, self._command_trigger
        )

    @staticmethod
    def _swap(handlers: dict, message_cls: type, original: Any, gated: Any) -> Any:
        callbacks = handlers.get(message_cls, [])
        for i, cb in enumerate(callbacks):
            if cb == original:
                callbacks[i] = gated
                return original
        import viser

        raise RuntimeError(
            f"viser {viser.__version__} does not handle {message_cls.__name__} with "
            f"GuiApi.{original.__name__}: the editor's input checks cannot be installed "
            "(see motionsphere/editor/gate.py)"
        )

    def _refuse(self, text: str) -> None:
        self.refused += 1
        try:
            self.on_refused(text)
        except Exception:  # noqa: BLE001 - showing the error must not break message handling
            pass

    async def _gui_update(self, client_id: Any, message: Any) -> None:
        handle = self.gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is None:
            return await self._update(client_id, message)  # not ours: viser ignores it
        try:
            value = check_value(handle, message.updates)
        except RefusedValue as e:
            self._restore(handle)
            self._refuse(f"{e}; not applied")
            return None
        message.updates = {"value": value}
        return await self._update(client_id, message)

    async def _command_trigger(self, client_id: Any, message: Any) -> None:
        handle = self.gui._command_handle_from_uuid.get(getattr(message, "uuid", None))
        if handle is None or handle._impl.removed:
            self._refuse("a command this page was not given; not run")
            return None
        if handle._impl.props.disabled:
            self._refuse(f"{handle._impl.props.label}: the command is disabled; not run")
            return None
        return await self._command(client_id, message)

    def _restore(self, handle: Any) -> None:
        """Set the page's control back to the server's value (the page changed it optimistically)."""
        from viser import _gui_handles as gh
        from viser import _messages

        if isinstance(handle, gh.GuiButtonHandle | gh.GuiUploadButtonHandle):
            return
        try:
            self.gui._websock_interface.queue_message(
                _messages.GuiUpdateMessage(handle._impl.uuid, {"value": handle.value})
            )
        except Exception:  # noqa: BLE001 - the client may be gone
            pass

    def _upload_start(self, client_id: Any, message: Any) -> None:
        from viser import _gui_handles as gh

        handle = self.gui._gui_input_handle_from_uuid.get(message.source_component_uuid)
        if handle is None:
            return self._start(client_id, message)
        name = str(message.filename)[:80]
        size, parts = message.size_bytes, message.part_count
        why = None
        if not isinstance(handle, gh.GuiUploadButtonHandle):
            why = "that control takes no file"
        elif isinstance(size, bool) or not isinstance(size, int) or not isinstance(parts, int) or size < 0:
            why = "the upload declares no size"
        elif size > self.max_upload_bytes:
            why = (
                f"the file is {size / 2**20:.1f} MB; uploads are limited to "
                f"{self.max_upload_bytes / 2**20:.0f} MB"
            )
        elif not 0 <= parts <= max(1, size) or (parts == 0) != (size == 0):
            why = f"{parts} parts for {size} bytes"
        elif len(self._received) >= MAX_UPLOADS and message.transfer_uuid not in self._received:
            why = f"{MAX_UPLOADS} uploads are already under way in this tab"
        if why is not None:
            self._refuse(f"{name}: {why}")
            return None
        self._received[message.transfer_uuid] = [size, 0]
        self._start(client_id, message)
        self._forget_finished()
        return None

    def _upload_part(self, client_id: Any, message: Any) -> None:
        count = self._received.get(message.transfer_uuid)
        if count is None:
            return self._part(client_id, message)  # not an upload this gate let start: viser drops it
        content = message.content
        count[1] += len(content) if isinstance(content, bytes | bytearray | memoryview) else 0
        if count[1] > count[0] or not isinstance(content, bytes | bytearray | memoryview):
            state = self.gui._current_file_upload_states.pop(message.transfer_uuid, None)
            self._received.pop(message.transfer_uuid, None)
            name = state["filename"] if state else "upload"
            self._refuse(f"{name}: more bytes arrived than the upload declared ({count[0]}); dropped")
            return None
        self._part(client_id, message)
        self._forget_finished()
        return None

    def _forget_finished(self) -> None:
        live = self.gui._current_file_upload_states
        for t in [t for t in self._received if t not in live]:
            del self._received[t]

    @property
    def uploads_in_flight(self) -> int:
        return len(self._received)


def path_inside(folder: str | Path, name: str) -> Path:
    """``folder / name`` for a plain file ``name``, checked to stay inside ``folder`` once resolved.

    Raises
    ------
    MotionValueError
        For a name with a folder part, ``..``, or one whose resolved path (through symbolic
        links) leaves ``folder``.
    """
    base = Path(folder).resolve()
    if not name or "/" in name or "\\" in name or "\0" in name or name in (".", ".."):
        raise MotionValueError(f"{name[:60]!r} must be a plain file name")
    path = (base / name).resolve()
    if path.parent != base:
        raise MotionValueError(f"{name[:60]!r} leads out of the output folder {base}")
    return path


#: Farthest a gizmo or prop may be dragged from the origin [m].
MAX_DRAG_M = 100.0


def check_pose(position: Any, wxyz: Any, what: str) -> tuple[Any, Any]:
    """A dragged gizmo's ``(position (3,) [m], rotation wxyz (4,) unit)`` as float arrays, refused
    unless finite, within :data:`MAX_DRAG_M` of the origin and a usable rotation."""
    import numpy as np

    try:
        pos = np.asarray(position, dtype=float).reshape(3)
        q = np.asarray(wxyz, dtype=float).reshape(4)
    except (TypeError, ValueError):
        raise RefusedValue(f"{what}: not a position and a rotation") from None
    if not (np.isfinite(pos).all() and np.isfinite(q).all()):
        raise RefusedValue(f"{what}: a position or rotation that is not finite")
    if np.abs(pos).max() > MAX_DRAG_M:
        raise RefusedValue(f"{what}: dragged more than {MAX_DRAG_M:g} m away")
    norm = float(np.linalg.norm(q))
    if not 0.5 < norm < 2.0:
        raise RefusedValue(f"{what}: not a rotation (quaternion norm {norm:.3g})")
    return pos, q / norm
