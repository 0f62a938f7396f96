#!/usr/bin/python3
"""Draws a study's figures from what `tessera study` wrote into DIR.

    launch/studies/plot.py DIR

DIR/study.json carries the study's "plot" object: {"figures": [FIGURE, ...]}, each FIGURE one
PNG written into DIR:

  {"file": "breakdown.png", "kind": "breakdown", "x": "workers"}
      stacked bars of the components of the frame (medians, ms), one bar a point, frames/s above
  {"file": "fps.png", "kind": "line", "x": "strips", "y": ["fps"], "series": "balance", "logx": true}
      a line per value of `series`, error bars from the smallest to the largest run
  {"file": "speedup.png", "kind": "speedup"}
      frames/s against 1 worker, beside what the cores allow and the ideal
  {"file": "frames.png", "kind": "frames", "y": "fps", "series": "balancing"}
      frame by frame (the first repeat of every point), from DIR/runs/pPPP-r0.csv
  {"file": "bars.png", "kind": "bars", "y": "fps", "label": ["lod", "balancing"]}
      one bar a point, labelled by its settings

Columns are those of results.csv (settings, and each measurement with _min and _max). Run by
/usr/bin/python3, which sees Debian's python3-matplotlib (launch/setup installs it).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

COMPONENTS = [
    ("lod_ms", "LOD selection"), ("balance_ms", "load balancing"), ("out_of_core_ms", "out-of-core"),
    ("reform_ms", "mesh reformation"), ("raster_ms", "rasterisation"), ("exchange_ms", "frame exchange"),
    ("sync_ms", "synchronisation"), ("display_ms", "display"),
]
LABELS = {
    "fps": "frames/s", "frame_ms": "ms a frame", "balancer_share": "balancer's share of the frame (%)",
    "balance_mean": "triangles, max/mean over workers", "triangle_spread": "triangles, most - fewest of a worker",
    "speedup": "speed-up against 1 worker", "strips": "stripNum", "budget": "N (million triangles)", "workers": "workers",
    "screen": "screen", "balance": "balancing", "sync_ms": "synchronisation, ms a frame",
    "max_error_px": "largest projected error (px)",
}


SCALE = {"balancer_share": 100.0}  # shares drawn as percentages


def fail(message):
    print(f"plot.py: error: {message}", file=sys.stderr)
    sys.exit(2)


def number(text):
    try:
        return float(text)
    except ValueError:
        return None


def budget_value(text):
    units = {"K": 1e3, "M": 1e6, "G": 1e9}
    if text and text[-1] in units:
        return float(text[:-1]) * units[text[-1]]
    return number(text)


def x_value(row, key):
    if key == "budget":
        return budget_value(row[key]) / 1e6
    if key == "screen":
        w, h = row[key].split("x")
        return float(w) * float(h) / 1e6
    return number(row[key])


def label_of(row, keys):
    parts = []
    for k in keys:
        v = row[k]
        if k in ("lod", "balancing"):
            parts.append(f"{'LOD' if k == 'lod' else 'balancing'} {'on' if v == '1' else 'off'}")
        else:
            parts.append(f"{k} {v}")
    return ", ".join(parts)


def ok_rows(rows):
    return [r for r in rows if r["status"] == "ok"]


def figure_breakdown(rows, fig, title):
    rows = ok_rows(rows)
    x = fig.get("x", "workers")
    labels = [label_of(r, [x] if isinstance(x, str) else x) for r in rows]
    plt.figure(figsize=(max(6, 1.1 * len(rows) + 3), 4.5))
    bottom = [0.0] * len(rows)
    for key, name in COMPONENTS:
        values = [float(r[key]) for r in rows]
        plt.bar(range(len(rows)), values, bottom=bottom, label=name)
        bottom = [b + v for b, v in zip(bottom, values)]
    for i, r in enumerate(rows):
        plt.text(i, bottom[i], f"{float(r['fps']):.2f} fps", ha="center", va="bottom", fontsize=8)
    plt.xticks(range(len(rows)), labels, rotation=20 if len(rows) > 4 else 0, fontsize=8)
    plt.ylabel("ms a frame (mean over the workers)")
    plt.title(title)
    plt.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    plt.tight_layout()


def figure_line(rows, fig, title):
    rows = ok_rows(rows)
    x = fig["x"]
    ys = fig.get("y", ["fps"])
    ys = [ys] if isinstance(ys, str) else ys
    series = fig.get("series")
    plt.figure(figsize=(7, 4.5))
    axes = [plt.gca()]
    if len(ys) > 1:
        axes.append(axes[0].twinx())
    styles = ["-o", "--s", ":^", "-.d", "-v"]
    for yi, y in enumerate(ys):
        groups = {}
        for r in rows:
            groups.setdefault(r[series] if series else "", []).append(r)
        for gi, (name, group) in enumerate(sorted(groups.items())):
            group.sort(key=lambda r: x_value(r, x))
            xs = [x_value(r, x) for r in group]
            k = SCALE.get(y, 1.0)
            mid = [k * float(r[y]) for r in group]
            low = [m - k * float(r[f"{y}_min"]) for m, r in zip(mid, group)]
            high = [k * float(r[f"{y}_max"]) - m for m, r in zip(mid, group)]
            label = f"{LABELS.get(y, y)}" + (f", {series} {name}" if series else "")
            axes[yi].errorbar(xs, mid, yerr=[low, high], fmt=styles[(gi + yi) % len(styles)], capsize=3, label=label,
                              color=f"C{gi + 3 * yi}")
        axes[yi].set_ylabel(LABELS.get(y, y))
    if fig.get("logx"):
        axes[0].set_xscale("log", base=2)
        axes[0].xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    axes[0].set_xlabel(LABELS.get(x, x) + (" (megapixels)" if x == "screen" else ""))
    handles = []
    for a in axes:
        h, _ = a.get_legend_handles_labels()
        handles += h
    axes[0].legend(handles=handles, fontsize=8)
    plt.title(title)
    plt.tight_layout()


def figure_speedup(rows, fig, title):
    rows = [r for r in ok_rows(rows) if float(r["speedup"]) > 0]
    series = fig.get("series")
    groups = {}
    for r in rows:
        groups.setdefault(r[series] if series else "", []).append(r)
    plt.figure(figsize=(6, 4.5))
    most = 1
    for gi, (name, group) in enumerate(sorted(groups.items())):
        group.sort(key=lambda r: int(r["workers"]))
        ks = [int(r["workers"]) for r in group]
        most = max(most, max(ks))
        plt.plot(ks, [float(r["speedup"]) for r in group], "-o", label="measured" + (f", {series} {name}" if series else ""),
                 color=f"C{gi}")
        if gi == 0:
            plt.plot(ks, [int(r["core_bound"]) for r in group], "--", color="grey", label="what the cores allow")
    plt.plot([1, most], [1, most], ":", color="black", label="ideal (one core a worker)")
    plt.xlabel("workers")
    plt.ylabel(LABELS["speedup"])
    plt.xticks(range(1, most + 1))
    plt.legend(fontsize=8)
    plt.title(title)
    plt.tight_layout()


def figure_frames(rows, fig, title, directory):
    y = fig.get("y", "fps")
    series = fig.get("series")
    plt.figure(figsize=(9, 4.5))
    for gi, r in enumerate(rows):
        path = os.path.join(directory, "runs", f"p{int(r['point']):03}-r0.csv")
        if not os.path.exists(path):
            continue
        per_frame = {}
        with open(path) as f:
            for line in csv.DictReader(f):
                per_frame.setdefault(int(line["frame"]), []).append(line)
        frames = sorted(per_frame)
        if y == "fps":
            values = [1000.0 / max(1e-6, float(per_frame[k][0]["frame_ms"])) for k in frames]
        elif y == "balance":
            values = []
            for k in frames:
                t = [float(w["triangles"]) for w in per_frame[k]]
                values.append(max(t) / (sum(t) / len(t)) if sum(t) > 0 else 1.0)
        else:
            values = [max(float(w[y]) for w in per_frame[k]) for k in frames]
        label = label_of(r, [series]) if series else f"point {r['point']}"
        plt.plot(frames, values, linewidth=0.8, label=label, color=f"C{gi}")
    plt.xlabel("frame")
    plt.ylabel({"fps": "frames/s", "balance": "triangles, max/mean over workers"}.get(y, y))
    plt.legend(fontsize=8)
    plt.title(title)
    plt.tight_layout()


def figure_bars(rows, fig, title):
    rows = ok_rows(rows)
    y = fig.get("y", "fps")
    keys = fig.get("label", ["point"])
    labels = [label_of(r, keys) for r in rows]
    mid = [float(r[y]) for r in rows]
    low = [m - float(r[f"{y}_min"]) for m, r in zip(mid, rows)]
    high = [float(r[f"{y}_max"]) - m for m, r in zip(mid, rows)]
    plt.figure(figsize=(max(6, 1.4 * len(rows) + 2), 4.5))
    plt.bar(range(len(rows)), mid, yerr=[low, high], capsize=4, color=[f"C{i}" for i in range(len(rows))])
    for i, m in enumerate(mid):
        plt.text(i, m + high[i], f"{m:.2f}", ha="center", va="bottom", fontsize=8)
    plt.xticks(range(len(rows)), labels, fontsize=8, rotation=15 if len(rows) > 4 else 0)
    plt.ylabel(LABELS.get(y, y))
    plt.title(title)
    plt.tight_layout()


def main():
    if len(sys.argv) != 2:
        fail("usage: plot.py DIR (a directory `tessera study` wrote)")
    directory = sys.argv[1]
    try:
        with open(os.path.join(directory, "study.json")) as f:
            study = json.load(f)
        with open(os.path.join(directory, "results.csv")) as f:
            rows = list(csv.DictReader(f))
    except (OSError, ValueError) as e:
        fail(f"{directory}: {e}")
    figures = study.get("plot", {}).get("figures", [])
    if not isinstance(figures, list):
        fail(f"{directory}/study.json: plot.figures must be a list")
    kinds = {"breakdown": figure_breakdown, "line": figure_line, "speedup": figure_speedup, "bars": figure_bars}
    for fig in figures:
        kind, name = fig.get("kind"), fig.get("file")
        if not name or "/" in name or not name.endswith(".png"):
            fail(f"{directory}/study.json: a figure needs a \"file\" NAME.png, got {name!r}")
        title = fig.get("title", study["name"]) + (" (quick version)" if study.get("quick") else "")
        try:
            if kind == "frames":
                figure_frames(rows, fig, title, directory)
            elif kind in kinds:
                kinds[kind](rows, fig, title)
            else:
                fail(f"{directory}/study.json: figure {name}: unknown kind {kind!r}")
        except KeyError as e:
            fail(f"{directory}/study.json: figure {name}: no column {e} in results.csv")
        plt.savefig(os.path.join(directory, name), dpi=110)
        plt.close()
        print(f"wrote {os.path.join(directory, name)}")


if __name__ == "__main__":
    main()
