"""What the ``motionsphere`` command and its command groups share: the path type of arguments, range
checks of numbers, option parsing, the refusal of existing outputs, errors that name the file the
user gave, and messages in the command's words.

Commands are declared with click's own decorators (``@group.command``, ``@click.option``,
``@click.argument(..., help=...)``); nothing here wraps them."""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Collection, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from ..errors import FileExists, MotionError, MotionValueError, OptionHint

__all__ = [
    "PATH",
    "CommandGroup",
    "between",
    "hint_for",
    "in_flags",
    "naming",
    "parse_options",
    "refuse_existing",
]

PATH = click.Path(path_type=Path)
"""The type of file and folder parameters: a :class:`~pathlib.Path`, checked by the command itself
(so that a missing file is the toolkit's error, naming it)."""


class CommandGroup(click.Group):
    """A click group that lists its commands in the order they were added (a session's order:
    ``info``, ``convert``, ``validate``...), not alphabetically; its subgroups are of its kind."""

    group_class = type

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(self.commands)


def between(
    low: float, high: float, unit: str, *, open_low: bool = False, open_high: bool = False
) -> Callable[[click.Context, click.Parameter, float | None], float | None]:
    """A click callback that refuses a number outside ``[low, high]`` (an end excluded where
    open), NaN included, as a usage error naming the flag."""

    def check(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
        if value is None:
            return value
        above = low < value if open_low else low <= value
        below = value < high if open_high else value <= high
        if not (above and below):
            span = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
            raise click.BadParameter(f"must be in {span} {unit}, got {value:g}")
        return value

    return check


def in_flags(message: str, flags: Collection[str]) -> str:
    """A toolkit message in the command line's words: the keyword arguments it suggests become
    the flags that pass them, where the command has them (``flags``: its option names).

    ``pass X (CLI: Y)`` becomes ``give Y``; ``pass format=...`` becomes ``give --format ...``
    (or ``give -O format=...``); any other ``pass KEY=...`` becomes ``give -O KEY=...``, since
    ``-O KEY=VALUE`` hands ``KEY=VALUE`` to the reader.
    """
    message = re.sub(r"\bpass [^()]*?\(CLI: ([^)]*)\)", r"give \1", message)
    if "--format" in flags:
        message = re.sub(r"\bpass format=", "give --format ", message)
    if "--option" in flags:
        message = re.sub(r"\bpass (\w+)=", r"give -O \1=", message)
    return message


def refuse_existing(path: Path | None, overwrite: bool) -> None:
    """Refuse an output file that exists, before any work (unless ``--overwrite``)."""
    if path is not None and path.exists() and not overwrite:
        raise FileExists(f"{path} exists; give --overwrite to replace it")


@contextmanager
def naming(path: Path) -> Iterator[None]:
    """Errors raised while working on ``path`` (the file the user gave: mapping, validating, running)
    name it, as parse errors do."""
    try:
        yield
    except MotionError as e:
        raise e.located(path) from None


def parse_options(items: Iterable[str] | None, what: str = "option") -> dict[str, Any]:
    """``KEY=VALUE`` items as a dict, each value read as JSON (else kept as text); ``what`` names
    an item in the error (``option``, ``override``)."""
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise MotionValueError(f"{what} {item!r} is not KEY=VALUE")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        out[key.strip()] = value
    return out


def hint_for(flags: Collection[str]) -> Callable[[OptionHint], str]:
    """How the running command spells an error's option hint: its own flag where it has one
    (``--format openia``), else the reader option ``-O key=value``."""

    def spell(hint: OptionHint) -> str:
        value = hint.value if isinstance(hint.value, str) else json.dumps(hint.value)
        flag = "--" + hint.option.replace("_", "-")
        return hint.as_flag(f"{flag} {value}" if flag in flags else f"-O {hint.option}={value}")

    return spell
