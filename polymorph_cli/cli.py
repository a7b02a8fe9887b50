"""The `polymorph` command: parses options, calls io and core, maps errors to exit codes."""

from __future__ import annotations

import os
import re
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import click
import numpy as np

from . import __version__
from .errors import PolymorphError
from .io import atomic, jsonio
from .types import ALIGNMENTS, AREAS, COMPLETIONS, MAX_FRAMES, METHODS, PARTS, SCHEMES, MorphParams

if TYPE_CHECKING:  # the core, the cache and the renderers are imported by the commands using them
    from .core.pipeline import Prepared
    from .core.shape_pipeline import PreparedShape
    from .io import render

FORMATS = ("json", "svg", "smil", "gif", "apng", "webp", "sheet")
VECTOR = ("json", "svg", "smil")  # every frame written with --precision decimals
#: The names of SVG frames ("frame-007.svg", at least three digits).
FRAME_NAME = re.compile(r"frame-[0-9]{3,}\.svg")
ANIMATED = ("smil", "gif", "apng", "webp")
EASES = ("linear", "in-out")
DEFAULTS = MorphParams()
MAX_SIDE = 8192  # raster width or height in pixels (supersampled 4x while drawing)
SVG_HELD_POINTS = 2_000_000  # SVG frames of more points than this are made twice, not held


def parse_pairs(text: str | None, hint: str = "--pairs") -> list[list[int]] | None:
    """"0:0,12:40" -> [[0, 0], [12, 40]]."""
    if text is None or not text.strip():
        return None
    pairs = []
    for item in text.split(","):
        left, sep, right = (side.strip() for side in item.strip().partition(":"))
        try:
            # ASCII digits only: int() also takes "1_0" and other scripts' digits
            if not (sep and _index_text(left) and _index_text(right)):
                raise ValueError
            pairs.append([int(left), int(right)])
        except ValueError:
            raise click.BadParameter(
                f"{item.strip()!r} is not SOURCE:TARGET (e.g. \"0:0,12:40\")", param_hint=hint
            ) from None
    return pairs


def _output_path(ctx: click.Context, param: click.Parameter, value: str | None) -> Path | None:
    """-o as a Path, remembering whether it ended in a separator (a Path drops it): a
    name written as a directory is refused where a file is written."""
    if value is None:
        return None
    if not value:  # (a Path of "" is the current directory)
        raise click.BadParameter("is empty; name a file or directory", param_hint="-o/--output")
    ctx.meta["output as directory"] = value.endswith(("/", os.sep))
    return Path(value)


def _refuse_directory_name(output: Path | None, writes: str) -> None:
    if output is not None and click.get_current_context().meta.get("output as directory"):
        raise click.BadParameter(f"{output}{os.sep} names a directory; {writes} writes a file",
                                 param_hint="-o/--output")


