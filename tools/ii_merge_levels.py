#!/usr/bin/env python3
"""Experiment II: would a merge rule on m cross links at a lower level rejoin sooner?

    tools/ii_merge_levels.py [--seeds 1-10] [--links 1,2,3,5,10] [--approach M] [--matching]
                             [--lag-step S]
                             [--program build/host-release/tests/integration/ii_similarities]

The clustering threshold is epsilon = mean + q sd of the null pool, q = sqrt(2 ln P) for
P pairs: about the level the largest of P independent null similarities reaches
(dsp/null_similarity.hpp). By the same extreme-value argument the m-th largest of them
reaches about mean + sqrt(2 ln(P / m)) sd, which is lower. The rule measured here: K1
and K2 (sensors 0-11 and 12-23) are joined when at least m of their 144 cross links
exceed that m-th level. m = 1 is single linkage at epsilon. (The estimator's own rule is
two links at epsilon, or one that has lasted a smoothing horizon, with split hysteresis;
see dsp/clustering.hpp.)

Runs ii_similarities (tests/integration/ii_similarities.cpp; every 50 samples) once per
seed, two at a time, and prints per seed and m: the samples after the release (50,000)
from which the rule never joins the robots again while they are free, and the samples
after the reconnection (100,000) from which it always joins them; beside them the same
two spans for the estimator's own partition (its labels; the release span needs each
robot in one cluster as well, the m rows only look at the cross links). A span is
judged on the 50-sample rows; "never" when the last row is still wrong. Offline: the
rule does not feed back into the estimator (nor does it hold the clustering at
NullSimilarity::kUndecidable, which epsilon does not reach in Experiment II).

--matching counts the links above the level that share no sensor (a maximum matching
between K1's and K2's sensors) instead of all of them: links through one sensor all
carry that sensor's signal, so they are not independent evidence.

--lag-step S runs the estimator with its smoothed curves at every S-th lag
(EstimatorConfig::similarity_lag_step; the "estimator" row and the similarities both).

--approach M adds, per seed, where the robots were: the median distance between their
centres while free, the last free-phase row the rule m = M joins them, and their closest
approach in the 1,500 samples before it; and the free-phase rows with any sensor in a
shadow.

The numbers are in docs/REPRODUCTION.md ("Experiment II", "Session 10", "Session 11").
"""
import argparse
import concurrent.futures
import math
import pathlib
import subprocess
import sys

RELEASE, RECONNECTION, END = 50000, 100000, 150000
SENSORS, HALF = 24, 12
PAIRS = [(i, j) for i in range(SENSORS) for j in range(i + 1, SENSORS)]
CROSS = [k for k, (i, j) in enumerate(PAIRS) if (i < HALF) != (j < HALF)]


def seeds_arg(text):
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def run(program, seed, lag_step=None):
    extra = ["--lag-step", str(lag_step)] if lag_step else []
    text = subprocess.run([program, str(seed)] + extra, check=True, capture_output=True, text=True).stdout
    rows = []
    for line in text.splitlines():
        f = line.split()
        if len(f) != 7 + len(PAIRS):
            sys.exit(f"ii_merge_levels: seed {seed}: a line with {len(f)} fields, not {7 + len(PAIRS)}")
        # (sample, epsilon, sd, q, labels, similarities, distance m, shadowed sensors)
        rows.append((int(f[0]), float(f[1]), float(f[2]), float(f[3]), f[6], [float(x) for x in f[7:]],
                     float(f[4]), int(f[5])))
    return rows


def matching_size(s, level, enough):
    """Size of a maximum matching of the cross links above level (Kuhn's augmenting
    paths), counted up to `enough`."""
    adj = {}
    for k in CROSS:
        if s[k] > level:
            i, j = PAIRS[k]
            adj.setdefault(i, []).append(j)
    owner = {}

    def augment(a, seen):
        for c in adj.get(a, ()):
            if c not in seen:
                seen.add(c)
                if c not in owner or augment(owner[c], seen):
                    owner[c] = a
                    return True
        return False

    size = 0
    for a in adj:
        if augment(a, set()):
            size += 1
            if size >= enough:
                break
    return size


