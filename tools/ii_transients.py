#!/usr/bin/env python3
"""Experiment II: how long the clustering's wrong partitions last, and what a hold would do.

    tools/ii_transients.py [--seeds 1-10] [--holds 1,8,33] [--merge-hold M] [--hysteresis MARGIN]
                           [--split-margin M] [--program build/host-release/tests/integration/ii_partitions]

Runs ii_partitions (tests/integration/ii_partitions.cpp) once per seed (two at a time)
and prints, per seed:

  - every wrong partition of the free phase (50,000-100,000) and after the reconnection
    (100,000-150,000): first and last sample, duration in samples, and what is wrong
    (merge: a cluster holds sensors of both robots; split: a robot is in two or more
    clusters);
  - for each hold H of --holds, the steps after the release and after the reconnection
    from which the partition is right and kept until the next change: on the 100-step
    grid that `bodyschema run ii_two_robots` reports ("grid") and at every sample
    ("exact"). Hold H: a candidate partition replaces the reported one once it has been
    the clustering's result at H consecutive clustering updates (one every K = 10
    samples), so H = 1 is no hold and a hold of H delays every change by (H - 1) K
    samples. The hold does not feed back into the similarity, so simulating it on the
    recorded partitions gives exactly what the estimator would report with it.
    --merge-hold M holds a change that only merges reported clusters M updates instead
    (1: at once), the others H. --hysteresis MARGIN simulates an edge rule on the
    similarities (on above epsilon + MARGIN, off at epsilon); --split-margin M sets the
    estimator's own split hysteresis (EstimatorConfig::split_margin; default: the
    robust method's).

The numbers are in docs/REPRODUCTION.md ("Experiment II", "Flicker: a hold measured").
"""
import argparse
import bisect
import concurrent.futures
import pathlib
import subprocess
import sys

RELEASE, RECONNECTION, END = 50000, 100000, 150000
GRID = 100  # the rows `bodyschema run` checks
EVERY = 10  # K in ii_two_robots.toml


def run(program, seed, hysteresis, split_margin):
    args = [program, str(seed)] + (["--hysteresis", str(hysteresis)] if hysteresis is not None else [])
    args += ["--split-margin", str(split_margin)] if split_margin is not None else []
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    rows = []
    for line in out.splitlines():
        sample, estimated, truth = line.split()
        rows.append((int(sample), estimated, truth))
    return rows


def what_is_wrong(estimated, truth):
    n = len(truth)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    merge = any(estimated[i] == estimated[j] and truth[i] != truth[j] for i, j in pairs)
    split = any(estimated[i] != estimated[j] and truth[i] == truth[j] for i, j in pairs)
    return "+".join(k for k, v in (("merge", merge), ("split", split)) if v)


def wrong_spans(rows, begin, end):
    """Maximal sample spans in (begin, end] where the estimate is not the truth."""
    spans = []
    for k, (sample, estimated, truth) in enumerate(rows):
        nxt = rows[k + 1][0] if k + 1 < len(rows) else END + 1
        lo, hi = max(sample, begin + 1), min(nxt, end + 1)
        if lo >= hi or estimated == truth:
            continue
        kind = what_is_wrong(estimated, truth)
        if spans and spans[-1][1] == lo:
            spans[-1][1] = hi
            spans[-1][2].add(kind)
        else:
            spans.append([lo, hi, {kind}])
    return spans


def coarser(a, b):
    """b only merges clusters of a (or is a): every pair together in a is together in b."""
    n = len(a)
    return all(a[i] != a[j] or b[i] == b[j] for i in range(n) for j in range(i + 1, n))


def held(rows, hold, merge_hold=None):
    """(sample, reported partition) at each change of the reported partition."""
    samples = [r[0] for r in rows]

    def estimate(s):
        return rows[bisect.bisect_right(samples, s) - 1][1]

    first = rows[1][0]  # the first clustering update: replaces "no evidence" at once
    reported = [(first, estimate(first))]
    candidate, seen = reported[0][1], hold
    for s in range(first + EVERY, END + 1, EVERY):
        e = estimate(s)
        seen = seen + 1 if e == candidate else 1
        candidate = e
        need = merge_hold if merge_hold is not None and coarser(reported[-1][1], candidate) else hold
        if candidate != reported[-1][1] and seen >= need:
            reported.append((s, candidate))
    return reported


def kept_from(rows, reported):
    """Steps after the release and after the reconnection until right and kept right."""
    samples = [r[0] for r in rows]
    changes = [r[0] for r in reported]

    def truth(s):
        return rows[bisect.bisect_right(samples, s) - 1][2]

    def shown(s):
        return reported[bisect.bisect_right(changes, s) - 1][1]

    result = {}
    for begin, end in ((RELEASE, RECONNECTION), (RECONNECTION, END)):
        last = begin
        for s in range(begin + GRID, end + 1, GRID):
            if shown(s) != truth(s):
                last = s
        grid = "never" if last == end else last - begin + GRID
        points = sorted(set(changes + samples))
        last = begin
        for k, p in enumerate(points):
            lo = max(p, begin + 1)
            hi = min(points[k + 1] - 1 if k + 1 < len(points) else end, end)
            if lo <= hi and shown(lo) != truth(lo):
                last = hi
        exact = "never" if last == end else last - begin  # samples, as `bodyschema run` prints
        result[begin] = (grid, exact)
    return result


def seed_range(text):
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in text.split(",")]


def main():
    root = pathlib.Path(__file__).resolve().parent.parent
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1-10")
    p.add_argument("--holds", default="1,8,33")
    p.add_argument("--hysteresis", type=float, default=None)
    p.add_argument("--split-margin", type=float, default=None,
                   help="the estimator's split margin in null sds (default: the method's)")
    p.add_argument("--merge-hold", type=int, default=None,
                   help="hold for changes that only merge reported clusters (default: the same H)")
    p.add_argument("--program", default=str(root / "build/host-release/tests/integration/ii_partitions"))
    a = p.parse_args()
    seeds = seed_range(a.seeds)
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        runs = dict(zip(seeds, pool.map(lambda s: run(a.program, s, a.hysteresis, a.split_margin), seeds)))

    print("wrong partitions: first-last sample (samples, what)")
    for s in seeds:
        for name, begin, end in (("free", RELEASE, RECONNECTION), ("rejoined", RECONNECTION, END)):
            spans = wrong_spans(runs[s], begin, end)
            text = "  ".join(f"{lo}-{hi - 1} ({hi - lo}, {'/'.join(sorted(k))})" for lo, hi, k in spans)
            print(f"  seed {s:2d} {name:8s} {text}")
    for hold in seed_range(a.holds):
        merges = f", merges {a.merge_hold}" if a.merge_hold is not None else ""
        print(f"hold H = {hold} updates{merges} (delay {(hold - 1) * EVERY} samples): kept right "
              f"after the release / after the reconnection, grid (exact)")
        met = [0, 0]
        for s in seeds:
            k = kept_from(runs[s], held(runs[s], hold, a.merge_hold))
            (rg, re), (cg, ce) = k[RELEASE], k[RECONNECTION]
            met[0] += rg != "never" and rg <= 8000
            met[1] += cg != "never" and cg <= 2000
            print(f"  seed {s:2d}  {rg!s:>6} ({re!s:>6})   {cg!s:>6} ({ce!s:>6})")
        print(f"  grid: within 8,000 after the release on {met[0]} of {len(seeds)}, "
              f"within 2,000 after the reconnection on {met[1]} of {len(seeds)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
