"""Writing files so that a failure never leaves a partial file behind."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Self


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path``, on error delete it.

    The temporary file keeps the target's suffix, so writers that pick a format from the name
    (e.g. matplotlib) still work. An existing ``path`` is replaced only when the write succeeded.
    """
    target = Path(path)
    tmp = _temporary_beside(target)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


class OutputGroup:
    """Files written together or not at all (a context manager).

    :meth:`path` gives the temporary file to write for a target (next to it, with its suffix);
    leaving the ``with`` block normally moves every one onto its target, an exception (Ctrl-C
    included) deletes them all, so no target is touched. ``targets`` lists the targets in order.
    """

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []

    @property
    def targets(self) -> list[Path]:
        """The targets given to :meth:`path`, in order."""
        return [target for _, target in self._pending]

    def path(self, target: str | os.PathLike) -> Path:
        """The temporary path to write ``target`` to."""
        tmp = _temporary_beside(Path(target))
        self._pending.append((tmp, Path(target)))
        return tmp

    def __enter__(self) -> Self:
        return self

    def __exit__(self, kind: object, error: object, trace: object) -> None:
        try:
            if kind is None:
                for tmp, target in self._pending:
                    os.replace(tmp, target)
        finally:  # what was not moved (all of it after an error) is deleted
            for tmp, _ in self._pending:
                tmp.unlink(missing_ok=True)


def _temporary_beside(target: Path) -> Path:
    """An empty temporary file next to ``target``, with its suffix and the usual permissions."""
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600
    return tmp


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
