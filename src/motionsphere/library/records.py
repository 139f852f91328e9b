"""The values a :class:`~motionsphere.library.Library` hands out: entries, provenance, import reports."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

__all__ = ["ImportReport", "LibraryEntry", "Provenance", "ProvenanceRecord"]


@dataclass(frozen=True)
class LibraryEntry:
    """One motion of the library, without its data (:meth:`Library.get` gives the Motion)."""

    id: str
    content_hash: str
    kind: Literal["imported", "derived"]
    fps: float
    num_frames: int
    num_joints: int
    joint_names: tuple[str, ...]
    tags: Mapping[str, str]
    source_path: str | None
    source_format: str | None
    created_at: str
    size_bytes: int
    parents: tuple[str | None, ...] = ()

    @property
    def duration(self) -> float:
        """[s]"""
        return (self.num_frames - 1) / self.fps

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "kind": self.kind,
            "content_hash": self.content_hash,
            "fps": self.fps,
            "frames": self.num_frames,
            "duration_s": self.duration,
            "joints": list(self.joint_names),
            "tags": dict(self.tags),
            "source_path": self.source_path,
            "source_format": self.source_format,
            "created_at": self.created_at,
            "size_bytes": self.size_bytes,
            "parents": list(self.parents),
        }

    def tag_text(self) -> str:
        return " ".join(f"{k}={v}" for k, v in sorted(self.tags.items()))

    def __str__(self) -> str:
        lines = [
            f"id        {self.id} ({self.kind})",
            f"frames    {self.num_frames} at {self.fps:g} Hz ({self.duration:.3f} s), "
            f"{self.num_joints} joints",
            f"tags      {self.tag_text() or '(none)'}",
            f"hash      {self.content_hash}",
            f"source    {self.source_path or '-'}"
            + (f" ({self.source_format})" if self.source_format else ""),
            f"stored    {self.created_at}, {self.size_bytes} bytes",
        ]
        if self.parents:
            lines.append("parents   " + ", ".join(p or "(removed)" for p in self.parents))
        return "\n".join(lines)


@dataclass(frozen=True)
class ProvenanceRecord:
    """How one motion of a provenance chain came to be.

    ``parents`` are ids (``None`` for a parent removed with ``force``), ``parent_hashes`` their
    content hashes at derivation time, ``steps`` the exact JSON steps that turned the parents into
    this motion (an EditSession history, scenario steps...). Imported motions have no parents.
    """

    id: str
    depth: int
    kind: str
    content_hash: str
    source_path: str | None
    parents: tuple[str | None, ...]
    parent_hashes: tuple[str, ...]
    steps: Any
    tool: str | None
    note: str | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "depth": self.depth,
            "kind": self.kind,
            "content_hash": self.content_hash,
            "source_path": self.source_path,
            "parents": [
                {"id": p, "content_hash": h} for p, h in zip(self.parents, self.parent_hashes, strict=True)
            ],
            "steps": self.steps,
            "tool": self.tool,
            "note": self.note,
        }


@dataclass(frozen=True)
class Provenance:
    """A motion's provenance chain: itself first, then its ancestors, nearest first."""

    records: tuple[ProvenanceRecord, ...]

    @property
    def id(self) -> str:
        return self.records[0].id

    @property
    def roots(self) -> tuple[str, ...]:
        """The imported motions everything in the chain comes from."""
        return tuple(r.id for r in self.records if not r.parents)

    def __getitem__(self, id: str) -> ProvenanceRecord:
        for r in self.records:
            if r.id == id:
                return r
        raise KeyError(id)

    def __len__(self) -> int:
        return len(self.records)

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "chain": [r.to_dict() for r in self.records]}

    def __str__(self) -> str:
        by_id = {r.id: r for r in self.records}
        lines: list[str] = []

        def walk(rid: str | None, h: str, level: int) -> None:
            indent = "  " * level + ("<- " if level else "")
            if rid is None:
                lines.append(f"{indent}(removed motion {h[:12]})")
                return
            r = by_id[rid]
            if r.parents:
                n = len(r.steps) if isinstance(r.steps, list) else 1
                what = f"derived by {r.tool or 'steps'}: {n} step{'s' if n != 1 else ''}"
            else:
                what = f"imported from {r.source_path or '?'}"
            lines.append(f"{indent}{r.id}  ({what})")
            for p, ph in zip(r.parents, r.parent_hashes, strict=True):
                walk(p, ph, level + 1)

        walk(self.id, self.records[0].content_hash, 0)
        return "\n".join(lines)


@dataclass
class ImportReport:
    """What an import did: ``added`` (id, path), ``skipped`` duplicates (path, existing id),
    ``failed`` files (path, message; only with ``on_error="skip"``) and ``ignored`` files whose
    ending no reader takes."""

    added: list[tuple[str, Path]] = field(default_factory=list)
    skipped: list[tuple[Path, str]] = field(default_factory=list)
    failed: list[tuple[Path, str]] = field(default_factory=list)
    ignored: list[Path] = field(default_factory=list)

    @property
    def ids(self) -> list[str]:
        return [i for i, _ in self.added]

    def to_dict(self) -> dict[str, Any]:
        return {
            "added": [{"id": i, "path": str(p)} for i, p in self.added],
            "skipped": [{"path": str(p), "existing_id": i} for p, i in self.skipped],
            "failed": [{"path": str(p), "error": m} for p, m in self.failed],
            "ignored": [str(p) for p in self.ignored],
        }

    def __str__(self) -> str:
        lines = [f"added {len(self.added)}, skipped {len(self.skipped)} already stored"
                 + (f", failed {len(self.failed)}" if self.failed else "")]  # fmt: skip
        lines += [f"  skipped {p}: same motion as {i}" for p, i in self.skipped]
        lines += [f"  failed  {m}" for _, m in self.failed]
        return "\n".join(lines)


