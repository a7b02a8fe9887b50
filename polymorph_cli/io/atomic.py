"""Writing outputs: atomic for regular files (a temporary file beside the target, then
os.replace), written through for anything else.

A rename may only ever replace a regular file: renaming over a device node, a FIFO or
/dev/stdout would replace that node with a plain file. So when the target exists and is
not a regular file, or lives under /dev or /proc (where /dev/stdout and /proc/self/fd/N
lead to whatever the process's descriptors are), the data is written through it instead.
Every failure (no space, no permission, a directory in the way) is an InputError with
one line naming the path.
"""

from __future__ import annotations

import os
import stat
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import BinaryIO

from ..errors import InputError

#: Directories of special files: never rename anything there, never create temp files.
SPECIAL_DIRS = ("/dev/", "/proc/")
#: The longest file name (bytes) most file systems take; temporary names stay within it.
NAME_MAX = 255


_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    # Reading the umask means setting it; two threads writing at once (two rings' cache
    # entries) must not see each other's 0 and keep it.
    with _UMASK_LOCK:
        mask = os.umask(0)
        os.umask(mask)
    return mask


def _cannot(path: Path, exc: OSError, what: str = "cannot write") -> InputError:
    return InputError(f"{path}: {what}: {exc.strerror or exc}")


def followed(path: Path) -> Path:
    """The file a write to `path` replaces: a symbolic link's target, so the link stays
    and what it points at gets the data (a dangling link's target is created). Links under
    /dev and /proc (/dev/stdout and the descriptors there) are left as they are."""
    if os.path.islink(path) and not os.path.abspath(path).startswith(SPECIAL_DIRS):
        return Path(os.path.realpath(path))
    return Path(path)


def _target(path: Path) -> tuple[Path, bool]:
    """The file a write to `path` goes to (`followed`), and whether it is written through."""
    path = followed(path)
    return path, writes_through(path)


def writes_through(path: Path) -> bool:
    """True if `path` must be written through rather than replaced by a rename: it exists
    and is not a regular file, or it is under /dev or /proc. InputError for a directory
    or a path that cannot be examined."""
    special = os.path.abspath(path).startswith(SPECIAL_DIRS)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return special
    except OSError as exc:
        raise _cannot(path, exc) from None
    if stat.S_ISDIR(mode):
        raise InputError(f"{path}: is a directory; name a file to write")
    return special or not stat.S_ISREG(mode)


def _write_through(path: Path, data: bytes) -> None:
    # O_APPEND: /dev/stdout redirected with >> must not overwrite what is there; devices
    # and pipes ignore it. No O_CREAT: nothing new is created under /dev or /proc.
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise _cannot(path, exc) from None
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    except OSError as exc:
        raise _cannot(path, exc) from None
    finally:
        os.close(fd)


def _stem(name: str, added: int) -> str:
    """`name` cut (by its bytes, at a character's start) so that a temporary name `added`
    bytes longer fits NAME_MAX (an output named with 250 bytes is legal; its temporary file
    must be too)."""
    raw = os.fsencode(name)
    if len(raw) + added <= NAME_MAX:
        return name
    end = NAME_MAX - added
    while end > 0 and raw[end] & 0xC0 == 0x80:  # a UTF-8 continuation byte: mid-character
        end -= 1
    return os.fsdecode(raw[:end])


#: What `_stage` and a staging folder add to a name: ".", ".", random characters, ".tmp".
_STAGED_ADDS = len("..") + 12 + len(".tmp")
_FOLDER_ADDS = len("..") + 8 + len(".tmp")  # (tempfile.mkdtemp's 8)


def _mkstemp(directory: Path, prefix: str, suffix: str) -> tuple[int, str]:
    """tempfile.mkstemp's file (new, private, opened for writing), without importing
    tempfile (with shutil, bz2, lzma and random: milliseconds of every small job)."""
    flags = (os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
             | getattr(os, "O_BINARY", 0) | getattr(os, "O_CLOEXEC", 0))
    for _ in range(100):
        name = os.path.join(directory, f"{prefix}{os.urandom(6).hex()}{suffix}")
        try:
            return os.open(name, flags, 0o600), name
        except FileExistsError:
            continue
    raise FileExistsError(f"no unused temporary name in {directory}")


