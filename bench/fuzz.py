"""Long fuzz run of the morph on awkward polygons (the strategies of tests/strategies.py),
with and without pairs; counts outcomes instead of stopping at the first failure.

    python bench/fuzz.py [--examples 2000] [--max-vertices 120] [--seed 0]

Outcomes: "ok" (every property held), a PolymorphError class name (refused cleanly:
allowed), "PROPERTY" (a property broke) or "BUG <exception>" (another exception escaped,
or a numpy RuntimeWarning, which would be a stray line on stderr).
The first few non-allowed examples are printed in full, ready to paste into a test.
Frames must be simple by GEOS (the default corrections are on), except those the fold repair
reports it could not untangle ("CrossingReported", allowed: the command warns).
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
import warnings
from collections import Counter
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.strategies import check_morph, pairs_for, polygons, same_orientation  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=2000)
    ap.add_argument("--max-vertices", type=int, default=120)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    warnings.simplefilter("error", RuntimeWarning)  # a numpy warning is a stray stderr line: a bug
    outcomes: Counter[str] = Counter()
    by_kind: Counter[tuple[str, str]] = Counter()
    bad: list[str] = []
    slowest: list[tuple[float, str]] = []
    messages: dict[str, Counter[str]] = {}

    @seed(args.seed)
    @settings(max_examples=args.examples, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(polygons(max_vertices=args.max_vertices), polygons(max_vertices=args.max_vertices),
           st.booleans(), st.data())
    def run(a, b, with_pairs, data):
        target = same_orientation(a.vertices, b.vertices) if with_pairs else b.vertices
        pairs = data.draw(pairs_for(len(a.vertices), len(target))) if with_pairs else None
        started = time.perf_counter()
        try:
            outcome = check_morph(a.vertices, target, pairs)
        except AssertionError as exc:
            outcome = "PROPERTY"
            bad.append(f"{outcome}: {exc}\n  source={a!r}\n  target={b!r}\n  pairs={pairs!r}")
        except Exception as exc:  # noqa: BLE001 - every escape is counted, not raised
            outcome = f"BUG {type(exc).__name__}"
            bad.append(f"{outcome}: {exc}\n  source={a!r}\n  target={b!r}\n  pairs={pairs!r}\n"
                       + "".join(traceback.format_exc(limit=-3)))
        took = time.perf_counter() - started
        if ":" in outcome and not outcome.startswith(("PROPERTY", "BUG")):
            outcome, message = outcome.split(":", 1)
            messages.setdefault(outcome, Counter())[message.strip()[:160]] += 1
        slowest.append((took, f"{a.kind} ({len(a.vertices)}) -> {b.kind} ({len(b.vertices)})"))
        slowest.sort(reverse=True)
        del slowest[3:]
        outcomes[outcome] += 1
        by_kind[(f"{a.kind} -> {b.kind}" if not with_pairs else f"{a.kind} -> {b.kind} +pairs", outcome)] += 1

    started = time.perf_counter()
    run()
    total = sum(outcomes.values())
    print(f"{total} morphs in {time.perf_counter() - started:.1f} s "
          f"(seed {args.seed}, up to {args.max_vertices} vertices)")
    for outcome, count in outcomes.most_common():
        print(f"  {outcome:24s} {count:6d}")
    refused = Counter()
    for (pair, outcome), count in by_kind.items():
        if outcome != "ok":
            refused[f"{pair}: {outcome}"] += count
    if refused:
        print("not ok, by kind:")
        for line, count in refused.most_common(15):
            print(f"  {count:5d}  {line}")
    for outcome, texts in messages.items():
        print(f"{outcome} messages:")
        for text, count in texts.most_common(5):
            print(f"  {count:5d}  {text}")
    print("slowest: " + "; ".join(f"{t * 1e3:.0f} ms {what}" for t, what in slowest))
    for text in bad[:5]:
        print(text)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
