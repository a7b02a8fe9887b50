"""The `polymorph` command: parses options, calls io and core, maps errors to exit codes."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click
import numpy as np

from . import __version__
from .core.pipeline import Prepared, prepare
from .errors import PolymorphError
from .io import atomic, jsonio
from .io.svgframes import frame_svgs
from .types import SCHEMES, MorphParams

FORMATS = ("json", "svg")
DEFAULTS = MorphParams()


def parse_pairs(text: str | None) -> list[list[int]] | None:
    """"0:0,12:40" -> [[0, 0], [12, 40]]."""
    if text is None or not text.strip():
        return None
    pairs = []
    for item in text.split(","):
        left, sep, right = item.strip().partition(":")
        try:
            if not sep:
                raise ValueError
            pairs.append([int(left), int(right)])
        except ValueError:
            raise click.BadParameter(
                f"{item.strip()!r} is not SOURCE:TARGET (e.g. \"0:0,12:40\")", param_hint="--pairs"
            ) from None
    return pairs


def _say(quiet: bool, message: str) -> None:
    if not quiet:
        click.echo(message, err=True)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="polymorph")
def main() -> None:
    """Morph one simple polygon into another (Goldstein & Gotsman, multiresolution
    representation by polygon evolution)."""


@main.command()
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--pairs", help='Correspondence as SOURCE:TARGET vertex indices, e.g. "0:0,12:40". '
              "Overrides the case file's. Default: automatic.")
@click.option("--frames", "frame_count", type=int, default=21, show_default=True,
              help="Number of frames, t evenly spaced from 0 to 1 inclusive (>= 2).")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="json", show_default=True,
              help="json: one frames file; svg: one file per frame.")
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None,
              help="json: a file, or - for stdout [default: -]. svg: a directory "
                   "[default: <first input's name>-frames].")
@click.option("--precision", type=click.IntRange(0, 15), default=6, show_default=True,
              help="Decimals written for coordinates.")
@click.option("--scheme", type=click.Choice(SCHEMES), default=DEFAULTS.scheme, show_default=True,
              help="Evolution scheme: implicit (log-time semi-implicit) or explicit (the paper's).")
@click.option("--max-levels", type=click.IntRange(1, 100000), default=DEFAULTS.max_levels,
              show_default=True, help="Most stored levels per representation.")
@click.option("--in-out/--no-in-out", default=DEFAULTS.use_in_out, show_default=True,
              help="The paper's in/out heuristic for vector pairs.")
@click.option("-v", "--verbose", is_flag=True, help="Report the correspondence, depths and timings on stderr.")
@click.option("-q", "--quiet", is_flag=True, help="No progress or messages on stderr.")
def morph(
    inputs: tuple[Path, ...],
    pairs: str | None,
    frame_count: int,
    fmt: str,
    output: Path | None,
    precision: int,
    scheme: str,
    max_levels: int,
    in_out: bool,
    verbose: bool,
    quiet: bool,
) -> None:
    """Morph a source polygon into a target polygon.

    INPUTS is a case file (source, target, optional correspondence) or a source and a
    target polygon file, JSON.
    """
    if frame_count < 2:
        raise click.BadParameter(f"must be at least 2, got {frame_count}", param_hint="--frames")
    user_pairs = parse_pairs(pairs)
    if len(inputs) not in (1, 2):
        raise click.UsageError("give one case file or a source and a target polygon file")
    params = MorphParams(scheme=scheme, max_levels=max_levels, use_in_out=in_out)  # type: ignore[arg-type]
    try:
        if len(inputs) == 1:
            source, target, case_pairs = jsonio.read_case(inputs[0])
            names = (f"{inputs[0]}: source", f"{inputs[0]}: target")
        else:
            source, target, case_pairs = jsonio.read_polygon(inputs[0]), jsonio.read_polygon(inputs[1]), None
            names = (str(inputs[0]), str(inputs[1]))
        use_pairs = user_pairs if user_pairs is not None else case_pairs
        started = time.perf_counter()
        prepared = prepare(source, target, use_pairs, params, names=names)
        prepared_at = time.perf_counter()
        times = np.linspace(0.0, 1.0, frame_count)
        frames = _frames_with_progress(prepared, times, quiet)
        done = time.perf_counter()
        if verbose:
            _report(prepared, prepared_at - started, done - prepared_at)
        if fmt == "json":
            text = jsonio.frames_document(times, frames, precision, _metadata(prepared, use_pairs))
            if output is None or str(output) == "-":
                click.echo(text, nl=False)
            else:
                atomic.write_text(output, text)
                _say(quiet, f"wrote {output}")
        else:
            directory = output or Path(f"{inputs[0].stem}-frames")
            digits = max(3, len(str(frame_count - 1)))
            svgs = frame_svgs(frames, precision=precision)
            atomic.write_files(
                directory, ((f"frame-{k:0{digits}d}.svg", svg) for k, svg in enumerate(svgs))
            )
            _say(quiet, f"wrote {frame_count} SVG frames to {directory}/")
    except PolymorphError as exc:
        raise click.ClickException(str(exc)) from None


def _frames_with_progress(prepared: Prepared, times: np.ndarray, quiet: bool) -> np.ndarray:
    """Frames, with a progress bar on stderr when it is a terminal and the job is long."""
    big = len(times) * len(prepared.source_index) * (prepared.depth + 1) > 5e7
    if quiet or not big or not sys.stderr.isatty():
        return prepared.frames(times)
    out = np.empty((len(times), len(prepared.source_index), 2))
    with click.progressbar(length=len(times), label="frames", file=sys.stderr) as bar:
        for k, frame in enumerate(prepared.iter_frames(times)):
            out[k] = frame
            bar.update(1)
    return out


def _metadata(prepared: Prepared, pairs: list[list[int]] | None) -> dict:
    corr = np.stack([prepared.source_index, prepared.target_index], axis=1)
    meta: dict = {
        "generator": f"polymorph {__version__}",
        "params": prepared.params.as_dict(),
        "vertices": int(len(corr)),
        "correspondence": corr.tolist(),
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


def _frame_vertex(corr: np.ndarray, prepared: Prepared, i: int, j: int) -> int:
    """Output vertex at which user pair (i, j) is held (input indices, repeats merged)."""
    si = prepared.source.input_index[prepared.source.from_input[i]]
    tj = prepared.target.input_index[prepared.target.from_input[j]]
    hit = np.flatnonzero((corr[:, 0] == si) & (corr[:, 1] == tj))
    return int(hit[0])


def _report(prepared: Prepared, prep_s: float, frames_s: float) -> None:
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
        f"depth: source {prepared.depth_source} ({prepared.steps_source} steps), target "
        f"{prepared.depth_target} ({prepared.steps_target} steps), correlated {prepared.depth}",
        f"global rotation: {np.degrees(prepared.global_rotation):.3f} deg",
        f"time: prepare {prep_s * 1e3:.1f} ms, frames {frames_s * 1e3:.1f} ms",
    ]
    for line in lines:
        click.echo(line, err=True)


if __name__ == "__main__":  # pragma: no cover
    main()
