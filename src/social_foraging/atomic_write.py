"""Atomic file writes, the one way anything a user saves is written: into a temporary file beside the
target, flushed to disk, then given the target's name, so a reader sees the old file or the whole new
one and a crash leaves no half-written file. Standard library only (the core uses it too)."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

from social_foraging.errors import InputError

TEMPORARY_SUFFIX = ".tmp"      # a write in progress is ``.NAME.XXXX.tmp`` beside its target


class Discard(Exception):
    """Raised inside an ``atomic_file`` block: the write is dropped and ``path`` stays as it was."""


@contextmanager
def atomic_file(path: str | Path, overwrite: bool = True, field: str = "") -> Iterator[IO[bytes]]:
    """A binary file to write that becomes ``path`` when the block ends without an exception
    (``Discard`` drops it quietly).

    ``overwrite=False`` never replaces an existing file: the name is taken with a hard link, which
    fails if it exists (InputError naming the file, and ``field``) even when another process
    creates it meanwhile.
    """
    path = Path(path)
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMPORARY_SUFFIX, dir=path.parent)
    except OSError as exc:
        raise InputError(str(path), field, exc.strerror or str(exc)) from None
    try:
        with os.fdopen(descriptor, "wb") as stream:
            try:
                yield stream
            except Discard:
                return
            stream.flush()
            os.fsync(stream.fileno())
        if overwrite:
            os.replace(temporary, path)
        else:
            try:
                os.link(temporary, path)
            except FileExistsError:
                raise InputError(str(path), field, "already exists; not overwriting") from None
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so readers see either the old file or the whole new one."""
    with atomic_file(path) as stream:
        stream.write(data)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write UTF-8 text atomically (newlines written as given)."""
    write_bytes_atomic(path, text.encode("utf-8"))


def remove_unfinished(directory: str | Path) -> list[str]:
    """Remove the temporary files that writers killed mid-write left in ``directory`` (not below it).

    Only for a directory no writer is using any more: a process stopped by SIGKILL between its
    temporary write and the rename leaves ``.NAME.XXXX.tmp``, the file it wrote stays as it was.
    Returns the names removed.
    """
    removed = []
    for candidate in sorted(Path(directory).glob(f".*{TEMPORARY_SUFFIX}")):
        if candidate.is_file():
            candidate.unlink(missing_ok=True)
            removed.append(candidate.name)
    return removed
