import io
import json

import numpy as np
import pytest
from click.testing import CliRunner

from polymorph_cli import MorphParams, cache
from polymorph_cli.cache import RepresentationCache, entry_key, info
from polymorph_cli.cli import main
from polymorph_cli.core.pipeline import represent
from polymorph_cli.io import arrays as arrays_file
from tests.conftest import SAMPLES, star_polygon

CASE = str(SAMPLES / "outline3000-turned.json")  # rings large enough to be stored


def test_second_run_hits_and_gives_the_same_representation(tmp_path, rng):
    p = star_polygon(rng, 400)
    store = RepresentationCache(tmp_path)
    first = store.represent(p, MorphParams())
    again = RepresentationCache(tmp_path).represent(p, MorphParams())
    direct = represent(p, MorphParams())
    assert store.misses == 1
    np.testing.assert_array_equal(again.vectors, direct.vectors)
    np.testing.assert_array_equal(again.along, first.along)
    assert again.noise == first.noise
    assert again.steps == direct.steps and again.centroid == direct.centroid


def test_key_covers_vertices_and_parameters(rng):
    p = star_polygon(rng, 50)
    base = entry_key(p, MorphParams())
    assert entry_key(p, MorphParams(max_levels=7)) != base
    assert entry_key(p, MorphParams(scheme="explicit")) != base
    q = p.copy()
    q[3, 0] = np.nextafter(q[3, 0], 9.0)
    assert entry_key(q, MorphParams()) != base