def _mode_for(path: Path) -> int:
    """The permissions a new file at `path` gets: those of the regular file it replaces
    (a private file stays private), else a new file's under the umask."""
    try:
        existing = os.stat(path).st_mode
    except OSError:
        existing = 0
    return stat.S_IMODE(existing) if stat.S_ISREG(existing) else 0o666 & ~_umask()


#: A temporary file of this age (seconds) beside a target was left by a killed run.
STALE_TEMPORARY = 3600


def _remove_stale(directory: Path, name: str) -> None:
    """Temporary files of `name` that a killed run left (SIGKILL leaves no time to remove
    them): only names `_stage` makes, only older than STALE_TEMPORARY."""
    import re
    import time

    ours = re.compile(rf"\.{re.escape(_stem(name, _STAGED_ADDS))}\.[0-9a-f]{{12}}\.tmp")
    try:
        names = [n for n in os.listdir(directory) if ours.fullmatch(n)]
        for n in names:
            stale = directory / n
            if os.lstat(stale).st_mtime < time.time() - STALE_TEMPORARY:
                stale.unlink()
    except OSError:  # not ours to remove, or gone meanwhile: no matter
        pass


def _stage(path: Path, data: bytes | Iterable[bytes] | Callable[[BinaryIO], object]) -> str:
    """A temporary file beside `path` holding `data` (bytes, pieces written as they come,
    or what a function given the open file writes), with the mode `_mode_for` gives."""
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = _mkstemp(directory, f".{_stem(path.name, _STAGED_ADDS)}.", ".tmp")
    except OSError as exc:
        raise _cannot(path, exc, "cannot write here") from None
    _remove_stale(directory, path.name)
    try:
        with os.fdopen(fd, "wb") as fh:
            if callable(data):
                data(fh)
            else:
                for piece in ([data] if isinstance(data, bytes) else data):
                    fh.write(piece)
        os.chmod(tmp, _mode_for(path))  # mkstemp makes 0600
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _cannot(path, exc) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return tmp


def write_text(path: Path, text: str) -> None:
    """Write `text` to `path` so that readers see the old file or the whole new one."""
    write_bytes(path, text.encode("utf-8"))


def write_bytes(path: Path, data: bytes) -> None:
    """Write `data` to `path`: atomically for a regular file, through it otherwise."""
    write_all([(Path(path), data)])


def write_stream(path: Path, pieces: Iterable[bytes]) -> None:
    """Write `pieces` to `path` as they come (memory does not hold them all): into a
    temporary file renamed over a regular file at the end, so a failure or a kill on the way
    leaves the old file; a device or FIFO gets them all at the end, as `write_bytes` does."""
    _replace_with(path, pieces, lambda: b"".join(pieces))


def write_with(path: Path, fill: Callable[[BinaryIO], object]) -> None:
    """Write what `fill(file)` writes to `path` (np.savez, say: no copy of it in memory),
    as `write_stream` does; a device or FIFO gets it through a buffer."""
    def buffered() -> bytes:
        import io

        buffer = io.BytesIO()
        fill(buffer)
        return buffer.getvalue()

    _replace_with(path, fill, buffered)


def _replace_with(path: Path, data: Iterable[bytes] | Callable[[BinaryIO], object], whole: Callable[[], bytes]) -> None:
    """`data` staged beside a regular file's `path` and renamed over it, or `whole()`
    written through anything else."""
    path, through = _target(path)
    if through:
        _write_through(path, whole())
        return
    tmp = _stage(path, data)
    try:
        os.replace(tmp, path)
    except OSError as exc:
        raise _cannot(path, exc) from None
    finally:
        Path(tmp).unlink(missing_ok=True)


