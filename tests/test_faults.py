"""Faults: runs killed with SIGKILL at any moment, and batch runs sharing one cache while
`polymorph cache clear` empties it.

A SIGKILL cannot be caught, so nothing is cleaned up after one. What must hold is what a
user or a later run can see: each output is absent or whole and identical to an
undisturbed run's, every cache entry under its final name is whole, and a later run with
the same cache gives the same bytes. Temporary files a killed run leaves behind are hidden
names ending in ".tmp" (a frame job writing into an existing directory leaves a hidden
".polymorph-*" folder in it): no output name or glob matches them, and `cache clear`
removes the cache's. Every run here is a real process; the kills come at a list of fixed
delays and, so that the short moments of writing are certainly hit, at every rename and
every temporary file a run makes (the process kills itself there). Any outcome of a kill
must be valid, so nothing here depends on timing.
"""

import os
import re
import signal
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from polymorph_cli import MorphParams, cache, records
from polymorph_cli.cli import main
from polymorph_cli.core.pipeline import represent
from polymorph_cli.errors import InputError
from tests.conftest import SAMPLES, star_polygon

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")

ROOT = Path(__file__).resolve().parent.parent
BIG = str(SAMPLES / "coast-to-2.json")  # 640 and 79 vertices: 400 frames take a second or two
LONG, SHORT = 400, 4  # frames: runs to kill at a delay; runs to kill at each write, and reruns
#: Output name under a run's folder, for each format. A sheet is two files: the PNG is
#: replaced first, so the SVG (the file a Makefile rule names) never stands without it.
OUTPUTS = {"json": "frames.json", "svg": "frames", "sheet": "sheet.svg"}
#: What a killed run may leave beside its outputs and in the cache.
TEMPORARY = re.compile(r"\..+\.tmp|\.polymorph-.+")
CACHE_TEMPORARY = re.compile(r"\..+\.(rep|pair|fold)\.arrays\..+\.tmp")

# Runs the CLI and SIGKILLs it at the Nth call of one function: "replace N" just before
# the Nth os.replace (its file complete, not yet renamed), "mkstemp N" and "mkdtemp N"
# just after the Nth temporary file or folder is made (still empty). N = 0: no kill, the
# number of calls on stderr.
KILL_AT = r"""
import atexit, os, runpy, signal, sys, tempfile, threading
name, at = sys.argv[1], int(sys.argv[2])
del sys.argv[1:3]
atexit.register(lambda: print(f"planted calls: {calls}", file=sys.stderr))
if name == "mkstemp":  # the atomic writer's own mkstemp (it does not import tempfile)
    import polymorph_cli.io.atomic as owner
    name = "_mkstemp"
else:
    owner = os if name == "replace" else tempfile
real = getattr(owner, name)
calls = 0
counting = threading.Lock()  # the cache's writer thread calls these too: each call its own number
def planted(*args, **kwargs):
    global calls
    with counting:
        calls += 1
        mine = calls
    if mine == at and name == "replace":
        os.kill(os.getpid(), signal.SIGKILL)
    result = real(*args, **kwargs)
    if mine == at:
        os.kill(os.getpid(), signal.SIGKILL)
    return result
setattr(owner, name, planted)
runpy.run_module("polymorph_cli", run_name="__main__")
"""


def morph_args(case: str, fmt: str, out: Path, cache_dir: Path, frames: int | None = None) -> list[str]:
    return ["morph", case, "--format", fmt, "-o", str(out), "--cache-dir", str(cache_dir),
            *(["--frames", str(frames)] if frames else [])]


# Many runs at once: one BLAS thread each, or they only get in each other's way.
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
ENV.pop("POLYMORPH_DEBUG", None)


def polymorph(*args: str, prefix: tuple[str, ...] = ("-m", "polymorph_cli")) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *prefix, *args], cwd=ROOT, env=ENV, capture_output=True,
                          text=True, timeout=120)


def visible(folder: Path) -> dict[str, bytes]:
    """The files under `folder` a user would take for output (no hidden part in their path)."""
    if not folder.is_dir():
        return {}
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and not any(part.startswith(".") for part in p.relative_to(folder).parts)}


ENTRY_SUFFIXES = (cache.SUFFIX, cache.PAIR_SUFFIX, cache.REPAIR_SUFFIX)


