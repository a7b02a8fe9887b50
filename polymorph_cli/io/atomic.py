"""Atomic writes: a temporary file beside the target, then os.replace."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ..errors import InputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: Path, text: str) -> None:
    """Write `text` to `path` so that readers see the old file or the whole new one."""
    write_bytes(path, text.encode("utf-8"))


def write_bytes(path: Path, data: bytes) -> None:
    """Write `data` to `path` atomically (temporary file beside it, then os.replace)."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise InputError(f"{path}: cannot write here: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give a normal file's mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_files(directory: Path, files: Iterable[tuple[str, str]]) -> list[Path]:
    """Write (name, text) files into `directory`: all are written to a fresh temporary
    folder first, so a failure leaves nothing new behind, then moved in one by one."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{directory}: cannot create output directory: {exc.strerror}") from None
    if not directory.is_dir():
        raise InputError(f"{directory}: is not a directory")
    try:
        staging = Path(tempfile.mkdtemp(dir=directory, prefix=".polymorph-"))
    except OSError as exc:
        raise InputError(f"{directory}: cannot write here: {exc.strerror}") from None
    written = []
    try:
        staged = []
        for name, text in files:
            target = staging / name
            target.write_text(text, encoding="utf-8", newline="\n")
            staged.append(target)
        for target in staged:
            final = directory / target.name
            os.replace(target, final)
            written.append(final)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return written