def write_all(items: Iterable[tuple[Path, bytes]]) -> None:
    """Write several files as one job: every target is checked and every regular file's
    data staged before anything is replaced, and what is written through (a device that
    may be full) is written before any rename, so a bad target or a full disk leaves the
    regular files untouched."""
    plan = [(*_target(p), data) for p, data in items]
    staged: list[tuple[str, Path]] = []
    try:
        for path, through, data in plan:
            if not through:
                staged.append((_stage(path, data), path))
        for path, through, data in plan:
            if through:
                _write_through(path, data)
        for tmp, path in staged:
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise _cannot(path, exc) from None
    finally:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)


def _remove_others(directory: Path, written: set[str], replaces: Callable[[str], bool],
                   warn: Callable[[str], None]) -> None:
    """Remove what `write_files` says; what cannot be removed is warned about (the new
    files are in place: the job is done)."""
    try:
        names = os.listdir(directory)
    except OSError as exc:
        warn(f"{directory}: cannot list it to remove an earlier run's files: {exc.strerror or exc}")
        return
    for name in sorted(names):
        if name in written or not replaces(name):
            continue
        path = directory / name
        try:
            if stat.S_ISREG(os.lstat(path).st_mode):
                path.unlink()
        except FileNotFoundError:
            pass
        except OSError as exc:
            warn(f"{path}: an earlier run's file, left: cannot remove it: {exc.strerror or exc}")


def write_files(directory: Path, files: Iterable[tuple[str, str]], replaces: Callable[[str], bool] | None = None,
                warn: Callable[[str], None] = lambda message: None) -> list[Path]:
    """Write (name, text) files into `directory`: all are written to a fresh temporary
    folder first, so a failure leaves nothing new behind. A directory that is not there
    yet is that folder, renamed into place whole, so even a killed run leaves all the
    files or none; into an existing directory (never swapped for another) they are moved
    one by one, and then the regular files there that `replaces` accepts by name and that
    were not written now are removed (an earlier run's frames past this run's last; `warn`
    hears of those that cannot be)."""
    directory = Path(directory)
    try:
        mode: int | None = os.stat(directory).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:  # a name too long, say
        raise _cannot(directory, exc, "cannot create output directory") from None
    if mode is not None and not stat.S_ISDIR(mode):
        raise InputError(f"{directory}: is not a directory (frames go into a directory)")
    fresh = not os.path.lexists(directory)
    try:
        (directory.parent if fresh else directory).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _cannot(directory, exc, "cannot create output directory") from None
    import shutil
    import tempfile

    try:
        staging = Path(tempfile.mkdtemp(dir=directory.parent, prefix=f".{_stem(directory.name, _FOLDER_ADDS)}.", suffix=".tmp")
                       if fresh else tempfile.mkdtemp(dir=directory, prefix=".polymorph-"))
    except OSError as exc:
        raise _cannot(directory, exc, "cannot write here") from None
    written: list[Path] = []
    try:
        staged = []
        for name, text in files:
            target = staging / name
            try:
                target.write_text(text, encoding="utf-8", newline="\n")
            except OSError as exc:
                raise _cannot(directory / name, exc) from None
            staged.append(target)
        if fresh:
            try:
                os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes 0700
                # Fails if another run made the directory meanwhile: then file by file.
                os.replace(staging, directory)
                return [directory / target.name for target in staged]
            except OSError:
                pass
        # Regular files are replaced, and symbolic links' targets (as by `write_all`); a
        # FIFO or device there is written through. Every target is examined first (a
        # directory in the way must not leave the frames before it replaced) and written
        # through before any rename, as by `write_all`.
        plan = [(staged_file, *_target(directory / staged_file.name)) for staged_file in staged]
        for staged_file, final, through_it in plan:
            if through_it:
                _write_through(final, staged_file.read_bytes())
        for staged_file, final, through_it in plan:
            if through_it:
                continue
            try:
                os.chmod(staged_file, _mode_for(final))
                os.replace(staged_file, final)
            except OSError as exc:
                raise _cannot(final, exc) from None
        written = [directory / staged_file.name for staged_file, _, _ in plan]
        if replaces is not None:
            _remove_others(directory, {p.name for p in written}, replaces, warn)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return written