def hidden(folder: Path) -> list[Path]:
    """Hidden names in `folder` and in the folders it holds (where frames go)."""
    found = []
    for p in [folder, *(d for d in folder.rglob("*") if d.is_dir() and not d.name.startswith("."))]:
        found += [q for q in p.iterdir() if q.name.startswith(".")] if p.is_dir() else []
    return found


def assert_clean_exit(res: subprocess.CompletedProcess, what: str) -> None:
    assert res.returncode == 0, f"{what}: exit {res.returncode}: {res.stderr[-2000:]}"
    assert "Traceback" not in res.stderr and "Error" not in res.stderr, f"{what}: {res.stderr[-2000:]}"


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Undisturbed runs of BIG, SHORT frames in every format and LONG in those killed at a
    delay: their visible files, and the cache entries they make (entries are
    byte-for-byte reproducible)."""
    base = tmp_path_factory.mktemp("reference")
    jobs = [(fmt, LONG) for fmt in DELAYS] + [(fmt, SHORT) for fmt in OUTPUTS]

    def run(job):
        fmt, frames = job
        out = base / f"{fmt}-{frames}"
        out.mkdir()
        res = polymorph(*morph_args(BIG, fmt, out / OUTPUTS[fmt], base / f"cache-{fmt}-{frames}", frames))
        assert_clean_exit(res, f"reference {job}")
        assert not hidden(out)
        return job, visible(out)

    with ThreadPoolExecutor(2) as pool:
        files = dict(pool.map(run, jobs))
    entries = {p.name: p.read_bytes() for p in (base / f"cache-json-{SHORT}").iterdir()}
    # The source ring's representation (the 79-vertex target is computed, not stored), the
    # prepared pair and its fold repair.
    assert len(entries) == 3 and all(name.endswith(ENTRY_SUFFIXES) for name in entries)
    for fmt, frames in jobs:  # every run found the same three entries
        assert {p.name: p.read_bytes() for p in (base / f"cache-{fmt}-{frames}").iterdir()} == entries
    return files, entries


def check_after_kill(out: Path, cache_dir: Path, fmt: str, want: dict[str, bytes],
                     entries: dict[str, bytes], what: str) -> None:
    got = visible(out)
    for name, data in got.items():
        assert name in want and data == want[name], f"{what}: {name} is not the whole output"
    if fmt == "sheet":  # the PNG alone may be there: it is replaced first
        assert set(got) in (set(), {"sheet.png"}, set(want)), f"{what}: {sorted(got)}"
    else:
        assert set(got) in (set(), set(want)), f"{what}: {len(got)} of {len(want)} files"
    for p in hidden(out):
        assert TEMPORARY.fullmatch(p.name), f"{what}: {p} left beside the output"
    if cache_dir.is_dir():
        for p in cache_dir.iterdir():
            if p.name.endswith(ENTRY_SUFFIXES):
                assert entries.get(p.name) == p.read_bytes(), f"{what}: cache entry {p.name} is not whole"
            else:
                assert CACHE_TEMPORARY.fullmatch(p.name), f"{what}: {p.name} in the cache"


def rerun_matches(out_dir: Path, cache_dir: Path, fmt: str, want: dict[str, bytes], what: str) -> None:
    """A later normal run with the same cache: no warning (no entry was damaged), same bytes."""
    out_dir.mkdir(exist_ok=True)
    res = polymorph(*morph_args(BIG, fmt, out_dir / OUTPUTS[fmt], cache_dir, SHORT), "-v")
    assert_clean_exit(res, f"{what}, rerun")
    assert "warning" not in res.stderr, f"{what}, rerun: {res.stderr}"
    assert visible(out_dir) == want, f"{what}, rerun: output differs from the reference"


#: Seconds after the start: in start-up, around the cache writes (about 0.4 s on an idle
#: machine), computing the frames, writing them (near the end), after the end. Sheets
#: are killed at every write below.
DELAYS = {"json": (0.05, 0.4, 0.9, 1.8), "svg": (0.4, 1.5)}


def test_a_run_killed_after_any_delay_leaves_whole_files_or_none(tmp_path, reference):
    files, entries = reference

    def trial(job):
        fmt, delay = job
        run = tmp_path / f"{fmt}-{delay}"
        (run / "out").mkdir(parents=True)
        proc = subprocess.Popen(
            [sys.executable, "-m", "polymorph_cli",
             *morph_args(BIG, fmt, run / "out" / OUTPUTS[fmt], run / "cache", LONG)],
            cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            proc.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
        rc = proc.wait(timeout=120)
        what = f"{fmt} killed after {delay} s"
        assert rc in (0, -signal.SIGKILL), f"{what}: exit {rc}"
        check_after_kill(run / "out", run / "cache", fmt, files[fmt, LONG], entries, what)
        if (run / "cache").is_dir() and any((run / "cache").iterdir()):
            # The cache is the same whatever the format: rerun the quickest.
            rerun_matches(run / "again", run / "cache", "json", files["json", SHORT], what)
        return rc

    jobs = [(fmt, delay) for fmt, delays in DELAYS.items() for delay in delays]
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(trial, jobs))


# Where to plant a kill, for each job: the function, and whether the frames' directory is
# there before the run (as `mkdir -p` in a Makefile rule leaves it).
PLANTED = [("json", "mkstemp", False), ("json", "replace", False), ("sheet", "replace", False),
           ("svg", "mkdtemp", False), ("svg", "replace", False), ("svg", "replace", True)]


@pytest.mark.parametrize("fmt, function, existing", PLANTED,
                         ids=[f"{f}-{fn}{'-existing-dir' if e else ''}" for f, fn, e in PLANTED])
def test_a_run_killed_at_every_write_leaves_whole_files_or_none(tmp_path, reference, fmt, function,
                                                                existing):
    """A run counts the calls; then one run is killed at each: every cache entry and
    every output is hit while staged, and before or after its rename."""
    files, entries = reference
    want = files[fmt, SHORT]

    def trial(at: int) -> subprocess.CompletedProcess:
        run = tmp_path / str(at)
        out = run / "out"
        (out / OUTPUTS[fmt] if existing else out).mkdir(parents=True)
        res = polymorph(function, str(at), *morph_args(BIG, fmt, out / OUTPUTS[fmt], run / "cache", SHORT),
                        prefix=("-c", KILL_AT))
        if at == 0:
            assert_clean_exit(res, f"{fmt}, counting {function}")
            assert visible(out) == want and not hidden(out)
            return res
        what = f"{fmt} killed at {function} #{at}"
        assert res.returncode == -signal.SIGKILL, f"{what}: exit {res.returncode}: {res.stderr}"
        if existing and fmt == "svg":
            # Frames going into a directory that is already there are moved in one by one
            # (the user's folder is never swapped for another): each frame is whole, but a
            # kill among the moves leaves only some. A Makefile rule stamps the folder
            # after the run (frames/.done), so an unfinished one is redone.
            for name, data in visible(out).items():
                assert want.get(name) == data, f"{what}: {name} is not whole"
            for p in hidden(out):
                assert TEMPORARY.fullmatch(p.name), f"{what}: {p} left beside the output"
        else:
            check_after_kill(out, run / "cache", fmt, want, entries, what)
        # The same command again, into the same place, with the same cache.
        rerun_matches(out, run / "cache", fmt, want, what)
        # What the killed run left in the cache, `cache clear` removes.
        cache.clear(run / "cache")
        assert not any((run / "cache").iterdir())
        return res

    calls = int(re.findall(r"planted calls: (\d+)", trial(0).stderr)[-1])
    assert calls >= (4 if function != "mkdtemp" else 1)  # three cache entries and the output
    # The cache entries come first, as in every format: json-replace kills there.
    points = range(4 if function == "replace" and fmt != "json" else 1, calls + 1)
    if existing:  # the frames are moved one by one: the first move and the last
        points = (points[0], points[-1])
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(trial, points))


BATCH = ("coast-to-2", "circle30-to-flower800", "star-to-cross")  # rings stored, and not


def batch_jobs(root: Path, cache_dir: Path) -> list[list[str]]:
    return [morph_args(str(SAMPLES / f"{name}.json"), fmt, root / name / OUTPUTS[fmt], cache_dir)
            for name in BATCH for fmt in ("json", "svg")]


def run_batch(jobs: list[list[str]], workers: int) -> list[subprocess.CompletedProcess]:
    def one(args: list[str]) -> subprocess.CompletedProcess:
        Path(args[args.index("-o") + 1]).parent.mkdir(parents=True, exist_ok=True)  # as make does
        return polymorph(*args)

    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(one, jobs))


def run_alone(jobs: list[list[str]]) -> list[str]:
    """The jobs one after another in this process (no start-up to pay): their stderr."""
    said = []
    for args in jobs:
        Path(args[args.index("-o") + 1]).parent.mkdir(parents=True, exist_ok=True)
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 0, f"{args}: {res.output}"
        said.append(res.output)
    return said


def test_two_batches_on_one_cache_while_it_is_cleared(tmp_path):
    """`make -j4 samples` twice at once on one cache, `polymorph cache clear` in a loop:
    every process exits 0 and every output is the bytes an undisturbed run writes."""
    want_root, want_cache = tmp_path / "reference", tmp_path / "reference-cache"
    run_alone(batch_jobs(want_root, want_cache))
    want = visible(want_root)
    entries = {p.name: p.read_bytes() for p in want_cache.iterdir()}
    assert len(want) > 3 * len(BATCH) and not hidden(want_root)

    out, shared = tmp_path / "out", tmp_path / "cache"
    done = threading.Event()
    clears: list[subprocess.CompletedProcess] = []

    def clear_in_a_loop() -> None:
        while not clears or not done.is_set():
            clears.append(polymorph("cache", "clear", "--cache-dir", str(shared)))

    clearer = threading.Thread(target=clear_in_a_loop)
    clearer.start()
    try:
        with ThreadPoolExecutor(2) as pools:
            batches = list(pools.map(lambda _: run_batch(batch_jobs(out, shared), 4), range(2)))
    finally:
        done.set()
        clearer.join()
    for res in [*batches[0], *batches[1]]:
        # A clear may take a run's staged entry away before its rename: a warning, no more.
        assert_clean_exit(res, " ".join(res.args[2:]))
    for res in clears:
        assert_clean_exit(res, "cache clear")
        assert res.stdout.startswith("removed ")
    assert visible(out) == want
    assert not hidden(out)
    # Whatever the batches left in the cache is whole: runs read it without a word and
    # fill in what the clears took (JSON alone: the same entries), no temporary file left.
    again = [[*args, "-v"] for args in batch_jobs(tmp_path / "again", shared) if "json" in args]
    for said in run_alone(again):
        assert "warning" not in said, said
    assert visible(tmp_path / "again") == {k: v for k, v in want.items() if k.endswith(".json")}
    assert {p.name: p.read_bytes() for p in shared.iterdir()} == entries


def test_a_damaged_cache_entry_is_never_read_as_valid(rng):
    """Truncations and a flipped bit in every byte of an entry (tests/test_cache.py has
    one of each, through the store): a truncated entry is CorruptEntry; a flipped one
    is too, or the bit is one nothing reads (the padding between arrays) and the very
    arrays come back."""
    p = star_polygon(rng, 8)  # a small entry: headers are most of it
    rep = represent(p, MorphParams())
    key = cache.entry_key(p, MorphParams())
    data = cache.encode(rep, p, key)
    for n in range(0, len(data), 3):
        with pytest.raises(cache.CorruptEntry):
            cache.decode(data[:n])
    for i in range(len(data)):
        try:
            got, points, got_key = cache.decode(data[:i] + bytes([data[i] ^ 1 << i % 8]) + data[i + 1:])
        except cache.CorruptEntry:
            continue
        assert got_key == key and np.array_equal(points, p), f"bit {i % 8} of byte {i}"
        for field in records.fields(rep):
            np.testing.assert_array_equal(getattr(got, field.name), getattr(rep, field.name))


def test_a_rep_file_of_an_earlier_version_reads_and_one_zipfile_cannot_open_is_corrupt(tmp_path, rng):
    """.rep files used to be .npz archives: they still read. One flipped bit in a
    member's compression method: zipfile raises NotImplementedError, which used to end
    the run as an internal error."""
    import io

    p = star_polygon(rng, 400)
    rep = represent(p, MorphParams())
    buf = io.BytesIO()
    np.savez(buf, **cache._entry_arrays(rep, p, cache.entry_key(p, MorphParams()), {"input": p}))
    old = tmp_path / "old.rep"
    old.write_bytes(buf.getvalue())
    vertices, got, _, key = cache.read_rep(old)
    assert key == cache.entry_key(p, MorphParams()) and np.array_equal(vertices, p)
    np.testing.assert_array_equal(got.vectors, rep.vectors)
    data = bytearray(buf.getvalue())
    data[data.find(b"PK\x01\x02") + 10] ^= 0x01  # central directory: compression method
    old.write_bytes(bytes(data))
    with pytest.raises(InputError, match="not a valid representation file"):
        cache.read_rep(old)


# SIGTERM (a CI job's timeout) at the Nth call of a function, while an output is staged:
# a JSON file is written as its frames are made, SVG frames into a temporary folder.
TERM_AT = r"""
import importlib, os, runpy, signal, sys
where, name, at = sys.argv[1], sys.argv[2], int(sys.argv[3])
del sys.argv[1:4]
module, _, cls = where.partition(":")
owner = importlib.import_module(module)
owner = getattr(owner, cls) if cls else owner
real = getattr(owner, name)
calls = 0
def planted(*args, **kwargs):
    global calls
    calls += 1
    if calls == at:
        os.kill(os.getpid(), signal.SIGTERM)
    return real(*args, **kwargs)
