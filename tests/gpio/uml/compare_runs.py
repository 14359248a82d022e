#!/usr/bin/env python3
"""What edge timing does to a stream and to the schema learnt from it.

  compare_runs.py stream REFERENCE.csv RECONSTRUCTED.csv [--max-shift N]
  compare_runs.py schema REFERENCE.csv OTHER.csv

stream: two recorded streams (t_us,s0,...; one integer code per sensor, empty when
missing) of the same signal, e.g. the thresholded stream a gpio-sim driver played and
what the edge backend rebuilt from the kernel's edge timestamps. The rebuilt one may
start some instants earlier or later (its grid is phased on an edge); the offset with
the fewest differing cells within +-max-shift is used. Prints key=value lines:
offset, instants (compared), cells, cells_differing, instants_differing, missing,
edges (level changes in the reference), edges_matched (the rebuilt stream changes
level in the same instant), and edge_shift_<k> = how many reference edges the rebuilt
stream has k instants late (negative: early); edges with no partner within 3 instants
are edges_unmatched.

schema: two schema CSVs (bodyschema-can / bodyschema-gpio --schema-csv:
publication,samples,sensor,x,y,z,label,...). Compares the last publication of each:
procrustes (the disparity after the best translation, scale, rotation and reflection of
OTHER onto REFERENCE, both scaled to unit size: 0 is the same shape, 1 nothing in
common), max_position_diff (after that alignment, in REFERENCE's units, as a fraction
of its RMS radius), labels_equal (1 when the cluster labels are the same partition),
samples_reference, samples_other.
"""
import sys

import numpy as np


def read_stream(path):
    rows = []
    with open(path) as f:
        header = f.readline().strip().split(",")
        if not header or header[0] != "t_us":
            sys.exit(f"compare_runs.py: {path}: not a stream (header {header[:3]})")
        for line in f:
            fields = line.strip().split(",")
            if len(fields) != len(header):
                continue
            rows.append([int(v) if v != "" else -1 for v in fields[1:]])
    return np.array(rows, dtype=np.int64).reshape(-1, len(header) - 1)


def level(a):
    """Codes to levels 0/1 (the edge backend writes 0 and full scale); -1 stays missing."""
    top = a.max() if a.size else 1
    out = np.where(a < 0, -1, (a * 2 > top).astype(np.int64))
    return out


def compare_streams(ref_path, rec_path, max_shift):
    ref = level(read_stream(ref_path))
    rec = level(read_stream(rec_path))
    if ref.shape[1] != rec.shape[1]:
        sys.exit(f"compare_runs.py: {ref.shape[1]} sensors in {ref_path}, {rec.shape[1]} in {rec_path}")
    best = None
    for off in range(-max_shift, max_shift + 1):
        # rec[i + off] is compared with ref[i]
        lo = max(0, -off)
        hi = min(len(ref), len(rec) - off)
        if hi - lo < len(ref) // 2:
            continue
        r, q = ref[lo:hi], rec[lo + off:hi + off]
        both = (r >= 0) & (q >= 0)
        diff = int(np.sum(both & (r != q)))
        if best is None or diff < best[0]:
            best = (diff, off, lo, hi)
    if best is None:
        sys.exit("compare_runs.py: the streams do not overlap")
    diff, off, lo, hi = best
    r, q = ref[lo:hi], rec[lo + off:hi + off]
    both = (r >= 0) & (q >= 0)
    out = {
        "offset": off,
        "instants": hi - lo,
        "cells": int(both.sum()),
        "cells_differing": diff,
        "instants_differing": int(np.sum(np.any(both & (r != q), axis=1))),
        "missing": int(np.sum(q < 0)),
    }
    shifts = {}
    edges = matched = unmatched = 0
    for s in range(r.shape[1]):
        re = [i for i in range(1, len(r)) if r[i, s] >= 0 and r[i - 1, s] >= 0 and r[i, s] != r[i - 1, s]]
        qe = [i for i in range(1, len(q)) if q[i, s] >= 0 and q[i - 1, s] >= 0 and q[i, s] != q[i - 1, s]]
        qset = set(qe)
        for i in re:
            edges += 1
            if i in qset:
                matched += 1
            k = next((k for d in range(4) for k in (d, -d) if (i + k) in qset and q[i + k, s] == r[i, s]), None)
            if k is None:
                unmatched += 1
            else:
                shifts[k] = shifts.get(k, 0) + 1
    out["edges"] = edges
    out["edges_matched"] = matched
    out["edges_unmatched"] = unmatched
    for k in sorted(shifts):
        out[f"edge_shift_{k}"] = shifts[k]
    return out


def read_schema(path):
    pubs = {}
    with open(path) as f:
        header = f.readline().strip().split(",")
        col = {name: i for i, name in enumerate(header)}
        for name in ("publication", "samples", "sensor", "x", "y", "z", "label"):
            if name not in col:
                sys.exit(f"compare_runs.py: {path}: no column {name}")
        for line in f:
            v = line.strip().split(",")
            if len(v) != len(header):
                continue
            p = int(v[col["publication"]])
            pubs.setdefault(p, []).append(
                (int(v[col["sensor"]]), int(v[col["samples"]]),
                 [int(v[col["x"]]), int(v[col["y"]]), int(v[col["z"]])], int(v[col["label"]])))
    if not pubs:
        sys.exit(f"compare_runs.py: {path}: no publications")
    last = sorted(pubs[max(pubs)])
    xyz = np.array([p[2] for p in last], dtype=float)
    if np.all(xyz[:, 2] == 0):
        xyz = xyz[:, :2]
    return xyz, [p[3] for p in last], last[0][1]


def procrustes(a, b):
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 or nb == 0:
        return 1.0, float("inf")
    a1, b1 = a / na, b / nb
    u, s, vt = np.linalg.svd(b1.T @ a1)
    disparity = max(0.0, 1.0 - float(s.sum()) ** 2)
    aligned = float(s.sum()) * b1 @ (u @ vt)  # b onto a (unit size)
    rms_radius = 1.0 / np.sqrt(len(a))
    max_diff = float(np.max(np.linalg.norm(aligned - a1, axis=1))) / rms_radius
    return disparity, max_diff


def same_partition(la, lb):
    return all((la[i] == la[j]) == (lb[i] == lb[j]) for i in range(len(la)) for j in range(len(la)))


def compare_schemas(ref_path, other_path):
    a, la, na = read_schema(ref_path)
    b, lb, nb = read_schema(other_path)
    if a.shape != b.shape:
        sys.exit(f"compare_runs.py: {a.shape} positions in {ref_path}, {b.shape} in {other_path}")
    d, m = procrustes(a, b)
    return {"procrustes": f"{d:.5f}", "max_position_diff": f"{m:.4f}",
            "labels_equal": int(same_partition(la, lb)), "samples_reference": na, "samples_other": nb}


def main():
    args = sys.argv[1:]
    max_shift = 40
    if "--max-shift" in args:
        i = args.index("--max-shift")
        max_shift = int(args[i + 1])
        del args[i:i + 2]
    if len(args) != 3 or args[0] not in ("stream", "schema"):
        sys.exit(__doc__)
    out = compare_streams(args[1], args[2], max_shift) if args[0] == "stream" else compare_schemas(args[1], args[2])
    for k, v in out.items():
        print(f"{k}={v}")


if __name__ == "__main__":
    main()
