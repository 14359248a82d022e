#!/usr/bin/env python3
"""Experiment II: would a merge rule on m cross links at a lower level rejoin sooner?

    tools/ii_merge_levels.py [--seeds 1-10] [--links 1,2,3,5,10]
                             [--program build/host-release/tests/integration/ii_similarities]

The clustering threshold is epsilon = mean + q sd of the null pool, q = sqrt(2 ln P) for
P pairs: about the level the largest of P independent null similarities reaches
(dsp/null_similarity.hpp). By the same extreme-value argument the m-th largest of them
reaches about mean + sqrt(2 ln(P / m)) sd, which is lower. The rule measured here: K1
and K2 (sensors 0-11 and 12-23) are joined when at least m of their 144 cross links
exceed that m-th level. m = 1 is single linkage at epsilon; the estimator's own rule
(two-link merges at epsilon) is between m = 1 and m = 2.

Runs ii_similarities (tests/integration/ii_similarities.cpp; every 50 samples) once per
seed, two at a time, and prints per seed and m: the samples after the release (50,000)
from which the rule never joins the robots again while they are free, and the samples
after the reconnection (100,000) from which it always joins them; beside them the same
two spans for the estimator's own partition (its labels; the release span needs each
robot in one cluster as well). A span is judged on the 50-sample rows. Offline: the
rule does not feed back into the estimator.

The numbers are in docs/REPRODUCTION.md ("Experiment II", "Session 10").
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


def run(program, seed):
    text = subprocess.run([program, str(seed)], check=True, capture_output=True, text=True).stdout
    rows = []
    for line in text.splitlines():
        f = line.split()
        if len(f) != 5 + len(PAIRS):
            sys.exit(f"ii_merge_levels: seed {seed}: a line with {len(f)} fields, not {5 + len(PAIRS)}")
        rows.append((int(f[0]), float(f[1]), float(f[2]), float(f[3]), f[4], [float(x) for x in f[5:]]))
    return rows


def kept_from(rows, ok, lo, hi):
    """Samples after lo from which ok(row) holds on every row up to hi."""
    last_bad = None
    for row in rows:
        if lo < row[0] < hi and not ok(row):
            last_bad = row[0]
    return 50 if last_bad is None else last_bad + 50 - lo


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    ap.add_argument("--seeds", type=seeds_arg, default=seeds_arg("1-10"))
    ap.add_argument("--links", default="1,2,3,5,10")
    ap.add_argument("--program", default="build/host-release/tests/integration/ii_similarities")
    args = ap.parse_args()
    links = [int(m) for m in args.links.split(",")]
    if not pathlib.Path(args.program).is_file():
        sys.exit(f"ii_merge_levels: {args.program} not found (cmake --build --preset host-release --target ii_similarities)")
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        runs = dict(zip(args.seeds, pool.map(lambda s: run(args.program, s), args.seeds)))

    def joined(row, m):
        _, eps, sd, q, _, s = row
        level = eps - q * sd + math.sqrt(2.0 * math.log(len(PAIRS) / m)) * sd
        return sum(1 for k in CROSS if s[k] > level) >= m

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
        rel = sum(a <= 8000 for a, _ in cells)
        rec = sum(b <= 2000 for _, b in cells)
        print(f"{name:12}" + "".join(f"{a:>7,}/{b:<6,}" for a, b in cells) + f"   {rel:>2} of {len(cells)}{'':8}{rec:>2} of {len(cells)}")


if __name__ == "__main__":
    main()
