#!/usr/bin/python3
"""Figures like the paper's, from the CSV files `bodyschema run --out DIR` writes.

    python3 tools/figures.py OUT     # OUT holds ia_avoid/, ia_rotate/, ... from tools/run.sh

Writes OUT/fig5_positions_ia_avoid.png, fig6_error_ia.png, fig7_error_ib.png,
fig8_positions_ib.png, fig10_clusters_ii.png, fig11_similarity_ii.png and
fig11_similarity_ii_paper.png; any figure
whose inputs are missing is skipped with a message saying which file was missing.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def column(rows, key):
    out = []
    for r in rows:
        v = r.get(key, "")
        out.append(float(v) if v not in ("", None) else float("nan"))
    return out


def matrix(path):
    with open(path, newline="") as f:
        return [[float(v) for v in row] for row in csv.reader(f) if row]


def snapshot_files(folder, prefix):
    found = []
    for name in os.listdir(folder):
        if name.startswith(prefix) and name.endswith(".csv") and name[len(prefix):-4].isdigit():
            found.append((int(name[len(prefix):-4]), os.path.join(folder, name)))
    return sorted(found)


def pick(snapshots, wanted):
    """The snapshot at or after each wanted step (the last one for None)."""
    chosen = []
    for w in wanted:
        cands = [s for s in snapshots if w is None or s[0] >= w]
        if cands:
            s = cands[-1] if w is None else cands[0]
            if s not in chosen:
                chosen.append(s)
    return chosen


def skip(what, path):
    print(f"figures.py: {what} skipped: {path} not found")


def fig_positions(folder, out_png, wanted, title, dims):
    snaps = snapshot_files(folder, "positions_") if os.path.isdir(folder) else []
    if not snaps:
        skip(title, os.path.join(folder, "positions_*.csv"))
        return
    chosen = pick(snaps, wanted)
    fig = plt.figure(figsize=(4.2 * len(chosen), 4.2))
    for k, (step, path) in enumerate(chosen):
        rows = read_rows(path)
        if dims == 3:
            ax = fig.add_subplot(1, len(chosen), k + 1, projection="3d")
        else:
            ax = fig.add_subplot(1, len(chosen), k + 1)
        axes = "xyz"[:dims]
        true = [column(rows, f"true_{a}_m") for a in axes]
        est = [column(rows, f"aligned_{a}_m") for a in axes]
        if dims == 3:
            ax.scatter(*true, marker="o", facecolors="none", edgecolors="k", label="actual")
            ax.scatter(*est, marker="x", c="r", label="estimated")
        else:
            ax.scatter(*true, marker="o", facecolors="none", edgecolors="k", s=60, label="actual")
            ax.scatter(*est, marker="x", c="r", s=50, label="estimated")
            ax.set_aspect("equal")
        ax.set_title(f"{step} steps")
        if k == 0:
            ax.legend(loc="lower left", fontsize=8)
    fig.suptitle(title + " (estimate aligned to the truth by rotation, reflection and scale)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    print("figures.py: wrote", out_png)


def fig_errors(out, scenarios, out_png, title):
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    styles = ["-", ":", "--"]
    drawn = False
    for k, (name, label) in enumerate(scenarios):
        path = os.path.join(out, name, "errors.csv")
        if not os.path.exists(path):
            skip(f"{title}: {label}", path)
            continue
        rows = read_rows(path)
        steps = column(rows, "step")
        axes[0].plot(steps, column(rows, "relative_error_mirror"), styles[k % 3], label=label)
        axes[1].plot(steps, column(rows, "procrustes_error"), styles[k % 3], label=label)
        drawn = True
    if not drawn:
        plt.close(fig)
        return
    # The first maps (a few hundred steps) can have e_r of several: sensor 0, by which
    # eq. 11 normalises, may sit near the centroid. Clip so the curves stay readable.
    axes[0].set_ylim(top=min(axes[0].get_ylim()[1], 1.5))
    axes[0].set_title("relative error e_r (eq. 11, mirror allowed)")
    axes[1].set_title("Procrustes error")
    for ax in axes:
        ax.set_xlabel("steps")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    print("figures.py: wrote", out_png)


def fig_clusters(folder, out_png, paper_folder=None):
    path = os.path.join(folder, "errors.csv")
    if not os.path.exists(path):
        skip("Fig. 10", path)
        return
    rows = read_rows(path)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(column(rows, "step"), column(rows, "clusters"), "-", label="ours (smoothed curve, null threshold)")
    paper = os.path.join(paper_folder, "errors.csv") if paper_folder else None
    if paper and os.path.exists(paper):
        p = read_rows(paper)
        ax.plot(column(p, "step"), column(p, "clusters"), "-", alpha=0.6, label="paper's eq. 8, epsilon 0.1")
    truth = os.path.join(folder, "true_clusters.csv")
    if os.path.exists(truth):
        t = read_rows(truth)
        ax.plot(column(t, "step"), column(t, "clusters"), "--", label="theoretical")
    ax.set_xlabel("steps")
    ax.set_ylabel("number of clusters")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Experiment II: number of clusters")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    print("figures.py: wrote", out_png)


def fig_similarity(folder, out_png, wanted, what="ours: peak of the smoothed curve"):
    snaps = snapshot_files(folder, "similarity_") if os.path.isdir(folder) else []
    if not snaps:
        skip("Fig. 11", os.path.join(folder, "similarity_*.csv"))
        return
    chosen = pick(snaps, wanted)
    fig, axes = plt.subplots(1, len(chosen), figsize=(4.2 * len(chosen), 4))
    if len(chosen) == 1:
        axes = [axes]
    for ax, (step, path) in zip(axes, chosen):
        m = matrix(path)
        n = len(m)
        im = ax.imshow(m, vmin=-0.2, vmax=1.0, cmap="viridis")
        ax.axhline(n / 2 - 0.5, color="w", ls=":")
        ax.axvline(n / 2 - 0.5, color="w", ls=":")
        ax.set_title(f"{step} steps")
    fig.colorbar(im, ax=axes, shrink=0.8)
    fig.suptitle(f"Experiment II: similarity matrix R-hat ({what}); dotted: K1 | K2")
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    print("figures.py: wrote", out_png)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    out = sys.argv[1]
    fig_positions(os.path.join(out, "ia_avoid"), os.path.join(out, "fig5_positions_ia_avoid.png"),
                  [0, 2000, None], "Fig. 5: I-a (c)", 2)
    fig_errors(out, [("ia_rotate", "(a) rotate"), ("ia_random", "(b) random"), ("ia_avoid", "(c) avoid")],
               os.path.join(out, "fig6_error_ia.png"), "Fig. 6: Experiment I-a")
    fig_errors(out, [("ib_walk", "(d) walk")], os.path.join(out, "fig7_error_ib.png"), "Fig. 7: Experiment I-b")
    fig_positions(os.path.join(out, "ib_walk"), os.path.join(out, "fig8_positions_ib.png"),
                  [0, 5000, None], "Fig. 8: I-b (d)", 3)
    fig_clusters(os.path.join(out, "ii_two_robots"), os.path.join(out, "fig10_clusters_ii.png"),
                 os.path.join(out, "ii_two_robots_paper"))
    fig_similarity(os.path.join(out, "ii_two_robots"), os.path.join(out, "fig11_similarity_ii.png"),
                   [45000, 95000, 145000])
    fig_similarity(os.path.join(out, "ii_two_robots_paper"),
                   os.path.join(out, "fig11_similarity_ii_paper.png"), [45000, 95000, 145000],
                   "the paper's eq. 8 mean, eq. 9")
    return 0


if __name__ == "__main__":
    sys.exit(main())