setattr(owner, name, planted)
runpy.run_module("polymorph_cli", run_name="__main__")
"""


@pytest.mark.parametrize("fmt, where, name", [("json", "polymorph_cli.io.jsonio", "_frame_text"),
                                              ("svg", "pathlib:Path", "write_text")])
def test_a_terminated_run_removes_its_temporary_files(tmp_path, fmt, where, name):
    out = tmp_path / "out"
    out.mkdir()
    res = polymorph(where, name, "2", "morph", BIG, "--format", fmt, "-o", str(out / OUTPUTS[fmt]), "--no-cache",
                    "--frames", str(SHORT), prefix=("-c", TERM_AT))
    assert res.returncode == 128 + signal.SIGTERM, res.stderr
    assert "Traceback" not in res.stderr
    assert not visible(out) and not hidden(out)


def _standard_output_run(args: list[str], stdout, limit: int | None = None) -> subprocess.CompletedProcess:
    import resource

    def cap() -> None:
        if limit is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "polymorph_cli", *args], cwd=ROOT, env=ENV, stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=120, preexec_fn=cap)


def test_standard_output_cut_short_is_an_error_not_a_success(tmp_path):
    # A file's buffered writer returns a short count at a size limit (or a full disk) and
    # raises nothing: the morph said "wrote" with a fifth of the frames file written.
    case = str(SAMPLES / "S-to-2.json")
    with open(tmp_path / "out.json", "wb") as out:
        res = _standard_output_run(["morph", case, "--no-cache"], out, limit=20_000)
    assert res.returncode == 1 and "standard output: cannot write: File too large" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    with open(tmp_path / "whole.json", "wb") as out:
        assert _standard_output_run(["morph", case, "--no-cache"], out).returncode == 0
    assert (tmp_path / "whole.json").stat().st_size > 20_000


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("command", [["score", "{frames}"], ["check", "{frames}", "{frames}"],
                                     ["cache", "info", "--cache-dir", "{cache}"]])
def test_reports_to_a_full_or_closed_standard_output_are_one_line(tmp_path, command):
    frames = tmp_path / "f.json"
    assert CliRunner().invoke(main, ["morph", str(SAMPLES / "star-to-cross.json"), "--no-cache", "-o",
                                     str(frames)]).exit_code == 0
    args = [a.format(frames=frames, cache=tmp_path / "cache") for a in command]
    with open("/dev/full", "wb") as full:
        res = _standard_output_run(args, full)
    assert res.returncode == 1 and res.stderr.strip() == "Error: standard output: cannot write: No space left on device"
    res = subprocess.run([sys.executable, "-m", "polymorph_cli", *args], cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, timeout=120, pass_fds=(), close_fds=True,
                         preexec_fn=lambda: os.close(1))
    assert res.returncode == 1 and res.stderr.strip() == "Error: standard output: cannot write: it is closed"