def kept_from(rows, ok, lo, hi):
    """Samples after lo from which ok(row) holds on every row up to hi; None: never."""
    inside = [row for row in rows if lo < row[0] < hi]
    bad = [row[0] for row in inside if not ok(row)]
    if not bad:
        return 50
    return None if bad[-1] == inside[-1][0] else bad[-1] + 50 - lo


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    ap.add_argument("--seeds", type=seeds_arg, default=seeds_arg("1-10"))
    ap.add_argument("--links", default="1,2,3,5,10")
    ap.add_argument("--approach", type=int, default=0, help="m of the rule whose free-phase joins are located")
    ap.add_argument("--lag-step", type=int, default=None, help="the smoothed curves' lag step S (default: the scenario's)")
    ap.add_argument("--matching", action="store_true",
                    help="count links with no sensor in common (a maximum matching), not all links")
    ap.add_argument("--program", default="build/host-release/tests/integration/ii_similarities")
    args = ap.parse_args()
    try:
        links = [int(m) for m in args.links.split(",")]
    except ValueError:
        sys.exit(f"ii_merge_levels: --links {args.links}: not a list of integers")
    if any(not 1 <= m <= len(CROSS) for m in links + ([args.approach] if args.approach else [])):
        sys.exit(f"ii_merge_levels: --links {args.links}: each m must be in 1..{len(CROSS)} (the cross links)")
    if args.matching and any(m > HALF for m in links + ([args.approach] if args.approach else [])):
        sys.exit(f"ii_merge_levels: --links {args.links} with --matching: a matching has at most {HALF} links")
    if args.lag_step is not None and args.lag_step < 1:
        sys.exit(f"ii_merge_levels: --lag-step {args.lag_step}: must be at least 1")
    program = pathlib.Path(args.program)
    if not program.is_absolute():
        program = pathlib.Path(__file__).resolve().parent.parent / program
    args.program = str(program)
    if not program.is_file():
        sys.exit(f"ii_merge_levels: {args.program} not found (cmake --build --preset host-release --target ii_similarities)")
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        runs = dict(zip(args.seeds, pool.map(lambda s: run(args.program, s, args.lag_step), args.seeds)))

    def joined(row, m):
        _, eps, sd, q, _, s = row[:6]
        level = eps - q * sd + math.sqrt(2.0 * math.log(len(PAIRS) / m)) * sd
        if not args.matching:
            return sum(1 for k in CROSS if s[k] > level) >= m
        return matching_size(s, level, m) >= m

    def own_two(row):
        labels = row[4]
        return len(set(labels[:HALF])) == 1 and len(set(labels[HALF:])) == 1 and labels[0] != labels[HALF]

    def own_one(row):
        return len(set(row[4])) == 1

    print("samples after the release from which the robots stay apart / after the reconnection"
          " from which they stay joined (50-sample rows)")
    print(f"{'':12}" + "".join(f"{'seed ' + str(s):>14}" for s in args.seeds) + "   release <= 8,000  reconnection <= 2,000")
    table = [("estimator", own_two, own_one)] + [
        (f"m = {m}", (lambda r, m=m: not joined(r, m)), (lambda r, m=m: joined(r, m))) for m in links]
    for name, apart, together in table:
        cells = [(kept_from(runs[s], apart, RELEASE, RECONNECTION), kept_from(runs[s], together, RECONNECTION, END + 1))
                 for s in args.seeds]
        rel = sum(a is not None and a <= 8000 for a, _ in cells)
        rec = sum(b is not None and b <= 2000 for _, b in cells)
        show = lambda v: "never" if v is None else f"{v:,}"
        print(f"{name:12}" + "".join(f"{show(a):>7}/{show(b):<6}" for a, b in cells) + f"   {rel:>2} of {len(cells)}{'':8}{rec:>2} of {len(cells)}")

    if args.approach:
        m = args.approach
        print(f"\nwhere the robots were (rule m = {m}): median distance while free, the last free-phase join,"
              " the closest approach in the 1,500 samples before it; rows with a sensor in a shadow")
        for s in args.seeds:
            free = [r for r in runs[s] if RELEASE < r[0] < RECONNECTION]
            dist = sorted(r[6] for r in free)
            shadowed = sum(1 for r in free if r[7] > 0)
            joins = [r[0] for r in free if joined(r, m)]
            line = f"seed {s:>2}: median {1000 * dist[len(dist) // 2]:4.0f} mm"
            if joins:
                last = joins[-1]
                near = min(r[6] for r in free if last - 1500 <= r[0] <= last)
                line += f", last join at {last:,} (+{last - RELEASE:,}), closest before it {1000 * near:4.0f} mm"
            else:
                line += ", never joined while free"
            print(line + f"; {shadowed} of {len(free)} rows with a shadowed sensor")


if __name__ == "__main__":
    main()