def test_corrupt_or_truncated_entries_are_reported_and_recomputed(tmp_path, rng):
    p = star_polygon(rng, 400)
    RepresentationCache(tmp_path).represent(p, MorphParams())
    (entry,) = tmp_path.glob(f"*{cache.SUFFIX}")
    data = entry.read_bytes()
    for damaged in (data[: len(data) // 2], data[:200] + bytes([data[200] ^ 0xFF]) + data[201:]):
        entry.write_bytes(damaged)
        warnings = []
        store = RepresentationCache(tmp_path, warnings.append)
        rep = store.represent(p, MorphParams())
        assert store.misses == 1 and len(warnings) == 1 and "corrupt" in warnings[0]
        np.testing.assert_array_equal(rep.vectors, represent(p, MorphParams()).vectors)
        assert entry.read_bytes() == data  # rewritten whole


def test_cli_uses_the_cache_and_reports_it(tmp_path):
    runner = CliRunner()
    args = ["morph", CASE, "-v", "--cache-dir", str(tmp_path), "-o", str(tmp_path / "a.json")]
    first = runner.invoke(main, args)
    second = runner.invoke(main, args)
    assert "rings: 0 hits, 2 misses; ring pairs: 0 hits, 1 misses;" in first.output
    # The pair entry holds all the rerun needs: the representations are not read.
    assert "rings: 0 hits, 0 misses; ring pairs: 1 hits, 0 misses;" in second.output
    assert "fold repair: probed, and kept" in first.output and "fold repair: from the cache" in second.output
    fresh = runner.invoke(main, [*args[:-1], str(tmp_path / "fresh.json"), "--no-cache"])
    assert fresh.exit_code == 0 and (tmp_path / "a.json").read_bytes() == (tmp_path / "fresh.json").read_bytes()
    # two representations, the pair, and the fold repair's findings (none: it does not fold)
    assert info(tmp_path)[0] == 4
    res = runner.invoke(main, ["cache", "info", "--cache-dir", str(tmp_path)])
    assert "4 entries (2 representations, 1 ring pairs, 1 fold findings)" in res.output
    res = runner.invoke(main, ["cache", "clear", "--cache-dir", str(tmp_path)])
    assert "removed 4 entries" in res.output and info(tmp_path)[0] == 0
    runner.invoke(main, [*args, "--no-cache"])
    assert info(tmp_path)[0] == 0


def test_small_rings_are_computed_not_stored(tmp_path):
    from polymorph_cli.cache import CACHED_FROM

    case = SAMPLES / "comb-to-hand.json"  # 21 and 39 vertices
    assert max(len(r) for r in json.loads(case.read_text()).values() if isinstance(r, list)) < CACHED_FROM
    res = CliRunner().invoke(main, ["morph", str(case), "-v", "--cache-dir", str(tmp_path), "-o", str(tmp_path / "a.json")])
    assert res.exit_code == 0 and "rings: 0 hits, 0 misses, 2 small rings computed" in res.output
    assert "ring pairs: 0 hits, 0 misses, 1 not stored" in res.output
    assert info(tmp_path)[0] == 0  # nor the findings of a small pair that does not fold


def test_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("POLYMORPH_CACHE_DIR", str(tmp_path / "env-cache"))
    CliRunner().invoke(main, ["morph", CASE, "-o", str(tmp_path / "a.json")])
    assert info(tmp_path / "env-cache")[0] == 4


def test_prepare_writes_a_rep_that_morph_takes_in_place_of_the_shape(tmp_path):
    runner = CliRunner()
    svg = SAMPLES / "svg" / "blob.svg"
    rep = tmp_path / "blob.rep"
    assert runner.invoke(main, ["prepare", str(svg), "-o", str(rep)]).exit_code == 0
    hand = SAMPLES / "svg" / "hand.svg"
    with_rep = runner.invoke(main, ["morph", str(rep), str(hand), "-v", "--no-cache",
                                    "-o", str(tmp_path / "a.json")])
    assert "1 hits, 1 misses" in with_rep.output
    plain = runner.invoke(main, ["morph", str(svg), str(hand), "--no-cache", "-o", str(tmp_path / "b.json")])
    assert plain.exit_code == 0
    a = json.loads((tmp_path / "a.json").read_text())
    b = json.loads((tmp_path / "b.json").read_text())
    assert a["frames"] == b["frames"]
    # Other evolution parameters: recomputed, not trusted.
    other = runner.invoke(main, ["morph", str(rep), str(hand), "-v", "--no-cache", "--max-levels", "5",
                                 "-o", str(tmp_path / "c.json")])
    assert "0 hits, 2 misses" in other.output


def test_corrupt_rep_file_is_one_line(tmp_path):
    bad = tmp_path / "bad.rep"
    bad.write_bytes(b"not a zip")
    res = CliRunner().invoke(main, ["morph", str(bad), str(SAMPLES / "svg" / "hand.svg")])
    assert res.exit_code == 1 and "not a valid representation file" in res.output


def test_a_rerun_of_a_folding_pair_takes_its_fold_repair_from_the_cache(tmp_path):
    from polymorph_cli.cache import REPAIR_SUFFIX

    runner = CliRunner()
    case = str(SAMPLES / "coast-to-2.json")

    def run(out, *extra):
        res = runner.invoke(main, ["morph", case, "-v", "--cache-dir", str(tmp_path), "-o", str(tmp_path / out), *extra])
        assert res.exit_code == 0, res.output
        return res.output

    assert "fold repair: probed, and kept in the cache" in run("a.json", "--frames", "5")
    # The findings depend on the pair alone: another frame count reuses them.
    assert "fold repair: from the cache" in run("b.json")
    (entry,) = tmp_path.glob(f"*{REPAIR_SUFFIX}")
    runner.invoke(main, ["morph", case, "--no-cache", "-q", "-o", str(tmp_path / "fresh.json")])
    assert (tmp_path / "b.json").read_bytes() == (tmp_path / "fresh.json").read_bytes()
    data = entry.read_bytes()
    entry.write_bytes(data[:100] + bytes([data[100] ^ 0xFF]) + data[101:])
    output = run("c.json")
    assert "is corrupt" in output and "probed, and kept in the cache" in output
    assert (tmp_path / "c.json").read_bytes() == (tmp_path / "fresh.json").read_bytes()
    assert entry.read_bytes() == data  # rewritten whole


@pytest.mark.parametrize("name", ["records.py", "types.py", "repair.py"])
def test_the_code_digest_covers_the_modules_that_build_core_values(monkeypatch, name):
    from pathlib import Path

    from polymorph_cli import cache

    cache._code_digest.cache_clear()
    digest = cache._code_digest()
    read = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: read(self) + (b"#" if self.name == name else b""))
    cache._code_digest.cache_clear()
    assert cache._code_digest() != digest
    monkeypatch.undo()
    cache._code_digest.cache_clear()


def test_fold_repair_entries_are_keyed_by_the_numerical_libraries_versions(monkeypatch):
    # The repair's solves go through LAPACK (scipy) and its tests through GEOS (shapely):
    # another version may move the repaired vertices, so its entries must be misses.
    import scipy
    import shapely

    from polymorph_cli import cache

    cache._code_digest.cache_clear()
    digest = cache._code_digest()
    assert digest
    assert scipy.__version__ in cache._scipy_version()  # read without importing scipy
    for module in (np, shapely):
        cache._code_digest.cache_clear()
        monkeypatch.setattr(module, "__version__", module.__version__ + ".other")
        assert cache._code_digest() != digest
        monkeypatch.undo()
    cache._code_digest.cache_clear()
    monkeypatch.setattr(cache, "_scipy_version", lambda: scipy.__version__ + ".other")
    assert cache._code_digest() != digest
    monkeypatch.undo()
    cache._code_digest.cache_clear()
    assert cache._code_digest() == digest


class _Store:
    """A RepairStore in memory."""

    def __init__(self):
        self.entries = {}

    def load(self, identity):
        return self.entries.get(identity)

    def save(self, identity, state):
        self.entries[identity] = state


def test_a_shape_keeps_what_it_settled_with_its_fold_repair(monkeypatch):
    # at-to-a's hole is closed over spans that probing the repair's blend decides: a rerun
    # takes them from the store, and a stored entry that does not fit is probed again.
    from polymorph_cli.core import shape_pipeline
    from polymorph_cli.io import inputs

    loaded = inputs.load((SAMPLES / "at-to-a.json",))
    times = np.linspace(0, 1, 9)
    store = _Store()

    def made():
        prepared = shape_pipeline.prepare_shape(loaded.source, loaded.target, loaded.pairs, repairs=store)
        return prepared, prepared.frames(times)

    first, frames = made()
    (state,) = store.entries.values()
    assert first.closures and {"settled_lifetimes", "settled_closures", "times"} <= state.keys()
    settle = shape_pipeline.PreparedShape._settle
    calls = []
    monkeypatch.setattr(shape_pipeline.PreparedShape, "_settle", lambda self, *a: calls.append(1) or settle(self, *a))
    again, frames_again = made()
    assert not calls and again.closures == first.closures and np.array_equal(frames_again, frames)
    state["settled_closures"] = np.array([[99.0, 0.25, 0.5]])  # a ring with no closures
    _, frames_probed = made()
    assert calls == [1] and np.array_equal(frames_probed, frames)
    assert store.entries[first.identity]["settled_closures"].shape == (len(sum(first.closures.values(), [])), 3)


def test_a_stored_settled_state_that_settling_could_not_make_is_refused():
    from polymorph_cli.core.shape_pipeline import _settled_from, _settled_state

    raw = (1.0, 0.5)
    good = _settled_state((0.25, 0.5), {2: [(0.125, 0.25), (0.5, 0.5)]})
    assert _settled_from(good, raw, {2}) == ((0.25, 0.5), {2: [(0.125, 0.25), (0.5, 0.5)]})
    for lives, spans, placed in [
        ((0.0, 0.5), {2: [(0.125, 0.25)]}, {2}),  # a life of nothing (it divides an age)
        ((0.25, 0.75), {2: [(0.125, 0.25)]}, {2}),  # longer than the raw life
        ((0.25,), {2: [(0.125, 0.25)]}, {2}),  # a ring short
        ((0.25, 0.5), {2: [(0.125, 0.25), (0.25, 0.5)]}, {2}),  # spans that meet
        ((0.25, 0.5), {2: [(0.1, 0.25)]}, {2}),  # not a probe time
        ((0.25, 0.5), {3: [(0.125, 0.25)]}, {2}),  # a ring with no container
    ]:
        assert _settled_from(_settled_state(lives, spans), raw, placed) is None, (lives, spans)


def test_a_shapes_settled_closures_are_kept_on_disk_and_give_the_same_bytes(tmp_path):
    from polymorph_cli.cache import REPAIR_SUFFIX

    case = str(SAMPLES / "at-to-a.json")
    outputs = []
    for name, extra in (("fresh", ["--no-cache"]), ("cold", []), ("warm", [])):
        res = CliRunner().invoke(main, ["morph", case, "-q", "--cache-dir", str(tmp_path / "cache"), *extra,
                                        "-o", str(tmp_path / f"{name}.json")])
        assert res.exit_code == 0, res.output
        outputs.append((tmp_path / f"{name}.json").read_bytes())
    assert outputs[0] == outputs[1] == outputs[2]
    (entry,) = (tmp_path / "cache").glob(f"*{REPAIR_SUFFIX}")
    kept = cache._members(entry.read_bytes())
    assert {"settled_lifetimes", "settled_closures", "times", "amounts"} <= set(kept)
    assert len(kept["settled_closures"])  # at-to-a's hole closes over spans


def test_a_pair_identity_covers_ring_sizes_and_the_representations_used():
    from polymorph_cli.core.shape import from_parts
    from polymorph_cli.core.shape_pipeline import prepare_shape

    square = [[0, 0], [4, 0], [4, 4], [0, 4]]
    beside = [[-1, 2], [-3, 4], [-5, 2], [-3, 0]]
    one = from_parts([[square], [beside]])
    # The same points, one ring's vertex moved into the other: the same bytes in a row.
    other = from_parts([[[*square, beside[0]]], [beside[1:]]])
    target = from_parts([[[[0, 0], [3, 0], [3, 3]]], [[[-2, 0], [-6, 0], [-6, 1], [-2, 1]]]])
    store = _Store()
    a = prepare_shape(one, target, repairs=store)
    b = prepare_shape(other, target, repairs=store)
    assert a.identity and a.identity != b.identity
    assert prepare_shape(one, target, repairs=store).identity == a.identity  # and it is stable

    def shifted(points, params):  # a representation that is not the computed one
        rep = represent(points, params)
        return type(rep)(rep.centroid, rep.vectors * 1.001, rep.along, rep.noise, rep.steps)

    c = prepare_shape(one, target, repairs=store, represent_fn=shifted)
    assert c.identity != a.identity


def test_a_fold_repair_entry_under_another_pairs_name_is_not_used(tmp_path):
    from polymorph_cli.cache import REPAIR_SUFFIX

    runner = CliRunner()
    out = []
    for name in ("coast-to-2", "spiral-to-comb"):
        res = runner.invoke(main, ["morph", str(SAMPLES / f"{name}.json"), "-q", "--cache-dir", str(tmp_path / name),
                                   "-o", str(tmp_path / f"{name}.json")])
        assert res.exit_code == 0, res.output
        (entry,) = (tmp_path / name).glob(f"*{REPAIR_SUFFIX}")
        out.append(entry)
    out[1].write_bytes(out[0].read_bytes())  # the coast's findings under spiral's name
    case = str(SAMPLES / "spiral-to-comb.json")
    res = runner.invoke(main, ["morph", case, "-v", "--cache-dir", str(tmp_path / "spiral-to-comb"),
                               "-o", str(tmp_path / "again.json")])
    assert "does not match its key" in res.output and "probed, and kept in the cache" in res.output
    assert (tmp_path / "again.json").read_bytes() == (tmp_path / "spiral-to-comb.json").read_bytes()


def test_a_made_up_rep_file_with_a_valid_checksum_is_refused(tmp_path, rng):
    # A .rep is a file anyone can write: a checksum proves nothing about its values.
    from polymorph_cli.cache import encode

    p = star_polygon(rng, 60)
    rep = represent(p, MorphParams())
    key = entry_key(p, MorphParams())
    for bad, says in (({"noise": 0.0}, "noise"), ({"along": rep.along[:, :1]}, "along")):
        made = type(rep)(**{**{f: getattr(rep, f) for f in ("centroid", "vectors", "along", "noise", "steps")}, **bad})
        path = tmp_path / "made.rep"
        path.write_bytes(encode(made, p, key, {"input": p}))
        res = CliRunner().invoke(main, ["morph", str(path), str(SAMPLES / "svg" / "hand.svg"), "-o", str(tmp_path / "x.json")])
        assert res.exit_code == 1 and "not a valid representation file" in res.output and says in res.output
        assert not (tmp_path / "x.json").exists()


def test_cache_counts_rings_looked_up_side_by_side(tmp_path, monkeypatch):
    from polymorph_cli.cache import PAIR_SUFFIX
    from polymorph_cli.core import pipeline

    monkeypatch.setattr(pipeline, "SIDE_BY_SIDE_FROM", 3)
    case = str(SAMPLES / "circle30-to-flower800.json")
    runner = CliRunner()
    for want in ("rings: 0 hits, 1 misses, 1 small", "rings: 1 hits, 0 misses, 1 small"):
        res = runner.invoke(main, ["morph", case, "-v", "--cache-dir", str(tmp_path), "-o", str(tmp_path / "o.json")])
        assert res.exit_code == 0 and f"cache: {want}" in res.output, res.output
        for entry in tmp_path.glob(f"*{PAIR_SUFFIX}"):  # or the rerun would not look the rings up
            entry.unlink()


def _pair_run(tmp_path, out, *extra):
    res = CliRunner().invoke(main, ["morph", CASE, "-v", "--cache-dir", str(tmp_path / "cache"),
                                    "-o", str(tmp_path / out), *extra])
    assert res.exit_code == 0, res.output
    return res.output


def test_damaged_pair_entries_are_reported_and_recomputed(tmp_path):
    from polymorph_cli.cache import PAIR_SUFFIX

    _pair_run(tmp_path, "first.json")
    (entry,) = (tmp_path / "cache").glob(f"*{PAIR_SUFFIX}")
    data = entry.read_bytes()
    # truncated; a bit of the interpolator flipped (the digest catches it)
    for damaged in (data[: len(data) // 2], data[: len(data) // 2] + bytes([data[len(data) // 2] ^ 1])
                    + data[len(data) // 2 + 1:]):
        entry.write_bytes(damaged)
        output = _pair_run(tmp_path, "again.json")
        assert "is corrupt" in output and "ring pairs: 0 hits, 1 misses" in output
        assert (tmp_path / "again.json").read_bytes() == (tmp_path / "first.json").read_bytes()
        assert entry.read_bytes() == data  # rewritten whole
    assert "ring pairs: 1 hits" in _pair_run(tmp_path, "again.json")


def test_a_pair_entry_under_another_pairs_name_is_not_used(tmp_path):
    from polymorph_cli.cache import PAIR_SUFFIX

    _pair_run(tmp_path, "first.json")
    (entry,) = (tmp_path / "cache").glob(f"*{PAIR_SUFFIX}")
    _pair_run(tmp_path, "other.json", "--max-levels", "6")  # another key
    (second,) = set((tmp_path / "cache").glob(f"*{PAIR_SUFFIX}")) - {entry}
    second.write_bytes(entry.read_bytes())
    output = _pair_run(tmp_path, "again.json", "--max-levels", "6")
    assert "does not match its key" in output and "ring pairs: 0 hits, 1 misses" in output
    assert (tmp_path / "again.json").read_bytes() == (tmp_path / "other.json").read_bytes()


def test_a_restored_pair_is_the_computed_pair(tmp_path):
    from polymorph_cli.cache import PairCache
    from polymorph_cli.core.pipeline import Prepared, prepare

    case = json.loads((SAMPLES / "outline3000-turned.json").read_text())
    p, q = np.array(case["source"], dtype=float), np.array(case["target"], dtype=float)
    store = PairCache(tmp_path)
    computed = store.prepare(p, q, None, MorphParams())
    restored = PairCache(tmp_path).prepare(p, q, None, MorphParams())
    direct = prepare(p, q, None, MorphParams())
    assert store.outcomes == ["miss"] and restored.digest == computed.digest == direct.digest
    times = np.linspace(0, 1, 9)
    np.testing.assert_array_equal(restored.frames(times), direct.frames(times))
    assert restored.start == direct.start and restored.depth == direct.depth
    # Stored values that cannot be this pair's are refused, not used.
    values = {k: np.asarray(v) for k, v in direct.values().items() if k not in Prepared.DERIVED}
    for name, bad in (("A", values["A"][:, :1]), ("omega", values["omega"] * np.nan),
                      ("source_index", values["source_index"] + 1e6), ("levels", values["levels"][:3])):
        try:
            Prepared.restore(p, q, MorphParams(), {**values, name: bad})
        except ValueError:
            continue
        raise AssertionError(f"a made-up {name} was taken")


def test_large_pairs_are_not_stored(tmp_path, monkeypatch):
    from polymorph_cli import cache

    monkeypatch.setattr(cache, "PAIR_VECTORS_UP_TO", 1000)
    output = _pair_run(tmp_path, "a.json")
    assert "ring pairs: 0 hits, 0 misses, 1 not stored" in output
    (entry,) = (tmp_path / "cache").glob(f"*{cache.PAIR_SUFFIX}")  # stage 1's choice alone
    assert set(cache._members(entry.read_bytes())) == {"key", "features"}
    assert "rings: 2 hits" in _pair_run(tmp_path, "b.json")


@pytest.mark.parametrize("name", ["coast-to-2", "at-to-a"])
def test_a_large_pairs_rerun_takes_stage_ones_choice_from_its_entry(tmp_path, monkeypatch, name):
    # Features kept (coast-to-2) or dropped for folding more (at-to-a's @): the rerun does
    # not make the probe frames again to decide, and morphs the same bytes; a choice of the
    # wrong shape is reported and decided again.
    from polymorph_cli import cache
    from polymorph_cli.core import pipeline

    monkeypatch.setattr(cache, "PAIR_VECTORS_UP_TO", 0)
    folded = []
    original = pipeline._folded
    monkeypatch.setattr(pipeline, "_folded", lambda *args: folded.append(1) or original(*args))

    def run(out):
        res = CliRunner().invoke(main, ["morph", str(SAMPLES / f"{name}.json"), "-v", "--cache-dir",
                                        str(tmp_path / "cache"), "-o", str(tmp_path / out)])
        assert res.exit_code == 0, res.output
        return res.output

    run("first.json")
    assert folded
    folded.clear()
    run("again.json")
    assert not folded
    assert (tmp_path / "again.json").read_bytes() == (tmp_path / "first.json").read_bytes()
    entries = [e for e in (tmp_path / "cache").glob(f"*{cache.PAIR_SUFFIX}")
               if set(cache._members(e.read_bytes())) == {"key", "features"}]
    assert entries
    for entry in entries:
        written = io.BytesIO()
        arrays_file.write(written, {"key": cache._members(entry.read_bytes())["key"], "features": np.array([1, 0])})
        entry.write_bytes(written.getvalue())
    assert "a choice of the wrong shape" in run("third.json") and folded
    assert (tmp_path / "third.json").read_bytes() == (tmp_path / "first.json").read_bytes()


def test_a_rerun_from_the_pair_cache_imports_no_scipy(tmp_path):
    # scipy (LAPACK) is for evolution; the keys read its version from its version file.
    import subprocess
    import sys

    code = ("import sys, runpy; sys.argv = ['polymorph', 'morph', sys.argv[1], '-q', '--cache-dir', sys.argv[2],"
            " '-o', sys.argv[3]]\ntry:\n    runpy.run_module('polymorph_cli', run_name='__main__')\n"
            "except SystemExit as exc:\n    assert not exc.code\nprint('scipy' in sys.modules)")
    args = [sys.executable, "-c", code, CASE, str(tmp_path / "cache"), str(tmp_path / "o.json")]
    first = subprocess.run(args, capture_output=True, text=True, check=True)
    again = subprocess.run(args, capture_output=True, text=True, check=True)
    assert (first.stdout.strip(), again.stdout.strip()) == ("True", "False")


def test_pair_entries_are_shared_by_the_corrections_and_not_by_the_completion(tmp_path):
    from polymorph_cli.cache import PAIR_SUFFIX

    _pair_run(tmp_path, "a.json")
    output = _pair_run(tmp_path, "b.json", "--area", "free", "--no-untangle")
    assert "ring pairs: 1 hits" in output  # the corrections act on frames, not on the pair
    output = _pair_run(tmp_path, "c.json", "--completion", "closest")
    assert "ring pairs: 0 hits, 1 misses" in output
    assert len(list((tmp_path / "cache").glob(f"*{PAIR_SUFFIX}"))) == 2
    fresh = CliRunner().invoke(main, ["morph", CASE, "--no-cache", "--area", "free", "--no-untangle",
                                      "-o", str(tmp_path / "fresh.json")])
    assert fresh.exit_code == 0 and (tmp_path / "b.json").read_bytes() == (tmp_path / "fresh.json").read_bytes()


def test_trim_removes_the_least_recently_used_entries(tmp_path):
    import os

    from polymorph_cli.cache import PAIR_SUFFIX, REPAIR_SUFFIX, SUFFIX, _read_entry, trim

    names = [f"{k:032x}{suffix}" for k, suffix in enumerate([SUFFIX, PAIR_SUFFIX, REPAIR_SUFFIX, SUFFIX, SUFFIX])]
    for age, name in enumerate(names):  # the first written is the oldest
        (tmp_path / name).write_bytes(b"x" * 100)
        os.utime(tmp_path / name, ns=(10**18 + age * 10**9, 10**18 + age * 10**9))
    (tmp_path / "notes.txt").write_bytes(b"y" * 1000)  # not an entry: never counted or removed
    assert trim(tmp_path, 500) == 0  # 500 bytes: within the limit
    assert _read_entry(tmp_path / names[0], print) == b"x" * 100  # used now: the newest
    assert trim(tmp_path, 400, keep=tmp_path / names[1]) == 2  # down to 80%: 320 bytes
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([names[0], names[1], names[4], "notes.txt"])


def test_a_cache_over_its_limit_is_trimmed_as_entries_are_written(tmp_path, monkeypatch):
    from polymorph_cli.cache import info

    monkeypatch.setenv("POLYMORPH_CACHE_LIMIT_MB", "0.000001")
    _pair_run(tmp_path, "a.json")
    assert info(tmp_path / "cache")[0] == 1  # each write leaves only itself: the last one
    fresh = CliRunner().invoke(main, ["morph", CASE, "--no-cache", "-o", str(tmp_path / "fresh.json")])
    assert fresh.exit_code == 0 and (tmp_path / "a.json").read_bytes() == (tmp_path / "fresh.json").read_bytes()
    monkeypatch.setenv("POLYMORPH_CACHE_LIMIT_MB", "many")  # not a number: the default limit
    _pair_run(tmp_path, "b.json")
    assert info(tmp_path / "cache")[0] == 4


def test_a_bad_limit_is_said_once_and_the_default_kept(tmp_path, monkeypatch):
    from polymorph_cli.cache import limit_problem

    for value in ("many", "-1", "nan"):
        monkeypatch.setenv("POLYMORPH_CACHE_LIMIT_MB", value)
        output = _pair_run(tmp_path, "a.json")
        assert output.count("POLYMORPH_CACHE_LIMIT_MB") == 1 and repr(value) in output, output
        info = CliRunner().invoke(main, ["cache", "info", "--cache-dir", str(tmp_path / "cache")])
        assert info.exit_code == 0 and "warning: $POLYMORPH_CACHE_LIMIT_MB" in info.stderr
    for value in ("", "12.5"):
        monkeypatch.setenv("POLYMORPH_CACHE_LIMIT_MB", value)
        assert limit_problem() is None
        assert "POLYMORPH_CACHE_LIMIT_MB" not in _pair_run(tmp_path, "b.json")


def test_a_pair_entry_whose_values_do_not_match_its_digest_is_recomputed(tmp_path):
    import io

    from polymorph_cli.cache import PAIR_SUFFIX

    _pair_run(tmp_path, "first.json")
    (entry,) = (tmp_path / "cache").glob(f"*{PAIR_SUFFIX}")
    stored = cache._members(entry.read_bytes())
    for change in ("value", "member"):
        edited = dict(stored)
        if change == "value":  # a whole, readable file: only the digest can tell
            edited["A"] = edited["A"].copy()
            edited["A"][5, 2] *= 1.0 + 1e-12
        else:
            del edited["start"]
        buf = io.BytesIO()
        arrays_file.write(buf, edited)
        entry.write_bytes(buf.getvalue())
        output = _pair_run(tmp_path, "again.json")
        assert ("checksum mismatch" if change == "value" else "is corrupt (no start)") in output
        assert "ring pairs: 0 hits, 1 misses" in output and "internal error" not in output
        assert (tmp_path / "again.json").read_bytes() == (tmp_path / "first.json").read_bytes()


def test_every_key_covers_the_code(monkeypatch, rng):
    from polymorph_cli import cache

    p = star_polygon(rng, 400)
    keys = (entry_key(p, MorphParams()), cache.pair_key(p, p, None, MorphParams(), None))
    cache._code_digest.cache_clear()
    monkeypatch.setattr(cache, "_code_digest", lambda: "another version")
    assert entry_key(p, MorphParams()) != keys[0]
    assert cache.pair_key(p, p, None, MorphParams(), None) != keys[1]
    monkeypatch.setattr(cache, "_code_digest", lambda: None)  # no source: no pair entries
    assert cache.pair_key(p, p, None, MorphParams(), None) is None


def test_bad_limits_and_unremovable_files_never_fail_a_morph(tmp_path, monkeypatch):
    import os

    from polymorph_cli.cache import LIMIT_MB, SUFFIX, limit_bytes

    for value in ("inf", "nan", "1e400", "-1", "0", "many", ""):
        monkeypatch.setenv("POLYMORPH_CACHE_LIMIT_MB", value)
        assert limit_bytes() == LIMIT_MB * 10**6
    monkeypatch.setenv("POLYMORPH_CACHE_LIMIT_MB", "0.000001")
    (tmp_path / "cache").mkdir()
    (tmp_path / "cache" / f"{'0' * 32}{SUFFIX}").mkdir()  # a directory where an entry would be
    old = tmp_path / "cache" / f".{'1' * 32}{SUFFIX}.{'a' * 12}.tmp"
    old.write_bytes(b"z" * 10)
    os.utime(old, (1e9, 1e9))  # a killed run's, long ago
    fresh = tmp_path / "cache" / f".{'2' * 32}{SUFFIX}.{'b' * 12}.tmp"
    fresh.write_bytes(b"z" * 10)  # perhaps another run's, being written
    output = _pair_run(tmp_path, "a.json")
    assert "internal error" not in output
    assert not old.exists() and fresh.exists()
    assert info(tmp_path / "cache")[0] == 1  # the last entry written (a directory is no entry)


def test_entries_written_behind_are_complete_when_the_block_ends(tmp_path, rng, monkeypatch):
    import threading

    from polymorph_cli import cache
    from polymorph_cli.io import atomic

    writers = []
    real_write = atomic.write_with

    def recording(path, fill):
        writers.append(threading.current_thread() is threading.main_thread())
        real_write(path, fill)

    monkeypatch.setattr(atomic, "write_with", recording)
    p = star_polygon(rng, 400)
    with cache.writing_behind():
        first = RepresentationCache(tmp_path).represent(p, MorphParams())
    assert writers == [False]  # by the writer thread, and done when the block ended
    again = RepresentationCache(tmp_path)
    np.testing.assert_array_equal(again.represent(p, MorphParams()).vectors, first.vectors)
    assert again.hits == 1


def test_a_write_behind_that_fails_warns_and_the_block_still_ends(tmp_path, rng, monkeypatch):
    from polymorph_cli import cache
    from polymorph_cli.io import atomic

    def failing(path, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic, "write_with", failing)
    warnings = []
    with cache.writing_behind():
        RepresentationCache(tmp_path, warnings.append).represent(star_polygon(rng, 400), MorphParams())
    assert len(warnings) == 1 and "cannot write cache entry" in warnings[0]
    assert not list(tmp_path.glob(f"*{cache.SUFFIX}"))


def test_pairs_matched_by_features_and_by_arc_length_are_kept_apart(tmp_path):
    from polymorph_cli import cache

    p = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], dtype=float)
    keys = {align: cache.pair_key(p, p, None, MorphParams(align=align), None) for align in ("features", "arc")}
    assert keys["features"] != keys["arc"]
    # gg-plain always completes by arc length: its key does not depend on the setting
    assert (cache.pair_key(p, p, None, MorphParams(method="gg-plain", align="features"), None)
            == cache.pair_key(p, p, None, MorphParams(method="gg-plain", align="arc"), None))


def test_the_cache_counts_trims_and_clears_only_its_own_files(tmp_path, monkeypatch):
    import os

    from polymorph_cli.cache import SUFFIX, clear, trim

    _pair_run(tmp_path, "a.json")
    cache_dir = tmp_path / "cache"
    entries = info(cache_dir)[0]
    foreign = [".vimswap.tmp", "my-data.rep.npz", f"{'0' * 31}{SUFFIX}", "notes.txt", f".{'1' * 32}{SUFFIX}.tmp",
               f"{'2' * 32}.rep.zip"]
    for name in foreign:
        (cache_dir / name).write_bytes(b"mine" * 1000)
        os.utime(cache_dir / name, (1e9, 1e9))  # old, as a killed run's temporary file would be
    assert info(cache_dir)[0] == entries
    assert trim(cache_dir, 1) == entries  # every entry goes, and nothing else
    _pair_run(tmp_path, "b.json")
    result = CliRunner().invoke(main, ["cache", "clear", "--cache-dir", str(cache_dir)])
    assert result.exit_code == 0 and f"removed {entries} entries" in result.stdout
    assert clear(cache_dir) == 0
    assert sorted(p.name for p in cache_dir.iterdir()) == sorted(foreign)


def test_entries_of_earlier_versions_are_counted_trimmed_and_cleared_but_not_read(tmp_path):
    """.npz entries (before the arrays files): another name, so never read; the cache's own
    still, so `cache info` counts them and trimming and `cache clear` remove them."""
    import os

    from polymorph_cli.cache import LEGACY_SUFFIXES, TRIM_TO, clear, trim

    _pair_run(tmp_path, "a.json")
    cache_dir = tmp_path / "cache"
    entries, size, _ = info(cache_dir)
    for k, old in enumerate(LEGACY_SUFFIXES):
        (cache_dir / f"{k:032x}{old}").write_bytes(b"PK" + bytes(size))
        os.utime(cache_dir / f"{k:032x}{old}", (1e9, 1e9))
    assert info(cache_dir)[0] == entries + len(LEGACY_SUFFIXES)
    assert "ring pairs: 1 hits" in _pair_run(tmp_path, "b.json")
    # over the limit by the old entries alone: they go, being the least recently used
    assert trim(cache_dir, int(size / TRIM_TO) + 1) == len(LEGACY_SUFFIXES)
    assert info(cache_dir)[:2] == (entries, size)
    for k, old in enumerate(LEGACY_SUFFIXES):
        (cache_dir / f"{k:032x}{old}").write_bytes(b"PK")
    assert clear(cache_dir) == entries + len(LEGACY_SUFFIXES) and not list(cache_dir.iterdir())
