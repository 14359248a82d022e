#!/usr/bin/python3
"""Numpy baseline for the paper's batch evaluation (issue 2's reference numbers).

What: an independent numpy implementation of one batch evaluation of the Similarity
Extraction Module (paper section 2.2, eqs. 1-3 and 8), the code a user would write
instead of this library. At one reference instant t, for every unordered sensor pair
(i, j), i < j, and every lag d in [-T, T]:

    C_ij(d)    = covariance over s = t-w+1 .. t of x_i(s) and x_j(s - d),
                 each window's mean taken over that window (eq. 2)
    R_ij(d)    = C_ij(d) / sqrt(var of x_i's window ending at t
                                 * var of x_j's window ending at t - d)   (eq. 1)
    TDOA_ij    = argmax_d R_ij(d)                                        (eq. 3)
    peak_ij    = max_d R_ij(d)
    similarity = mean over the 2T + 1 lags of R_ij(d)                    (eq. 8)

A pair with a flat window (zero variance: its reference window, or any partner window)
has no estimate. The definitions follow tests/reference/batch_reference.hpp (t = u - T
for the newest sample u, codes centred on 2^(B-1)), computed here in float64. One
difference: an exact tie of R between lags goes to the most negative d (np.argmax's
first maximum), where the C++ picks the smallest |d|; on real codes such ties do not
occur, and --check compares the TDOAs only where the peak is unique.

How to run (Debian's python3-numpy; nothing to build):

    /usr/bin/python3 tools/numpy_baseline.py                  # the benchmark's shapes
    /usr/bin/python3 tools/numpy_baseline.py --shapes 12,60,90 64,60,90 --repeat 200
    /usr/bin/python3 tools/numpy_baseline.py --check          # forms against a loop

What it measures: the wall time (time.perf_counter) of one evaluation of all pairs from
a history of w + 2T + 16 samples of 12-bit codes, for each of several vectorised forms,
after warm-up; the forms' repeats are interleaved and the median and the minimum
reported. Per sample = per evaluation / 10 (one evaluation every K = 10 samples, as
dsp_bench's BM_BatchEveryTen counts it). The input imitates dsp_bench's: band-limited
Gaussian noise (two cascaded one-pole filters, pole 0.9) scaled to 2048 +- 700 and
clipped to 0..4095, sensor k seeing it 4k samples late.

The forms (all produce the same R; --check asserts it):
  gemm    one matrix product for all ordered pairs and lags: the reference windows
          (centred, scaled by 1/sd) times every partner window (scaled by 1/sd, copied
          from sliding_window_view in lag order); the i < j pairs picked afterwards.
          Window sums and squares (all forms) from cumulative sums.
  rows    one matrix-vector product per sensor i against the partner windows of
          j > i only (half the arithmetic of gemm, n - 1 BLAS calls).
  fft     cross-correlation of each reference window with each partner's history by
          rfft / irfft (length: the fastest 5-smooth length >= w + 2T, timed once per
          shape), i < j pairs only, the same normalisation.
  loop    the straightforward version (per pair, per lag, window sums from scratch):
          --check only.

One core: OPENBLAS_NUM_THREADS, OMP_NUM_THREADS, MKL_NUM_THREADS and
BLIS_NUM_THREADS are set to 1 before numpy is imported, so a threaded BLAS runs on one
thread (Debian's numpy on a machine with only libblas3 uses the single-threaded
reference BLAS anyway; the BLAS in use changes the gemm and rows forms' times, not the
fft form's: numpy's pocketfft is single-threaded).

Memory: glibc's malloc is told (mallopt) to keep freed memory, so that the
temporaries of one evaluation are not page-faulted in afresh at every call; see
keep_freed_memory. --default-malloc leaves glibc's defaults, for comparison.

Issue 2's reference numbers: "an independent numpy implementation, in its fastest form,
needs 0.27 ms per evaluation at n = 12, w = 60, T = 90 (27 us per sample at one
evaluation per 10 samples) and 7.1 ms at n = 64 (710 us per sample)".
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import ctypes  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from numpy.lib.stride_tricks import sliding_window_view  # noqa: E402

ADC_BITS = 12
MID = 1 << (ADC_BITS - 1)
EXTRA = 16  # history beyond w + 2T, as dsp_bench's BM_BatchEveryTen
K = 10  # samples per evaluation
DEFAULT_SHAPES = [(12, 60, 90), (12, 80, 200), (20, 80, 120), (32, 60, 90), (64, 60, 90)]


def keep_freed_memory():
    """glibc: serve numpy's large temporaries from a heap that is never trimmed.

    By default glibc maps arrays above its mmap threshold afresh and returns freed heap
    tops to the kernel, so each evaluation can page-fault in its temporaries again; in
    this sandbox a page fault costs about 8 us (on bare Linux well under 1 us), which
    would dominate the smaller shapes. Returns False when mallopt is unavailable."""
    try:
        libc = ctypes.CDLL(None)
        m_trim_threshold, m_top_pad, m_mmap_threshold = -1, -2, -3
        ok = libc.mallopt(m_mmap_threshold, 32 << 20)       # glibc's maximum on 64-bit
        ok &= libc.mallopt(m_trim_threshold, 1 << 30)
        ok &= libc.mallopt(m_top_pad, 64 << 20)
        return bool(ok)
    except (OSError, AttributeError):
        return False


# ---------------------------------------------------------------------------- input

def band_limited_codes(n, length, seed=1, pole=0.9, delay=4):
    """(n, length) int16 codes: sensor k sees one band-limited noise `delay`*k late."""
    rng = np.random.default_rng(seed)
    total = length + delay * n + 200
    g = rng.standard_normal(total)
    b = np.empty(total)
    sa = sb = 0.0
    for s in range(total):  # two cascaded one-pole low-pass filters
        sa = pole * sa + (1.0 - pole) * g[s]
        sb = pole * sb + (1.0 - pole) * sa
        b[s] = sb
    b = b[200:]
    b = (b - b.mean()) / b.std()
    codes = np.empty((n, length), dtype=np.int16)
    for k in range(n):
        # as dsp_bench's make_frames: sensor k at sample s sees base[s + delay*k]
        codes[k] = np.clip(np.rint(2048.0 + 700.0 * b[delay * k:delay * k + length]), 0, 4095)
    return codes


# ---------------------------------------------------------------------- common parts

def fastest_fft_length(M, rows):
    """The 5-smooth length >= M, up to the next power of two, whose irfft of `rows`
    rows is fastest here (timed once: pocketfft's speed depends on the factors)."""
    top = 1 << (M - 1).bit_length()
    sizes = [m for m in range(M, top + 1) if _smooth(m)]
    best = (float("inf"), top)
    for m in sizes:
        z = np.ones((rows, m // 2 + 1), dtype=complex)
        np.fft.irfft(z, m, axis=1)
        t0 = time.perf_counter()
        for _ in range(3):
            np.fft.irfft(z, m, axis=1)
        best = min(best, (time.perf_counter() - t0, m))
    return best[1]


def _smooth(m):
    for p in (2, 3, 5):
        while m % p == 0:
            m //= p
    return m == 1


class Plan:
    """Shape-dependent constants, computed once (not timed)."""

    def __init__(self, n, w, T):
        self.n, self.w, self.T = n, w, T
        self.L = 2 * T + 1
        self.M = w + 2 * T
        self.iu, self.ju = np.triu_indices(n, 1)
        self.nfft = fastest_fft_length(self.M, self.iu.size)
        # per sensor i, the first pair row of (i, i+1), ..., (i, n-1)
        self.row_start = np.concatenate(([0], np.cumsum(np.arange(n - 1, 0, -1))))


def window_stats(Y, w):
    """Window sums S and variance numerators V = w*Q - S^2 of every length-w window.

    Y: (n, M) centred codes (float64, exact integers). Returns (S, V), each (n, M-w+1),
    window q covering Y[:, q:q+w]; exact (integers below 2^53)."""
    n = Y.shape[0]
    c1 = np.zeros((n, Y.shape[1] + 1))
    c2 = np.zeros((n, Y.shape[1] + 1))
    np.cumsum(Y, axis=1, out=c1[:, 1:])
    np.cumsum(Y * Y, axis=1, out=c2[:, 1:])
    S = c1[:, w:] - c1[:, :-w]
    Q = c2[:, w:] - c2[:, :-w]
    return S, w * Q - S * S


def prepare(plan, codes):
    """Centred history Y (n, w + 2T); inv (n, 2T + 1): 1/sqrt(V) of the partner window
    at lag d in column d + T (0 where flat); A (n, w): reference windows, centred and
    scaled by w/sqrt(V_i); ok_i, ok_j: reference window / every partner window not flat."""
    w, T = plan.w, plan.T
    Y = codes[:, -plan.M:].astype(np.float64) - MID          # x(u-M+1 .. u)
    S, V = window_stats(Y, w)                                 # windows q = 0 .. 2T
    # reference window ends at t = u - T: q = T.  Partner at lag d ends at t - d: q = T - d.
    ok_i = V[:, T] > 0
    ok_j = np.all(V > 0, axis=1)
    inv = np.where(V > 0, 1.0 / np.sqrt(np.where(V > 0, V, 1.0)), 0.0)
    # R = (w*P - S_i S_j) / sqrt(V_i V_j) = sum_m (x_i - mean_i)[m] * x_j[m] * w / sqrt(..)
    A = (Y[:, T:T + w] - S[:, T:T + 1] / w) * (w * inv[:, T:T + 1])
    return Y, inv[:, ::-1], A, ok_i, ok_j


def finish(plan, R, ok_i, ok_j):
    """R: (pairs, 2T + 1), column d + T. Returns tdoa, peak, similarity, valid."""
    valid = ok_i[plan.iu] & ok_j[plan.ju]
    k = np.argmax(R, axis=1)
    peak = R.max(axis=1)
    sim = R.mean(axis=1)
    tdoa = np.where(valid, k - plan.T, 0)
    peak = np.where(valid, peak, 0.0)
    sim = np.where(valid, sim, 0.0)
    return tdoa, peak, sim, valid


# ----------------------------------------------------------------------------- forms

def eval_gemm(plan, codes, want_r=False):
    Y, inv, A, ok_i, ok_j = prepare(plan, codes)
    n, w, L = plan.n, plan.w, plan.L
    Wv = sliding_window_view(Y, w, axis=1)[:, ::-1, :]        # (n, L, w) view, lag order
    B = Wv * inv[:, :, None]                                  # scaled by 1/sd: one copy
    full = A @ B.reshape(n * L, w).T                          # (n, n*L)
    R = full.reshape(n, n, L)[plan.iu, plan.ju]               # (pairs, L)
    out = finish(plan, R, ok_i, ok_j)
    return out + (R,) if want_r else out


def eval_rows(plan, codes, want_r=False):
    Y, inv, A, ok_i, ok_j = prepare(plan, codes)
    n, w, L = plan.n, plan.w, plan.L
    Wv = sliding_window_view(Y, w, axis=1)[:, ::-1, :]
    B = (Wv * inv[:, :, None]).reshape(n * L, w)
    R = np.empty((plan.iu.size, L))
    flat = R.reshape(-1)
    for i in range(n - 1):
        r0 = plan.row_start[i] * L
        np.dot(B[(i + 1) * L:], A[i], out=flat[r0:r0 + (n - 1 - i) * L])
    out = finish(plan, R, ok_i, ok_j)
    return out + (R,) if want_r else out


def eval_fft(plan, codes, want_r=False):
    Y, inv, A, ok_i, ok_j = prepare(plan, codes)
    nf, T = plan.nfft, plan.T
    Fa = np.conj(np.fft.rfft(A, nf, axis=1))                  # (n, nf/2 + 1)
    Fy = np.fft.rfft(Y, nf, axis=1)
    # P[q] = sum_m A_i[m] Y_j[q+m], q = 0..2T: no wrap-around since q+m <= M-1 < nf
    P = np.fft.irfft(Fa[plan.iu] * Fy[plan.ju], nf, axis=1)   # (pairs, nf)
    R = P[:, 2 * T::-1] * inv[plan.ju]                        # q = T - d: reversed
    out = finish(plan, R, ok_i, ok_j)
    return out + (R,) if want_r else out


def eval_loop(plan, codes):
    """Straightforward: per pair, per lag, every window's sums from scratch (exact ints)."""
    w, T = plan.w, plan.T
    x = codes.astype(np.int64) - MID
    u = x.shape[1] - 1
    t = u - T
    P = plan.iu.size
    R = np.zeros((P, plan.L))
    tdoa = np.zeros(P, dtype=np.int64)
    peak = np.zeros(P)
    sim = np.zeros(P)
    valid = np.zeros(P, dtype=bool)
    for p, (i, j) in enumerate(zip(plan.iu, plan.ju)):
        xi = x[i, t - w + 1:t + 1]
        vi = w * int(np.dot(xi, xi)) - int(xi.sum()) ** 2
        if vi <= 0:
            continue
        r = np.empty(plan.L)
        ok = True
        for d in range(-T, T + 1):
            xj = x[j, t - d - w + 1:t - d + 1]
            vj = w * int(np.dot(xj, xj)) - int(xj.sum()) ** 2
            if vj <= 0:
                ok = False
                break
            num = w * int(np.dot(xi, xj)) - int(xi.sum()) * int(xj.sum())
            r[d + T] = num / np.sqrt(float(vi) * float(vj))
        if not ok:
            continue
        valid[p] = True
        R[p] = r
        best_d = 0
        for a in range(1, T + 1):
            for d in (-a, a):
                if r[d + T] > r[best_d + T]:
                    best_d = d
        tdoa[p] = best_d
        peak[p] = r[best_d + T]
        sim[p] = r.mean()
    return tdoa, peak, sim, valid, R


FORMS = {"gemm": eval_gemm, "rows": eval_rows, "fft": eval_fft}


# ----------------------------------------------------------------------------- check

def check():
    rng = np.random.default_rng(7)
    cases = []
    for n, w, T in [(5, 20, 15), (7, 13, 9), (4, 30, 1), (6, 8, 0)]:
        M = w + 2 * T + EXTRA
        cases.append(("band-limited", n, w, T, band_limited_codes(n, M, seed=n * 100 + w)))
        c = rng.integers(0, 4096, size=(n, M)).astype(np.int16)
        cases.append(("uniform", n, w, T, c))
        c = band_limited_codes(n, M, seed=3).copy()
        c[1, :] = 1234                                        # flat sensor
        if n > 3 and T >= 2:
            c[3, -(T + 2 + w):-(T + 2)] = 77                  # flat only as partner at d = 2
        cases.append(("flat windows", n, w, T, c))
    for name, n, w, T, c in cases:
        plan = Plan(n, w, T)
        ref = eval_loop(plan, c)
        rt, rp, rs, rv, rR = ref
        # pairs whose peak is unique by a clear margin: the argmax must agree exactly
        srt = np.sort(rR, axis=1)
        unique = rv & ((srt[:, -1] - srt[:, -2] > 1e-9) if plan.L > 1 else True)
        for form, fn in FORMS.items():
            ft, fp, fs, fv, fR = fn(plan, c, want_r=True)
            assert np.array_equal(fv, rv), (name, form, "validity")
            assert np.allclose(fR[rv], rR[rv], rtol=1e-9, atol=1e-12), (name, form, "R")
            assert np.array_equal(ft[unique], rt[unique]), (name, form, "tdoa")
            assert np.allclose(fp, rp, rtol=1e-9, atol=1e-12), (name, form, "peak")
            assert np.allclose(fs, rs, rtol=1e-9, atol=1e-12), (name, form, "similarity")
            assert np.all(ft[~rv] == 0) and np.all(fp[~rv] == 0), (name, form, "invalid")
        print(f"check ok: {name:13s} n={n} w={w} T={T}: {int(rv.sum())}/{rv.size} pairs valid, "
              f"{int(unique.sum())} unique peaks; forms {', '.join(FORMS)} agree with the loop")


# ------------------------------------------------------------------------------ time

def time_shape(plan, repeat):
    n, w, T = plan.n, plan.w, plan.T
    codes = band_limited_codes(n, w + 2 * T + EXTRA)
    results = {f: fn(plan, codes) for f, fn in FORMS.items()}
    base = results["gemm"]
    for f, r in results.items():  # the forms agree on the timed input too
        assert np.array_equal(r[3], base[3]) and np.allclose(r[1], base[1]), f
        assert np.mean(r[0] == base[0]) > 0.99, f
    for _ in range(3):
        for fn in FORMS.values():
            fn(plan, codes)
    times = {f: [] for f in FORMS}
    for _ in range(repeat):  # interleaved, so drift hits every form alike
        for f, fn in FORMS.items():
            t0 = time.perf_counter()
            fn(plan, codes)
            times[f].append(time.perf_counter() - t0)
    return {f: (float(np.median(v)), float(np.min(v))) for f, v in times.items()}


def parse_shape(s):
    try:
        n, w, T = (int(v) for v in s.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"shape {s!r} is not n,w,T")
    if n < 2 or w < 2 or T < 0:
        raise argparse.ArgumentTypeError(f"shape {s!r}: need n >= 2, w >= 2, T >= 0")
    return n, w, T


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--shapes", nargs="+", type=parse_shape, default=DEFAULT_SHAPES,
                    metavar="n,w,T", help="default: 12,60,90 12,80,200 20,80,120 32,60,90 64,60,90")
    ap.add_argument("--repeat", type=int, default=0,
                    help="timed evaluations per form and shape (default: about 2 s per shape, 15..1000)")
    ap.add_argument("--check", action="store_true", help="assert the forms agree with a loop version")
    ap.add_argument("--dsp-bench", metavar="PATH",
                    help="also run this dsp_bench binary (BM_Incremental, the paper's method, "
                         "without and with the window cache, medians of 3) on the same shapes "
                         "and print both side by side, with the ratios")
    ap.add_argument("--default-malloc", action="store_true",
                    help="leave glibc's malloc thresholds alone (temporaries may page-fault every call)")
    args = ap.parse_args()
    tuned = False if args.default_malloc else keep_freed_memory()

    if args.check:
        check()
        return 0

    print(f"numpy {np.__version__}, python {sys.version.split()[0]}, one thread "
          f"(OPENBLAS/OMP/MKL/BLIS_NUM_THREADS=1), malloc {'tuned' if tuned else 'default'}; "
          f"one evaluation = all pairs, all lags; per sample = /{K}")
    print(f"{'n':>3} {'w':>4} {'T':>4} {'pairs':>5} {'reps':>5}  "
          + "  ".join(f"{f + ' ms med/min':>17}" for f in FORMS)
          + f"  {'nfft':>4}  {'best':>5} {'ms/eval':>8} {'us/sample':>10}")
    numpy_us = {}
    for n, w, T in args.shapes:
        plan = Plan(n, w, T)
        repeat = args.repeat
        if repeat <= 0:
            codes = band_limited_codes(n, w + 2 * T + EXTRA)
            t0 = time.perf_counter()
            for fn in FORMS.values():
                fn(plan, codes)
            one = time.perf_counter() - t0
            repeat = int(min(1000, max(15, 2.0 / max(one, 1e-6))))
        res = time_shape(plan, repeat)
        best = min(res, key=lambda f: res[f][0])
        med = res[best][0] * 1e3
        cells = "  ".join(f"{m * 1e3:8.3f}/{mn * 1e3:8.3f}" for m, mn in res.values())
        print(f"{n:3d} {w:4d} {T:4d} {n * (n - 1) // 2:5d} {repeat:5d}  {cells}  "
              f"{plan.nfft:4d}  {best:>5} {med:8.3f} {med * 1e3 / K:10.1f}", flush=True)
        numpy_us[(n, w, T)] = med * 1e3 / K
    if args.dsp_bench:
        side_by_side(args.dsp_bench, numpy_us)
    return 0


# dsp_bench's shapes (tests/bench/dsp_bench.cpp, kShapes), by index: keep the two in step.
BENCH_SHAPES = [(12, 60, 90), (12, 80, 200), (20, 80, 120), (32, 60, 90), (64, 60, 90)]
# The issue's reference (issue 2): numpy at n = 12 and n = 64, and the goals' ratios.
ISSUE_US = {(12, 60, 90): (27.0, 50), (64, 60, 90): (710.0, 30)}


def side_by_side(binary, numpy_us):
    """Runs dsp_bench on the shapes it has and prints C++ against numpy, per sample."""
    import json
    import subprocess
    index = {s: k for k, s in enumerate(BENCH_SHAPES) if s in numpy_us}
    if not index:
        print("dsp_bench: none of these shapes is one of its own; nothing to compare")
        return
    pattern = "BM_Incremental/(" + "|".join(str(k) for k in sorted(index.values())) + ")/[01]/0$"
    import tempfile
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        run = subprocess.run([binary, f"--benchmark_filter={pattern}", "--benchmark_repetitions=3",
                              "--benchmark_report_aggregates_only=true",
                              f"--benchmark_out={out.name}", "--benchmark_out_format=json"],
                             capture_output=True, text=True)
        if run.returncode != 0:
            sys.exit(f"{binary} failed (exit {run.returncode}):\n{run.stderr}")
        with open(out.name) as f:
            report = json.load(f)
    medians = {}
    for b in report["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        _, shape, cache, _ = b["run_name"].split("/")
        scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3}[b["time_unit"]]
        medians[(int(shape), int(cache))] = b["cpu_time"] * scale
    print(f"\nside by side, microseconds per sample (C++: {binary}, CPU time, medians of 3;"
          " ratio = numpy / C++)")
    print(f"{'n':>3} {'w':>4} {'T':>4}  {'numpy':>8}  {'paper':>7} {'ratio':>6}  "
          f"{'+cache':>7} {'ratio':>6}   issue: numpy, goal")
    for shape, k in sorted(index.items(), key=lambda kv: kv[1]):
        n, w, T = shape
        ref = numpy_us[shape]
        paper, cached = medians.get((k, 0)), medians.get((k, 1))
        issue = ISSUE_US.get(shape)
        note = f"{issue[0]:7.1f}, {issue[1]}x: <= {issue[0] / issue[1]:.2f} us" if issue else ""
        cells = "  ".join(f"{v:7.3f} {ref / v:5.1f}x" if v else f"{'-':>7} {'-':>6}"
                          for v in (paper, cached))
        print(f"{n:3d} {w:4d} {T:4d}  {ref:8.2f}  {cells}   {note}")


if __name__ == "__main__":
    sys.exit(main())