def _an_id(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    if value is not None and not value.strip():  # (it picked an element whose id is empty)
        raise click.BadParameter("is empty; name an element or feature")
    return value


def _colour(value: str, option: str, fmt: str) -> str:
    from .io.render import colour_problem

    problem = colour_problem(value, none_allowed=fmt in ("svg", "smil"))
    if problem is not None:
        raise click.BadParameter(f"{value!r}: {problem}", param_hint=option)
    return value.strip()


def _index_text(text: str) -> bool:
    return text.isascii() and text.lstrip("-").isdigit()


def _say(quiet: bool, message: str) -> None:
    if not quiet:
        click.echo(message, err=True)


class _Guarded(click.Group):
    """Last resort: an exception no command anticipated becomes one line and exit 1
    (POLYMORPH_DEBUG=1 lets it through with its traceback)."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        ctx.meta["polymorph.argv"] = list(args)  # to name the files in an internal error
        return super().parse_args(ctx, args)

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except click.ClickException as exc:
            if not isinstance(exc, _HELP_AS_ERROR):  # (a group run bare: its help, lines and all)
                exc.message = one_line(exc.message)
            raise
        except (click.exceptions.Exit, click.Abort):
            raise
        except PolymorphError as exc:
            raise click.ClickException(one_line(str(exc))) from None
        except MemoryError:
            raise click.ClickException(one_line(
                f"{_named_files(ctx)}: out of memory; ask for fewer --frames or a smaller --size"
            )) from None
        except BrokenPipeError:
            # The reader went away (e.g. `| head`); nothing more can be written there.
            # Point stdout at /dev/null so the interpreter's final flush does not fail too.
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, sys.stdout.fileno())
                os.close(devnull)
            except (OSError, ValueError, AttributeError):  # not a real file (tests)
                pass
            raise click.exceptions.Exit(1) from None
        except Exception as exc:
            if os.environ.get("POLYMORPH_DEBUG"):
                raise
            detail = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
            raise click.ClickException(one_line(
                f"{_named_files(ctx)}: internal error ({detail}); please report it "
                "(POLYMORPH_DEBUG=1 shows the traceback)"
            )) from None


#: Line breaks and other control characters, as escapes: a file name may hold them, and a
#: message stays one line.
_ESCAPED = {c: repr(chr(c))[1:-1] for c in (*range(32), 0x7F, 0x85, 0x2028, 0x2029) if c != 9}


#: click 8.2 and later raise this (a UsageError) for a group run without a command: its
#: message is the help.
_HELP_AS_ERROR = getattr(click.exceptions, "NoArgsIsHelpError", ())


def one_line(message: str) -> str:
    return message.translate(_ESCAPED)


#: Options whose value is a path but not an input file (an error names the inputs).
_NOT_INPUTS = ("-o", "--output", "--cache-dir")


def _named_files(ctx: click.Context) -> str:
    argv = ctx.meta.get("polymorph.argv", [])
    files = [a for before, a in zip(argv, argv[1:], strict=False) if before not in _NOT_INPUTS
             and not a.startswith("-") and os.path.exists(a)]
    return ", ".join(files) or "polymorph"


@click.group(cls=_Guarded, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="polymorph")
def main() -> None:
    """Morph one simple polygon into another (Goldstein & Gotsman, multiresolution
    representation by polygon evolution)."""
    _exit_cleanly_on_termination()


def _exit_cleanly_on_termination() -> None:
    """SIGTERM (a CI job's timeout, `kill`) and SIGHUP end the command as Ctrl-C does:
    by an exception, so temporary files are removed on the way out (their default action
    would leave them beside the outputs). The exit status is the usual 128 + signal."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return  # (only the main thread may set handlers; a library caller keeps its own)

    def leave(signum: int, _frame: object) -> None:
        raise SystemExit(128 + signum)

    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name) and signal.getsignal(getattr(signal, name)) == signal.SIG_DFL:
            signal.signal(getattr(signal, name), leave)


def _size(text: str) -> tuple[int, int | None]:
    try:
        if "x" in text:
            w, h = text.lower().split("x", 1)
            size = (int(w), int(h))
        else:
            size = (int(text), None)
    except ValueError:
        raise click.BadParameter(f"{text!r} is not WIDTH or WIDTHxHEIGHT", param_hint="--size") from None
    if size[0] < 1 or (size[1] is not None and size[1] < 1):
        raise click.BadParameter("must be positive", param_hint="--size")
    if max(size[0], size[1] or 0) > MAX_SIDE:
        raise click.BadParameter(f"at most {MAX_SIDE} pixels a side, got {text}", param_hint="--size")
    return size


class _Precision(click.ParamType):
    """0..15 decimals, or 'exact' (JSON only)."""

    name = "0..15|exact"

    def convert(self, value: object, param: click.Parameter | None, ctx: click.Context | None) -> int | str:
        if value == jsonio.EXACT or isinstance(value, int):
            decimals = value
        else:
            try:
                decimals = int(str(value))
            except ValueError:
                self.fail(f"{value!r} is neither a number of decimals nor 'exact'", param, ctx)
        if decimals != jsonio.EXACT and not 0 <= int(decimals) <= 15:
            self.fail(f"{value} is not in the range 0..15 (or 'exact')", param, ctx)
        return decimals


def _finite(ctx: click.Context, param: click.Parameter, value: float) -> float:
    # click's FloatRange lets nan and inf through (every comparison with nan is false).
    if value is not None and not np.isfinite(value):
        raise click.BadParameter(f"must be a finite number, got {value}")
    return value


def available_memory() -> int | None:
    """Bytes the system can give this process now, if the platform says."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _check_memory(frame_count: int, vertices: int, fmt: str, pixels: tuple[int, int | None],
                  names: str) -> None:
    """Refuse up front a job whose frames cannot fit: `vertices` is a lower bound of the
    morph's vertex count (the larger polygon), so a refused job would surely not fit."""
    need = frame_count * vertices * 16 * 2  # the frames and one working copy (rounding, easing)
    if fmt == "json":
        need += frame_count * vertices * 2 * 24  # the text and its UTF-8 copy, ~12 bytes a coordinate each
    elif fmt in ANIMATED and fmt != "smil":
        from .io.render import SUPERSAMPLE

        width, height = pixels
        area = width * (height or width)
        need += frame_count * area * 3  # every image is kept until encoded
        need += SUPERSAMPLE**2 * area * 5  # the one being drawn: RGB, 4x supersampled, and a mask
    have = available_memory()
    if have is not None and need > have:
        raster = fmt in ANIMATED and fmt != "smil"
        raise click.ClickException(
            f"{names}: {frame_count} frames of at least {vertices} vertices"
            f"{f' at {pixels[0]}x{pixels[1] or pixels[0]} pixels' if raster else ''} need about "
            f"{need / 2**30:.2f} GiB, more than the {have / 2**30:.2f} GiB available; ask for fewer --frames"
            f"{' or a smaller --size' if raster else ''}"
        )


#: Jobs with polygons of this many vertices or more keep the memory they free (see
#: `_reuse_freed_memory`).
REUSE_MEMORY_FROM = 5_000


def _reuse_freed_memory() -> None:
    """Have glibc's allocator keep freed memory for reuse, in one arena: a big job makes
    arrays of megabytes again and again, and each fresh one costs page faults. A 200k-vertex
    pair: 464k faults -> 255k, 15.7 -> 14.0 s, the same peak memory; 20k: 2.05 -> 1.85 s,
    peak 314 -> 236 MB; 5k: 5% faster; 1k: no change. Elsewhere, or if the call fails,
    nothing changes."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return
    for option, value in ((-8, 1), (-4, 0), (-1, 2**31 - 1)):  # M_ARENA_MAX, M_MMAP_MAX, M_TRIM_THRESHOLD
        mallopt(option, value)


def _ease(times: np.ndarray, ease: str) -> np.ndarray:
    return times * times * (3.0 - 2.0 * times) if ease == "in-out" else times


@main.command()
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--pairs", help='Correspondence as SOURCE:TARGET vertex indices, e.g. "0:0,12:40", '
              "numbered through all rings of a shape (-v lists them). Overrides the case file's and the "
              "SVG labels; a pair also matches the rings it touches. Default: automatic.")
@click.option("--match", "ring_match", help='Ring matching by hand as SOURCE:TARGET ring numbers (as -v '
              'lists them), e.g. "0:0,2:1"; the other rings are matched automatically.')
@click.option("--frames", "frame_count", type=int, default=21, show_default=True,
              help="Number of frames, t evenly spaced from 0 to 1 inclusive (>= 2).")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="json", show_default=True,
              help="json: frames file; svg: one file per frame; smil: one animated SVG; "
                   "gif/apng/webp: raster animation; sheet: contact sheet (SVG and PNG).")
@click.option("-o", "--output", type=click.Path(), default=None, callback=_output_path,
              help="json: a file or - for stdout [default: -]; svg: a directory "
                   "[default: <first input>-frames]; smil: [default: <first input>-morph.svg]; others: a "
                   "file [default: <first input>.<ext>, sheet: -sheet.svg and .png].")
@click.option("--precision", type=_Precision(), default=6, show_default=True,
              help="Decimals written for coordinates; json: 'exact' writes the shortest decimal "
                   "that reads back to the same double.")
@click.option("--ease", type=click.Choice(EASES), default="linear", show_default=True,
              help="Easing of t over the frames.")
@click.option("--duration", type=click.FloatRange(0.01, 1e6), default=2.0, show_default=True, callback=_finite,
              help="smil: seconds for one pass.")
@click.option("--fps", type=click.FloatRange(min=0.1, max=100), default=20.0, show_default=True, callback=_finite,
              help="gif/apng/webp: frames per second.")
@click.option("--loop/--no-loop", default=True, show_default=True, help="Animations repeat forever.")
@click.option("--pingpong", is_flag=True, help="Animations run forward then back.")
@click.option("--size", default="400", show_default=True, help="Raster size: WIDTH or WIDTHxHEIGHT pixels.")
@click.option("--fill", default="#4a7bd0", show_default=True,
              help="Fill colour: a CSS name, #rgb, #rrggbb (with alpha: #rgba, #rrggbbaa), rgb() or hsl(); "
                   "svg and smil also take none (for --stroke too).")
@click.option("--stroke", default="#1b2f59", show_default=True, help="Outline colour.")
@click.option("--background", default="white", show_default=True, help="Background colour.")
@click.option("--method", type=click.Choice(METHODS), default=DEFAULTS.method, show_default=True,
              help="gg: the multiresolution morph; linear: vertex interpolation; intrinsic: "
                   "Sederberg et al. 1993 (both baselines on the same correspondence).")
@click.option("--area", "area", type=click.Choice(AREAS), default=DEFAULTS.area, show_default=True,
              help="linear: scale each frame so its area interpolates the end areas linearly.")
@click.option("--untangle/--no-untangle", default=DEFAULTS.untangle, show_default=True,
              help="Repair folds where they are, by a local smoothing that varies smoothly with t.")
@click.option("--completion", type=click.Choice(COMPLETIONS), default=DEFAULTS.completion, show_default=True,
              help="insert: no duplicated vertices (points inserted on the other polygon's edges); "
                   "closest: the paper's closest-vertex rule, duplicating vertices (gg-plain always).")
@click.option("--align", type=click.Choice(ALIGNMENTS), default=DEFAULTS.align, show_default=True,
              help="features: match the corners of both outlines (between any given pairs), the "
                   "rest by arc length; arc: by arc length alone, as the paper (gg-plain always).")
@click.option("--parts", type=click.Choice(PARTS), default=DEFAULTS.parts, show_default=True,
              help="Shapes of several parts: apart keeps every frame a valid MultiPolygon (parts moving "
                   "across each other are repaired apart, and can shrink to blobs); overlap lets parts "
                   "overlap on their way, each valid with its holes, drawn as their union.")
@click.option("--scheme", type=click.Choice(SCHEMES), default=DEFAULTS.scheme, show_default=True,
              help="Evolution scheme: implicit (log-time semi-implicit) or explicit (the paper's).")
@click.option("--max-levels", type=click.IntRange(1, 100000), default=DEFAULTS.max_levels,
              show_default=True, help="Most stored levels per representation.")
@click.option("--in-out/--no-in-out", default=DEFAULTS.use_in_out, show_default=True,
              help="The paper's in/out heuristic for vector pairs.")
@click.option("--source-id", callback=_an_id, help="SVG source: id of the element or group to morph (default: every "
              "filled element); GeoJSON: a feature's id or name (default: every feature).")
@click.option("--target-id", callback=_an_id, help="As --source-id, for the target.")
@click.option("--tolerance", type=float, default=0.1, show_default=True, callback=_finite,
              help="SVG curves: largest distance (user units) between a curve and its polygon.")
@click.option("--cache-dir", type=click.Path(path_type=Path), default=None,
              help="Representation cache [default: $POLYMORPH_CACHE_DIR or the platform cache dir].")
@click.option("--no-cache", is_flag=True, help="Neither read nor write the representation cache.")
@click.option("-v", "--verbose", is_flag=True, help="Report the correspondence, depths and timings on stderr.")
@click.option("-q", "--quiet", is_flag=True, help="No progress or messages on stderr.")
def morph(inputs: tuple[Path, ...], pairs: str | None, ring_match: str | None, frame_count: int, fmt: str,
          output: Path | None, precision: int | str, ease: str, duration: float, fps: float,
          loop: bool, pingpong: bool, size: str, fill: str, stroke: str, background: str,
          method: str, area: str, untangle: bool, completion: str, align: str, parts: str,
          scheme: str, max_levels: int, in_out: bool, source_id: str | None,
          target_id: str | None, tolerance: float, cache_dir: Path | None, no_cache: bool,
          verbose: bool, quiet: bool) -> None:
    """Morph a source shape into a target shape.

    INPUTS is a JSON case file (source, target, optional correspondence), or a source
    and a target shape file: JSON polygon or shape, SVG or GeoJSON, mixed freely. A shape
    may have several parts and holes: each ring is matched to a ring of the other shape
    (or grows from or shrinks to a point) and morphed with it. In SVG, the filled area of
    all filled elements is the shape (or of the element or group --source-id/--target-id
    names); elements with a data-polymorph-label="NAME" attribute mark the nearest vertex,
    and labels present in both files become correspondence pairs.
    """
    if frame_count < 2:
        raise click.BadParameter(f"must be at least 2, got {frame_count}", param_hint="--frames")
    if frame_count > MAX_FRAMES:
        raise click.BadParameter(f"at most {MAX_FRAMES}, got {frame_count}", param_hint="--frames")
    if precision == jsonio.EXACT and fmt != "json":
        raise click.BadParameter("'exact' is for --format json; give a number of decimals",
                                 param_hint="--precision")
    if output is not None and str(output) == "-" and fmt != "json":
        raise click.BadParameter(f"- (standard output) is for --format json; name a {'directory' if fmt == 'svg' else 'file'}",
                                 param_hint="-o/--output")
    if fmt != "svg":
        _refuse_directory_name(output, f"--format {fmt}")
    if fmt != "json":  # before the morph: the colours go into the files as given
        fill, stroke, background = (_colour(value, option, fmt) for value, option in
                                    ((fill, "--fill"), (stroke, "--stroke"), (background, "--background")))
    user_pairs = parse_pairs(pairs)
    ring_pairs = [(a, b) for a, b in parse_pairs(ring_match, "--match") or []]
    pixels = _size(size)
    if len(inputs) not in (1, 2):
        raise click.UsageError("give one case file or a source and a target shape file")
    params = MorphParams(method=method, area=area, untangle=untangle, completion=completion, align=align,  # type: ignore[arg-type]
                         parts=parts, scheme=scheme,  # type: ignore[arg-type]
                         max_levels=max_levels, use_in_out=in_out)
    warn = (lambda m: None) if quiet else (lambda m: click.echo(f"warning: {one_line(m)}", err=True))
    from . import cache
    from .core.pipeline import prepare
    from .core.shape_pipeline import prepare_shape
    from .io import inputs as inputs_io

    # Cache entries are written by a second thread while the frames are made; the command
    # ends when they are written.
    click.get_current_context().with_resource(cache.writing_behind())
    try:
        loaded = inputs_io.load(inputs, source_id, target_id, tolerance)
        for warning in loaded.warnings:
            warn(warning)
        if verbose:
            for note in loaded.notes:
                click.echo(note, err=True)
        to_file = fmt == "json" and output is not None and str(output) != "-"
        # A JSON file is written a frame at a time, as the frames are made (memory does not
        # grow with --frames); standard output and devices get the whole text at the end,
        # so a failure on the way leaves nothing half-written there either.
        streaming = to_file and not atomic.writes_through(output)  # type: ignore[arg-type]
        # SVG frames share the union's viewBox: a big job makes its frames twice (the box,
        # then the files) rather than holding them all.
        vertices = max(loaded.source.vertex_count, loaded.target.vertex_count)
        two_passes = fmt == "svg" and frame_count * vertices > SVG_HELD_POINTS
        held = 1 if streaming or two_passes else frame_count * (2 if pingpong and fmt in ANIMATED else 1)
        _check_memory(held, vertices, fmt, pixels, ", ".join(map(str, inputs)))
        if vertices >= REUSE_MEMORY_FROM:
            _reuse_freed_memory()
        if user_pairs is not None:
            jsonio.check_index_size(user_pairs, "--pairs")
        use_pairs = user_pairs if user_pairs is not None else loaded.pairs
        home = None if no_cache else cache_dir or cache.default_dir()
        if home is not None and (problem := cache.directory_problem(home)):
            warn(f"cache directory {home}: {problem}; running without the cache")
            home = None
        if home is not None and (problem := cache.limit_problem()):
            warn(problem)
        store = cache.RepresentationCache(home, warn)
        for rep, points, key in loaded.representations:
            store.preload(rep, points, key)
        represent_fn = store.represent
        started = time.perf_counter()
        repairs = None if home is None else cache.RepairCache(home, warn)
        # Not with representations from .rep files: a pair entry is keyed by the vertices.
        pair_store = None if home is None or store.preloaded else cache.PairCache(home, warn)
        prepared = prepare_shape(loaded.source, loaded.target, use_pairs, params, ring_pairs=ring_pairs,
                                 names=loaded.names, represent_fn=represent_fn, repairs=repairs,
                                 prepare_fn=pair_store.prepare if pair_store is not None else prepare)
        one_ring = len(loaded.source.rings) == 1 and len(loaded.target.rings) == 1
        sizes = None if one_ring else prepared.layout.sizes
        # drawn a path (or mask) per part where parts may overlap: their union shows
        parts_drawn = tuple(prepared.layout.part_of.tolist()) if sizes is not None and prepared.layout.overlap else None
        prepared_at = time.perf_counter()
        times = _ease(np.linspace(0.0, 1.0, frame_count), ease)
        # what vector output is rounded to: repaired frames are also checked as written
        decimals = precision if isinstance(precision, int) and fmt in VECTOR else None
        _warn_coarse_precision(prepared, decimals, warn, fmt == "json")
        if to_file:
            _not_an_input(output, inputs)  # type: ignore[arg-type]
        meta = None
        if fmt == "json":
            meta = _metadata(prepared.pairs[0], use_pairs) if one_ring else _shape_metadata(prepared, use_pairs)
        frames: np.ndarray | None = None
        if streaming:
            made = _iter_with_progress(prepared, times, quiet, decimals, streamed=True)
            chunks = jsonio.frames_chunks(times, made, precision, meta, sizes)
            atomic.write_stream(output, (c.encode("utf-8") for c in chunks))  # type: ignore[arg-type]
        elif not two_passes:
            frames = _frames_with_progress(prepared, times, quiet, decimals)
        done = time.perf_counter()
        if verbose:
            for k, ring in enumerate(prepared.pairs):
                if not one_ring:
                    click.echo(f"ring pair {k}:", err=True)
                _report(ring, prepared_at - started, done - prepared_at, prepared if k == 0 else None)
            where = store.directory or "memory (--no-cache)"
            small = f", {store.small} small rings computed (not stored)" if store.small else ""
            pairs = ""
            if pair_store is not None:
                kept = pair_store.outcomes
                pairs = f"; ring pairs: {kept.count('hit')} hits, {kept.count('miss')} misses"
                pairs += f", {kept.count('not stored')} not stored" if "not stored" in kept else ""
            click.echo(f"cache: rings: {store.hits} hits, {store.misses} misses{small}{pairs}; in {where}", err=True)
            if repairs is not None and params.corrections[1]:
                fix = prepared.repair
                kept = ("from the cache" if fix.restored else "probed, and kept in the cache" if fix.kept
                        else "probed; nothing kept (a small pair that does not fold)")
                click.echo(f"fold repair: {kept}", err=True)
        if verbose and not one_ring:
            _report_matching(prepared)
        if fmt not in ("json", "svg"):  # the renderers only where they are used
            from .io import render

            style = render.Style(fill=fill, stroke=stroke, background=background, y_down=loaded.y_down)
        stem = inputs[0].stem
        if frames is not None and fmt in ANIMATED and pingpong:
            frames = np.concatenate([frames, frames[-2:0:-1]])
        if streaming:
            pass  # written already, frame by frame
        elif fmt == "json":
            assert frames is not None and meta is not None
            text = jsonio.frames_document(times, frames, precision, meta, sizes)
            if not to_file:
                _warn_left_crossing(prepared, frame_count, warn, decimals)
                _to_stdout(text)
                return
            atomic.write_text(output, text)  # type: ignore[arg-type]
        elif fmt == "svg":
            from .io.svgframes import frame_svgs  # svgwrite only when it is needed

            output = output or Path(f"{stem}-frames")
            digits = max(3, len(str(frame_count - 1)))
            names = [f"frame-{k:0{digits}d}.svg" for k in range(frame_count)]
            for name in names:
                _not_an_input(output / name, inputs)
            box = None
            if frames is None:  # two passes: the union's box, then each frame as it is made
                from .io.render import frame_box

                box = frame_box(prepared.iter_frames(times))
            svgs = frame_svgs(frames if frames is not None else _iter_with_progress(prepared, times, quiet, decimals),
                              precision=precision, fill=fill, stroke=stroke, y_down=loaded.y_down,
                              sizes=sizes, box=box, parts=parts_drawn)
            # an earlier run's frames past this one's go (never an input)
            atomic.write_files(output, zip(names, svgs, strict=True),
                               lambda name: FRAME_NAME.fullmatch(name) is not None and not _is_input(output / name, inputs),
                               warn)
        elif fmt == "smil":
            output = output or Path(f"{stem}-morph.svg")
            _not_an_input(output, inputs)
            atomic.write_text(output, render.smil_svg(frames, duration, loop, precision, style, sizes, parts_drawn))
        elif fmt == "sheet":
            output = output or Path(f"{stem}-sheet.svg")
            png_path = output.with_suffix(".png")
            if output.suffix.lower() == ".png":  # the PNG's name given: the SVG goes beside it
                png_path, output = output, output.with_suffix(".svg")
            _not_an_input(output, inputs)
            _not_an_input(png_path, inputs)
            src, tgt = prepared.ends
            picks = frames[np.linspace(1, len(frames) - 2, min(5, len(frames) - 2)).round().astype(int)] \
                if len(frames) > 2 else frames
            png = render.sheet_png(src, tgt, picks, style, sizes=sizes, parts=parts_drawn)
            svg_text = render.sheet_svg(src, tgt, picks, precision, style, sizes, parts_drawn)
            atomic.write_all([(png_path, png), (output, svg_text.encode("utf-8"))])
        else:
            output = output or Path(f"{stem}.{'png' if fmt == 'apng' else fmt}")
            _not_an_input(output, inputs)
            images = _raster_with_progress(frames, pixels, style, quiet, sizes, parts_drawn)
            atomic.write_bytes(output, render.encode_animation(images, fmt, fps, loop))
        _warn_left_crossing(prepared, frame_count, warn, decimals, fmt == "json")
        _say(quiet, f"wrote {output}")
    except PolymorphError as exc:
        raise click.ClickException(_naming(str(exc), inputs, output)) from None


#: Digits across the smaller shape below which the written decimals are said to be too few.
FEWEST_DIGITS = 2


def _warn_coarse_precision(prepared: PreparedShape, decimals: int | None, warn: Callable[[str], None],
                           exact_allowed: bool) -> None:
    """Say so if `decimals` keep fewer than FEWEST_DIGITS digits across the smaller shape
    (a shape 1e-7 across, at 6 decimals, is written as one point)."""
    if decimals is None:
        return
    from .core import geometry

    size = min(geometry.diameter_bound(end) for end in prepared.ends)
    if 10.0 ** -decimals > size * 10.0 ** -FEWEST_DIGITS:
        more = "more --precision decimals, or exact," if exact_allowed else "more --precision decimals"
        warn(f"the shapes are {size:.3g} across: at {decimals} decimals their frames are written with fewer"
             f" than {FEWEST_DIGITS} digits across ({more} keep them)")


def _warn_left_crossing(prepared: PreparedShape, frame_count: int, warn: Callable[[str], None],
                        decimals: int | None, exact_allowed: bool = True) -> None:
    """Say so if some frames were written crossing: the repair could not untangle them, or a
    repaired frame crosses once rounded to `decimals`."""
    if not prepared.params.corrections[1]:
        return
    repair = prepared.repair
    if repair.left_crossing:
        warn(f"{len(repair.left_crossing)} of {frame_count} frames still self-intersect or run inside "
             "out: the fold repair could not untangle them (the correspondence winds; other --pairs may help)")
    if repair.left_rounded - repair.left_crossing:
        higher = "a higher --precision, or exact," if exact_allowed else "a higher --precision"
        warn(f"{len(repair.left_rounded - repair.left_crossing)} of {frame_count} frames cross once rounded to "
             f"{decimals} decimals: the fold repair left detail finer than that ({higher} keeps them simple)")


def _naming(message: str, inputs: tuple[Path, ...], output: Path | None) -> str:
    """`message`, prefixed with the inputs unless it names a file already (pair and
    convergence errors come from the core, which knows no file names)."""
    if any(str(p) in message for p in (*inputs, *([output] if output else []))):
        return message
    return f"{', '.join(map(str, inputs))}: {message}"


def _not_an_input(output: Path, inputs: tuple[Path, ...]) -> None:
    if _is_input(output, inputs):
        raise click.UsageError(f"output {output} is an input file; choose another -o")


def _is_input(path: Path, inputs: tuple[Path, ...]) -> bool:
    for given in inputs:
        try:
            if os.path.samefile(path, given):
                return True
        except OSError:  # either does not exist (or cannot be examined: the write will say)
            pass
    return False


def _to_stdout(text: str) -> None:
    """`text` on standard output, all of it or a one-line error: a file's buffered writer
    returns a short count at a size limit or a full disk instead of raising."""
    if sys.stdout is None:  # closed by the shell (>&-)
        raise PolymorphError("standard output: cannot write: it is closed")
    try:
        stream = getattr(sys.stdout, "buffer", None)
        if stream is not None:
            sys.stdout.flush()
            rest = memoryview(text.encode("utf-8"))
            while rest:
                written = stream.write(rest)
                if not written:  # (nothing taken and no error: say what a write would)
                    raise OSError(28, "No space left on device")
                rest = rest[written:]
            stream.flush()
        else:
            sys.stdout.write(text)
            sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:  # e.g. stdout redirected to a full disk
        raise PolymorphError(f"standard output: cannot write: {exc.strerror or exc}") from None


def _print(line: str) -> None:
    """One line of a command's report on standard output (see `_to_stdout`)."""
    _to_stdout(line + "\n")


def _raster_with_progress(frames: np.ndarray, pixels: tuple[int, int | None],
                          style: render.Style, quiet: bool, sizes: tuple[int, ...] | None,
                          parts: tuple[int, ...] | None = None) -> list:
    from .io import render

    if quiet or not sys.stderr.isatty():
        return render.raster_frames(frames, pixels, style, sizes=sizes, parts=parts)
    with click.progressbar(length=len(frames), label="drawing", file=sys.stderr) as bar:
        return render.raster_frames(frames, pixels, style, progress=lambda: bar.update(1), sizes=sizes,
                                    parts=parts)


@main.command("prepare")
@click.argument("shape", type=click.Path(path_type=Path))
@click.option("-o", "--output", type=click.Path(), default=None, callback=_output_path,
              help="The .rep file [default: SHAPE with suffix .rep].")
@click.option("--id", "element_id", callback=_an_id, help="SVG: id of the element or group; GeoJSON: feature id or name.")
@click.option("--tolerance", type=float, default=0.1, show_default=True, callback=_finite, help="SVG curve flattening tolerance.")
@click.option("--scheme", type=click.Choice(SCHEMES), default=DEFAULTS.scheme, show_default=True,
              help="Evolution scheme.")
@click.option("--max-levels", type=click.IntRange(1, 100000), default=DEFAULTS.max_levels,
              show_default=True, help="Most stored levels.")
@click.option("-q", "--quiet", is_flag=True, help="No messages on stderr.")
def prepare_command(shape: Path, output: Path | None, element_id: str | None, tolerance: float,
                    scheme: str, max_levels: int, quiet: bool) -> None:
    """Compute a shape's representation once, for `morph` to take in place of the shape
    (a Makefile step: SHAPE.rep depends on SHAPE). Morphs with other evolution
    parameters recompute it."""
    from . import cache

    params = MorphParams(scheme=scheme, max_levels=max_levels)  # type: ignore[arg-type]
    _refuse_directory_name(output, "prepare")
    output = output or shape.with_suffix(".rep")
    if str(output) == "-":
        raise click.BadParameter("- (standard output) cannot take a .rep file; name a file", param_hint="-o/--output")
    _not_an_input(output, (shape,))
    from .io.inputs import load_shape

    try:
        found = load_shape(shape, element_id, tolerance).shape
        if len(found.rings) != 1:
            raise PolymorphError(
                f"{shape}: a .rep file holds one ring, and this shape has {len(found.rings)}; morph the "
                "file itself (the cache keeps every ring's representation)")
        rep = cache.write_rep(output, found.rings[0], params, name=str(shape))
    except PolymorphError as exc:
        raise click.ClickException(str(exc)) from None
    _say(quiet, f"wrote {output} (depth {rep.depth}, {rep.steps} steps)")


@main.group("cache")
def cache_group() -> None:
    """Inspect or empty the cache (representations, prepared ring pairs, fold findings)."""


@cache_group.command("info")
@click.option("--cache-dir", type=click.Path(path_type=Path), default=None, help="Cache directory.")
def cache_info(cache_dir: Path | None) -> None:
    """Where the cache is, and how many entries and bytes it holds."""
    from . import cache

    directory = _cache_directory(cache_dir)
    count, size, kinds = cache.info(directory)
    if problem := cache.limit_problem():
        click.echo(f"warning: {problem}", err=True)
    each = ", ".join(f"{n} {kind}" for kind, n in kinds.items())
    _print(f"{directory}: {count} entries ({each}), {size} bytes ({size / 1e6:.1f} MB;"
           f" limit {cache.limit_bytes() / 1e6:g} MB, $POLYMORPH_CACHE_LIMIT_MB)")


@cache_group.command("clear")
@click.option("--cache-dir", type=click.Path(path_type=Path), default=None, help="Cache directory.")
def cache_clear(cache_dir: Path | None) -> None:
    """Remove every cache entry."""
    from . import cache

    directory = _cache_directory(cache_dir)
    _print(f"removed {cache.clear(directory)} entries from {directory}")


def _cache_directory(given: Path | None) -> Path:
    from . import cache

    directory = given or cache.default_dir()
    if problem := cache.directory_problem(directory):
        raise click.ClickException(f"cache directory {directory}: {problem}")
    return directory


@main.command()
@click.argument("frames_file", type=click.Path(path_type=Path))
@click.option("--case", "case_file", type=click.Path(path_type=Path), default=None,
              help="The case file the frames came from: adds endpoint, pair and similarity figures.")
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
def score(frames_file: Path, case_file: Path | None, as_json: bool) -> None:
    """Quality figures of a frames JSON file (see the README for their definitions)."""
    import json

    from .core.metrics import score as score_frames

    try:
        times, frames, doc = jsonio.read_frames(frames_file)
        kwargs: dict = {}
        if "ring_sizes" in doc:
            kwargs["layout"] = _frames_layout(doc, frames_file)
            if case_file is not None:
                raise PolymorphError(f"{frames_file}: --case figures (ends, pairs, similarity) are for "
                                     "one-ring frames files")
        if case_file is not None:
            kwargs = _case_figures(doc, frames.shape[1], frames_file, case_file)
        result = score_frames(times, frames, **kwargs).as_dict()
    except (PolymorphError, IndexError) as exc:
        raise click.ClickException(str(exc)) from None
    if as_json:
        _print(json.dumps(result, indent=1))
        return
    lines = []
    for key, value in result.items():
        if key == "crossings":
            shown = ", ".join(f"frame {c['frame']} edges {c['edges'][0]}/{c['edges'][1]}" for c in value[:5])
            lines.append(f"{'crossings':28s} {shown or '-'}")
        else:
            text = "-" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
            lines.append(f"{key.replace('_', ' '):28s} {text}")
    _print("\n".join(lines))


def _case_figures(doc: dict, vertices: int, frames_file: Path, case_file: Path) -> dict:
    """`score`'s arguments for a one-ring frames file of `vertices` per frame and the case
    it was made from: the case's rings, and the frames file's correspondence and pairs,
    each checked (PolymorphError naming the file)."""
    from .core.ring import make_ring

    source, target, _ = jsonio.read_case(case_file)
    if not (jsonio.is_ring(source) and jsonio.is_ring(target)):
        raise PolymorphError(f"{case_file}: --case figures are for one-ring morphs")
    rings = [np.asarray(r, dtype=np.float64) for r in (source, target)]
    for ring, name in zip(rings, ("source", "target"), strict=True):
        make_ring(ring, f"{case_file}: {name}")  # finite, at least three vertices, simple
    malformed = f"{frames_file}: malformed frames file"
    try:
        corr = np.asarray(doc.get("correspondence", []), dtype=np.float64).reshape(-1, 2)
    except (TypeError, ValueError, OverflowError):
        raise PolymorphError(f"{malformed} (its \"correspondence\" is not a list of index pairs)") from None
    if len(corr) != vertices:
        raise PolymorphError(f"{frames_file}: no correspondence matching the frames")
    if not all(np.all(np.isfinite(c) & (c >= 0) & (c < len(r))) for c, r in zip(corr.T, rings, strict=True)):
        raise PolymorphError(f"{malformed} (its \"correspondence\" leaves the case's rings)")
    listed = doc.get("pairs") or []
    keys, sizes = ("source", "target", "frame_vertex"), (len(rings[0]), len(rings[1]), vertices)
    if not (isinstance(listed, list) and all(
            isinstance(p, dict) and all(type(p.get(k)) is int and 0 <= p[k] < n for k, n in zip(keys, sizes, strict=True))
            for p in listed)):
        raise PolymorphError(f"{malformed} (its \"pairs\" are not source, target and frame vertex indices)")
    pairs = [tuple(p[k] for k in keys) for p in listed]
    return dict(source=rings[0], target=rings[1], source_index=corr[:, 0], target_index=corr[:, 1],
                pairs=pairs or None)


def _whole(value: object) -> int:
    """A ring or part number of a frames file: a JSON integer (not 0.5, true or 1e400)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError
    return value


def _frames_layout(doc: dict, path: Path):
    """The Layout of a version 2 frames file's rings."""
    from .core.geometry import Layout

    rings = doc.get("rings")
    sizes = doc["ring_sizes"]
    try:
        if not isinstance(rings, list) or len(rings) != len(sizes):
            raise ValueError
        outer = {_whole(r["part"]): k for k, r in enumerate(rings) if not r["hole"]}
        parents = tuple(_whole(r["around"]) if r.get("around") is not None else
                        outer[_whole(r["part"])] if r["hole"] else k for k, r in enumerate(rings))
        if not all(0 <= x < len(sizes) for x in parents) or min(sizes, default=0) < 3:
            raise ValueError
        params = doc.get("params")
        layout = Layout(tuple(sizes), parents,
                        overlap=isinstance(params, dict) and params.get("parts") == "overlap")
        if layout.holes != tuple(bool(r["hole"]) for r in rings):  # also refuses nesting in a cycle
            raise ValueError
    except (ValueError, KeyError, TypeError):
        raise PolymorphError(f"{path}: malformed frames file (its \"rings\" do not describe the frames)") from None
    return layout


@main.command()
@click.argument("frames_file", type=click.Path(path_type=Path))
@click.argument("reference", type=click.Path(path_type=Path))
@click.option("--tolerance", type=click.FloatRange(min=0), default=1e-6, show_default=True, callback=_finite,
              help="Largest allowed coordinate difference, relative to the reference's size.")
def check(frames_file: Path, reference: Path, tolerance: float) -> None:
    """Compare a frames JSON file with a reference; exit 1 with a summary if they differ."""
    try:
        t_a, f_a, _ = jsonio.read_frames(frames_file)
        t_b, f_b, _ = jsonio.read_frames(reference)
    except PolymorphError as exc:
        raise click.ClickException(str(exc)) from None
    if f_a.shape != f_b.shape:
        raise click.ClickException(
            f"{frames_file}: shape {f_a.shape[0]} frames x {f_a.shape[1]} vertices differs from "
            f"{reference}: {f_b.shape[0]} x {f_b.shape[1]}")
    scale = float(np.ptp(f_b.reshape(-1, 2), axis=0).max()) or 1.0
    diff = np.hypot(*(f_a - f_b).reshape(-1, 2).T).reshape(f_a.shape[:2]) / scale
    t_diff = float(np.abs(t_a - t_b).max()) if len(t_a) else 0.0
    bad = np.argwhere(diff > tolerance)
    if len(bad) == 0 and t_diff <= 1e-12:
        _print(f"ok: {len(f_a)} frames within {tolerance:g} (largest {diff.max():.3g})")
        return
    per_frame = (diff > tolerance).sum(axis=1)
    worst = np.unravel_index(np.argmax(diff), diff.shape)
    lines = [f"{len(bad)} vertices in {int((per_frame > 0).sum())} of {len(f_a)} frames differ by more "
             f"than {tolerance:g} (relative); largest {diff.max():.3g} at frame {worst[0]}, vertex {worst[1]}"]
    if t_diff > 1e-12:
        lines.append(f"t values differ by up to {t_diff:.3g}")
    for k in np.flatnonzero(per_frame)[:5]:
        lines.append(f"  frame {k}: {per_frame[k]} vertices, largest {diff[k].max():.3g}")
    click.echo("\n".join(lines), err=True)
    sys.exit(1)


def _iter_with_progress(prepared: PreparedShape, times: np.ndarray, quiet: bool, decimals: int | None,
                        streamed: bool = False) -> Iterator[np.ndarray]:
    """The frames one by one, with a progress bar on stderr when it is a terminal and the
    job is long; `decimals` they are written with, if rounded; `streamed`: each large
    frame made while the caller writes the one before."""
    from .core import parallel

    depth = max((ring.depth for ring in prepared.pairs), default=0)
    big = len(times) * prepared.layout.total * (depth + 1) > 5e6
    frames = prepared.iter_frames(times, decimals)
    if streamed:
        frames = parallel.ahead(frames, prepared.layout.total * (depth + 1))
    if quiet or not big or not sys.stderr.isatty():
        yield from frames
        return
    with click.progressbar(length=len(times), label="frames", file=sys.stderr) as bar:
        for frame in frames:
            yield frame
            bar.update(1)


def _frames_with_progress(prepared: PreparedShape, times: np.ndarray, quiet: bool, decimals: int | None) -> np.ndarray:
    """All frames, (F, N, 2)."""
    out = np.empty((len(times), prepared.layout.total, 2))
    for k, frame in enumerate(_iter_with_progress(prepared, times, quiet, decimals)):
        out[k] = frame
    return out


def _metadata(prepared: Prepared, pairs: list[list[int]] | None) -> dict:
    corr = np.stack([prepared.source_index, prepared.target_index], axis=1)
    meta: dict = {
        "generator": f"polymorph {__version__}",
        "params": prepared.params.as_dict(),
        "vertices": int(len(corr)),
        "correspondence": _positions(corr),
        "depth": {
            "source": prepared.depth_source,
            "target": prepared.depth_target,
            "correlated": prepared.depth,
        },
        "global_rotation_degrees": round(float(np.degrees(prepared.global_rotation)), 9) + 0.0,
    }
    if pairs:
        meta["pairs"] = [
            {"source": i, "target": j, "frame_vertex": _frame_vertex(corr, prepared, i, j)}
            for i, j in pairs
        ]
    if prepared.start is not None:
        meta["start_pair"] = [int(prepared.source.input_index[prepared.start.source_vertex]),
                              int(prepared.target.input_index[prepared.start.target_vertex])]
    return meta


def _positions(corr: np.ndarray) -> list[list[int | float]]:
    """(M, 2) input vertex indices, or vertex + fraction for points inserted on edges, as
    JSON-ready pairs: whole numbers as ints, fractions rounded to 12 decimals."""
    out: list[list[int | float]] = corr.astype(np.int64).tolist()
    for i, j in np.argwhere(corr != np.trunc(corr)).tolist():
        out[i][j] = round(float(corr[i, j]), 12)
    return out


def _frame_vertex(corr: np.ndarray, prepared: Prepared, i: int, j: int) -> int:
    """Output vertex at which user pair (i, j) is held (input indices, repeats merged)."""
    si = prepared.source.input_index[prepared.source.from_input[i]]
    tj = prepared.target.input_index[prepared.target.from_input[j]]
    hit = np.flatnonzero((corr[:, 0] == si) & (corr[:, 1] == tj))
    return int(hit[0])


def _shape_metadata(prepared: PreparedShape, pairs: list[list[int]] | None) -> dict:
    """Version 2 metadata: each frame ring's origin, and for matched rings the ring
    pipeline's figures (correspondence in positions of the ring's own vertices)."""
    rings = []
    layout = prepared.layout
    outers = [k for k in range(len(layout.sizes)) if not layout.holes[k]]
    for k, (m, ring) in enumerate(zip(prepared.matches, prepared.rings, strict=True)):
        parent = layout.parents[k]
        entry: dict = {"part": outers.index(parent if layout.holes[k] else k), "hole": layout.holes[k],
                       "around": parent if parent != k else None, "source": m.source, "target": m.target,
                       "vertices": prepared.layout.sizes[k]}
        if m.source is not None and m.target is not None:
            meta = _metadata(ring, None)  # type: ignore[arg-type]
            entry.update({key: meta[key] for key in ("correspondence", "depth", "global_rotation_degrees")})
            if "start_pair" in meta:
                entry["start_pair"] = meta["start_pair"]
        rings.append(entry)
    meta = {"generator": f"polymorph {__version__}", "params": prepared.params.as_dict(),
            "vertices": prepared.layout.total, "rings": rings}
    if pairs:
        meta["pairs"] = [{"source": i, "target": j} for i, j in pairs]
    return meta


def _report_matching(prepared: PreparedShape) -> None:
    src, tgt = prepared.source, prepared.target
    click.echo(f"rings: source {len(src.rings)} in {src.parts} parts, target {len(tgt.rings)} in {tgt.parts} parts",
               err=True)
    for m in prepared.matches:
        a = f"source {src.describe_ring(m.source)}" if m.source is not None else None
        b = f"target {tgt.describe_ring(m.target)}" if m.target is not None else None
        if a and b:
            cost = f" (cost {m.cost:.3f})" if m.cost is not None else " (the only pair)"
            click.echo(f"match: {a} -> {b}{cost}", err=True)
        elif a:
            click.echo(f"match: {a} shrinks to a point", err=True)
        else:
            click.echo(f"match: {b} grows from a point", err=True)


def _report(prepared: Prepared, prep_s: float, frames_s: float, whole: PreparedShape | None = None) -> None:
    lines = []
    if prepared.start is not None:
        s = prepared.start
        kind = "rotation-aware" if s.rotation_aware else "upright"
        lines.append(
            f"start pair: source {prepared.source.input_index[s.source_vertex]} -> target "
            f"{prepared.target.input_index[s.target_vertex]} ({kind} fit {s.fit:.4f}, "
            f"rotation {np.degrees(s.rotation):.2f} deg)"
        )
    lines += [
        f"vertices: source {prepared.source.n}, target {prepared.target.n}, "
        f"morph {len(prepared.source_index)}",
        *([f"features matched: {prepared.features_matched}" + ("" if prepared.features_matched else
           " (by arc length: none found, a similar pair, or they would turn the morph or fold it more)")]
          if prepared.params.align_used == "features" else []),
        f"depth: source {prepared.depth_source} ({prepared.steps_source} steps), target "
        f"{prepared.depth_target} ({prepared.steps_target} steps), correlated {prepared.depth}",
        f"global rotation: {np.degrees(prepared.global_rotation):.3f} deg",
    ]
    if whole is not None:
        lines.append(f"time: prepare {prep_s * 1e3:.1f} ms, frames {frames_s * 1e3:.1f} ms")
    if whole is not None and whole.params.corrections[1]:
        fix = whole.repair
        lines.append(f"fold repair: probe frames folding {len(fix.crossing_probes)} of {len(fix.times) - 2}; "
                     f"frames repaired on their own (last resort) {fix.fallbacks}; "
                     f"frames repaired again once rounded {len(fix.refit_rounded)}; "
                     f"probes left unresolved {fix.unresolved}")
        if fix.refined and fix.crossing_probes:
            first, last = fix.ends
            spans = [f"before t = {first:.4g}"] * (first > 0.0) + [f"after t = {last:.4g}"] * (last < 1.0)
            fine = fix.fine
            lines.append(f"fold repair, first level held {', '.join(spans) or 'nowhere'}; second level: "
                         + ("none" if fine is None else f"probe frames folding {len(fine.crossing_probes)}, "
                            f"probes left unresolved {fine.unresolved}"))
        if len(whole.layout.sizes) > 1:
            lines.append(f"rings closed in a frame (last resort): {whole.closed_rings}")
    for line in lines:
        click.echo(line, err=True)


if __name__ == "__main__":  # pragma: no cover
    main()
