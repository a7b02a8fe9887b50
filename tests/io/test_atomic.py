"""Atomic writes replace only regular files; devices, FIFOs and descriptor links are
written through, and a failed write is one InputError. Device nodes are made in a
temporary directory (never a real device)."""

import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from click.testing import CliRunner

from polymorph_cli.cli import main
from polymorph_cli.errors import InputError
from polymorph_cli.io import atomic
from tests.conftest import SAMPLES

CASE = str(SAMPLES / "star-to-cross.json")
FULL, NULL = (1, 7), (1, 3)  # Linux's always-full and null character devices


def make_device(path: Path, numbers: tuple[int, int]) -> Path:
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(*numbers))
    except (PermissionError, AttributeError, OSError) as exc:
        pytest.skip(f"cannot make a device node here: {exc}")
    return path


def is_char_device(path: Path) -> bool:
    return stat.S_ISCHR(os.lstat(path).st_mode)


def only(directory: Path, *names: str) -> bool:
    return sorted(p.name for p in directory.iterdir()) == sorted(names)


def test_a_full_device_is_written_through_and_reported(tmp_path):
    full = make_device(tmp_path / "full", FULL)
    with pytest.raises(InputError, match=r"full: cannot write: No space left on device$"):
        atomic.write_bytes(full, b"x" * 10_000)
    assert is_char_device(full) and only(tmp_path, "full")


def test_a_null_device_is_written_through(tmp_path):
    null = make_device(tmp_path / "null", NULL)
    atomic.write_text(null, "frames")
    assert is_char_device(null) and only(tmp_path, "null")


def test_morph_into_a_full_device_is_one_line_exit_1(tmp_path):
    full = make_device(tmp_path / "full", FULL)
    result = CliRunner().invoke(main, ["morph", CASE, "-o", str(full)])
    assert result.exit_code == 1 and isinstance(result.exception, SystemExit)
    (line,) = result.stderr.splitlines()
    assert line == f"Error: {full}: cannot write: No space left on device"
    assert is_char_device(full) and only(tmp_path, "full")


@pytest.mark.parametrize("fmt, name", [("json", "out"), ("smil", "out"), ("sheet", "out.svg")])
def test_morph_into_a_null_device_keeps_the_node(tmp_path, fmt, name):
    null = make_device(tmp_path / name, NULL)
    result = CliRunner().invoke(main, ["morph", CASE, "--format", fmt, "-o", str(null)])
    assert result.exit_code == 0, result.output
    assert is_char_device(null)
    if fmt == "sheet":  # the PNG beside it is a regular file
        assert (tmp_path / "out.png").is_file()


def test_stdout_on_a_full_device_is_one_line_exit_1(tmp_path):
    full = make_device(tmp_path / "full", FULL)
    with open(full, "wb") as sink:
        proc = subprocess.run([sys.executable, "-m", "polymorph_cli", "morph", CASE], stdout=sink,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        f"Error: {CASE}: standard output: cannot write: No space left on device"]


def test_a_fifo_is_written_through(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(Path(fifo).read_bytes()), daemon=True)
    reader.start()
    result = CliRunner().invoke(main, ["morph", CASE, "--frames", "3", "-o", str(fifo)])
    reader.join(timeout=30)
    assert result.exit_code == 0, result.output
    assert got and got[0].startswith(b'{"format":"polymorph-frames"')
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and only(tmp_path, "pipe")


def test_a_symbolic_link_keeps_pointing_at_the_file_it_names(tmp_path):
    real, link = tmp_path / "real.json", tmp_path / "link.json"
    real.write_text("old")
    link.symlink_to(real.name)
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to("made.json")
    for path in (link, dangling):
        result = CliRunner().invoke(main, ["morph", CASE, "--frames", "3", "-o", str(path)])
        assert result.exit_code == 0, result.output
        assert path.is_symlink() and path.read_text().startswith('{"format":"polymorph-frames"')
    assert only(tmp_path, "real.json", "link.json", "dangling.json", "made.json")


def test_frames_into_a_directory_write_through_links_and_fifos(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / "frame-000.svg")
    (tmp_path / "outside.svg").write_text("old")
    (out / "frame-001.svg").symlink_to("../outside.svg")
    got = []
    reader = threading.Thread(target=lambda: got.append((out / "frame-000.svg").read_bytes()), daemon=True)
    reader.start()
    result = CliRunner().invoke(main, ["morph", CASE, "--frames", "3", "--format", "svg", "-o", str(out)])
    reader.join(timeout=30)
    assert result.exit_code == 0, result.output
    assert got and b"<svg" in got[0] and stat.S_ISFIFO(os.lstat(out / "frame-000.svg").st_mode)
    assert (out / "frame-001.svg").is_symlink() and "<svg" in (tmp_path / "outside.svg").read_text()
    assert only(out, "frame-000.svg", "frame-001.svg", "frame-002.svg")


def test_descriptor_links_are_written_through():
    read_end, write_end = os.pipe()
    try:
        atomic.write_bytes(Path(f"/proc/self/fd/{write_end}"), b"through the pipe")
        assert os.read(read_end, 100) == b"through the pipe"
    except InputError:
        pytest.skip("no /proc/self/fd here")
    finally:
        os.close(read_end)
        os.close(write_end)


def test_dev_paths_are_never_renamed_over():
    # Only the decision is tested: the special files themselves are left alone.
    assert atomic.writes_through(Path("/dev/stdout"))
    assert atomic.writes_through(Path("/dev/does-not-exist"))


def test_regular_files_are_still_replaced_atomically(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    inode = target.stat().st_ino
    atomic.write_text(target, "new")
    assert target.read_text() == "new" and target.stat().st_ino != inode
    assert only(tmp_path, "out.json")


def test_what_a_function_writes_replaces_a_file_whole_or_not_at_all(tmp_path):
    target = tmp_path / "entry.npz"
    target.write_text("old")
    atomic.write_with(target, lambda fh: (fh.write(b"ne"), fh.write(b"w")))
    assert target.read_text() == "new" and only(tmp_path, "entry.npz")

    def failing(fh):
        fh.write(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(InputError, match=r"entry.npz: cannot write: No space left on device$"):
        atomic.write_with(target, failing)
    assert target.read_text() == "new" and only(tmp_path, "entry.npz")
    null = make_device(tmp_path / "null", NULL)
    atomic.write_with(null, lambda fh: fh.write(b"through"))
    assert is_char_device(null) and only(tmp_path, "entry.npz", "null")


def test_a_multi_file_job_replaces_nothing_if_one_target_is_bad(tmp_path):
    keep = tmp_path / "a.png"
    keep.write_bytes(b"old")
    (tmp_path / "b.svg").mkdir()
    with pytest.raises(InputError, match="b.svg: is a directory"):
        atomic.write_all([(keep, b"new"), (tmp_path / "b.svg", b"new")])
    assert keep.read_bytes() == b"old" and only(tmp_path, "a.png", "b.svg")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_permission_denied_is_one_error(tmp_path):
    locked = tmp_path / "ro"
    locked.mkdir()
    (locked / "out.json").write_text("old")
    locked.chmod(0o500)
    try:
        with pytest.raises(InputError, match="cannot write here: Permission denied"):
            atomic.write_text(locked / "out.json", "new")
        assert (locked / "out.json").read_text() == "old"
    finally:
        locked.chmod(0o700)


def test_a_full_device_among_the_files_of_a_job_replaces_none_of_them(tmp_path):
    # The sheet's PNG was renamed into place before its SVG's device was found full.
    keep = tmp_path / "s.png"
    keep.write_bytes(b"old")
    full = make_device(tmp_path / "full", FULL)
    with pytest.raises(InputError, match="No space left"):
        atomic.write_all([(keep, b"new"), (full, b"svg")])
    assert keep.read_bytes() == b"old" and only(tmp_path, "s.png", "full")
    result = CliRunner().invoke(main, ["morph", CASE, "--format", "sheet", "-o", str(tmp_path / "t.svg")])
    assert result.exit_code == 0
    (tmp_path / "t.svg").unlink()
    (tmp_path / "t.svg").symlink_to(full)
    png = (tmp_path / "t.png").read_bytes()
    result = CliRunner().invoke(main, ["morph", CASE, "--format", "sheet", "--fill", "#123456",
                                       "-o", str(tmp_path / "t.svg")])
    assert result.exit_code == 1 and (tmp_path / "t.png").read_bytes() == png


def test_frames_into_a_directory_replace_none_if_one_target_is_a_directory(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    for k in range(5):
        (frames / f"frame-{k:03d}.svg").write_text("old")
    (frames / "frame-003.svg").unlink()
    (frames / "frame-003.svg").mkdir()
    with pytest.raises(InputError, match="frame-003.svg: is a directory"):
        atomic.write_files(frames, [(f"frame-{k:03d}.svg", "new") for k in range(5)])
    assert [p.read_text() for p in sorted(frames.glob("*.svg")) if p.is_file()] == ["old"] * 4
    assert sorted(p.name for p in frames.iterdir()) == [f"frame-{k:03d}.svg" for k in range(5)]


@pytest.mark.parametrize("fmt", ["json", "svg"])
def test_a_replaced_file_keeps_its_permissions(tmp_path, fmt):
    out = tmp_path / ("out.json" if fmt == "json" else "frames")
    args = ["morph", CASE, "--format", fmt, "--frames", "3", "-o", str(out)]
    assert CliRunner().invoke(main, args).exit_code == 0
    private = out if fmt == "json" else out / "frame-001.svg"
    private.chmod(0o600)
    before = private.read_bytes()
    private.write_text("old")
    assert CliRunner().invoke(main, args).exit_code == 0
    assert private.read_bytes() == before and stat.S_IMODE(private.stat().st_mode) == 0o600
    if fmt == "svg":  # the others as a new file is made
        umask = os.umask(0)
        os.umask(umask)
        assert stat.S_IMODE((out / "frame-000.svg").stat().st_mode) == 0o666 & ~umask


def test_a_killed_runs_temporary_files_are_removed_by_the_next_write(tmp_path):
    out = tmp_path / "out.json"
    stale, fresh = tmp_path / f".out.json.{'a' * 12}.tmp", tmp_path / f".out.json.{'b' * 12}.tmp"
    others = [tmp_path / ".out.json.x.tmp", tmp_path / f".other.json.{'c' * 12}.tmp"]
    for p in (stale, fresh, *others):
        p.write_text("left")
    for p in (stale, *others):
        os.utime(p, (1e9, 1e9))
    atomic.write_text(out, "new")
    assert out.read_text() == "new"
    assert not stale.exists() and fresh.exists() and all(p.exists() for p in others)


def test_a_temporary_name_is_cut_at_a_characters_start():
    """Cut by bytes mid-character, the name was not UTF-8 (file systems that insist on it
    would refuse a legal 255-byte output name)."""
    from polymorph_cli.io.atomic import NAME_MAX, _stem

    name = "é" * 125 + ".json"  # 255 bytes
    for added in (14, 18, 19):
        stem = _stem(name, added)
        raw = stem.encode("utf-8")  # (a lone byte would be a surrogate here, and fail)
        assert len(raw) + added <= NAME_MAX and name.startswith(stem) and len(raw) >= NAME_MAX - added - 1
    assert _stem("short.json", 18) == "short.json"


def test_an_earlier_file_that_cannot_be_removed_is_a_warning_once_the_new_ones_are_in(tmp_path, monkeypatch):
    (tmp_path / "frame-009.svg").write_text("old")
    real = Path.unlink

    def refusing(self, *args, **kwargs):
        if self.name == "frame-009.svg":
            raise PermissionError(13, "Permission denied")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "unlink", refusing)
    said: list[str] = []
    written = atomic.write_files(tmp_path, [("frame-000.svg", "new")], lambda name: name.startswith("frame-"),
                                 said.append)
    assert [p.name for p in written] == ["frame-000.svg"] and (tmp_path / "frame-000.svg").read_text() == "new"
    assert len(said) == 1 and "frame-009.svg" in said[0] and "Permission denied" in said[0]
