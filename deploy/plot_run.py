#!/usr/bin/python3
"""Plot a run folder of the distributed SPRR stack (DESIGN.md section 8).

Usage: deploy/plot_run.py RUN_DIR [--out DIR]

Reads the CSV logs and summary.json that a run leaves in RUN_DIR and writes into
RUN_DIR/plots/ (or DIR):

  capture_distance.png    the referee's capture distance over mission time, with r_c dashed
  obstacle_clearance.png  every drone's obstacle clearance and the referee's minimum over
                          mission time, with r_s dashed
  pursuer_separation.png  the referee's minimum pursuer separation over mission time, with
                          2 r_s dashed
  trajectories_top.png    x-y top view: the map's points as light grey dots, every drone's
                          path (pursuers in blues, the evader in red; o at its start, x at
                          its end) and the outline of the world box Q

Inputs (comma-separated, one header row naming the columns; column order does not matter and
extra columns are ignored; units SI; t_s is mission time in seconds):

  referee.csv      t_s, capture_distance_m, min_pursuer_separation_m,
                   min_obstacle_clearance_m, evader_volume_m3, rejected_messages
  drone_<id>.csv   t_s, id, role, x, y, z, vx, vy, vz, ax, ay, az, qw, qx, qy, qz, health,
                   goal_x, goal_y, goal_z, region_volume_m3, clearance_m
                   (role is the word "pursuer" or "evader", health a word such as "flying")
  map_points.csv   x, y, z: a subsample of the map's points (optional: no map is drawn)
  summary.json     uses r_capture_m, r_safe_m and world {"min_m": [x, y, z],
                   "max_m": [x, y, z]}; other keys are ignored (optional: no limit lines,
                   no outline of Q)

The plots read t_s, capture_distance_m, min_pursuer_separation_m and min_obstacle_clearance_m
of referee.csv, t_s, role, x, y and clearance_m of each drone CSV, and x, y of map_points.csv;
a file without one of the columns it needs is ignored with a warning. A drone's id is the
<id> of its file name, its role that of its first row.

A process that was killed may leave a file empty or cut mid-row. Rows that cannot be read (too
few fields, a field that is not a number) are skipped with one warning per file on stderr, and
every plot that can be drawn is still written. Exit status: 0, or 2 if RUN_DIR does not exist.

The interpreter is Debian's /usr/bin/python3 on purpose: its python3-matplotlib is the one the
install scripts put in place, whatever python3 a pyenv or virtualenv puts first on PATH.
"""

import argparse
import csv
import json
import math
import os
import re
import sys

try:
    import matplotlib
except ImportError:
    sys.exit(f"plot_run: matplotlib is not installed for {sys.executable} "
             "(Debian: apt install python3-matplotlib)")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

EXIT_NO_RUN_DIR = 2
FIGURE_SIZE_IN = (8.0, 4.5)
TOP_VIEW_SIZE_IN = (8.0, 8.0)
DPI = 120
MAP_POINT_SIZE_PT2 = 2.0
MAP_GREY = "0.75"
MAX_MAP_POINTS = 60000  # beyond this the top view thins the map evenly
# Only the columns the plots use are required; the others of each format may be absent.
REFEREE_COLUMNS = ("t_s", "capture_distance_m", "min_pursuer_separation_m",
                   "min_obstacle_clearance_m")
DRONE_NUMERIC_COLUMNS = ("t_s", "x", "y", "clearance_m")
DRONE_TEXT_COLUMNS = ("role",)
MAP_COLUMNS = ("x", "y")
DRONE_FILE = re.compile(r"^drone_(\d+)\.csv$")


def warn(message):
    print(f"plot_run: {message}", file=sys.stderr)


def read_csv(path, numeric, text=()):
    """Reads the named columns of a CSV file with a header row.

    Returns a dict column -> list (floats for numeric, str for text), all of one length, or None
    if the file is absent, has no header, or lacks a needed column. Rows that cannot be read are
    skipped, with one warning for the file.
    """
    if not os.path.isfile(path):
        return None
    name = os.path.basename(path)
    columns = {c: [] for c in (*numeric, *text)}
    skipped = 0
    try:
        with open(path, newline="", encoding="utf-8", errors="replace") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                warn(f"{name}: empty file, nothing to plot from it")
                return None
            header = [h.strip() for h in header]
            missing = [c for c in columns if c not in header]
            if missing:
                warn(f"{name}: no column {', '.join(missing)}; file ignored")
                return None
            index = {c: header.index(c) for c in columns}
            for row in reader:
                if not row:
                    continue
                try:
                    if len(row) < len(header):
                        raise ValueError("short row")
                    values = {c: float(row[index[c]]) for c in numeric}
                    values.update({c: row[index[c]].strip() for c in text})
                except (ValueError, IndexError):
                    skipped += 1
                    continue
                for c, v in values.items():
                    columns[c].append(v)
    except (OSError, csv.Error) as e:
        warn(f"{name}: read stopped early ({e})")
    if skipped:
        warn(f"{name}: skipped {skipped} unreadable row(s)")
    return columns


def read_summary(path):
    """The limits plotted from summary.json: r_capture_m, r_safe_m and the world box (each may
    be None)."""
    limits = {"r_capture_m": None, "r_safe_m": None, "world": None}
    if not os.path.isfile(path):
        return limits
    try:
        with open(path, encoding="utf-8") as f:
            summary = json.load(f)
    except (OSError, ValueError) as e:
        warn(f"summary.json: unreadable ({e}); no limit lines")
        return limits
    if not isinstance(summary, dict):
        warn("summary.json: not an object; no limit lines")
        return limits
    for key in ("r_capture_m", "r_safe_m"):
        value = summary.get(key)
        if isinstance(value, (int, float)) and math.isfinite(value):
            limits[key] = float(value)
    world = summary.get("world")
    try:
        lo = [float(v) for v in world["min_m"]][:3]
        hi = [float(v) for v in world["max_m"]][:3]
        if len(lo) == 3 and len(hi) == 3:
            limits["world"] = (lo, hi)
    except (TypeError, KeyError, ValueError):
        if world is not None:
            warn("summary.json: world is not {min_m: [x, y, z], max_m: [x, y, z]}")
    return limits


def read_drones(run_dir):
    """Every drone_<id>.csv as (id, role, columns), in id order."""
    drones = []
    for name in sorted(os.listdir(run_dir)):
        match = DRONE_FILE.match(name)
        if not match:
            continue
        columns = read_csv(os.path.join(run_dir, name), DRONE_NUMERIC_COLUMNS, DRONE_TEXT_COLUMNS)
        if columns is None:
            continue
        roles = columns["role"]
        role = roles[0] if roles else "unknown"
        drones.append((int(match.group(1)), role, columns))
    drones.sort(key=lambda d: d[0])
    return drones


def drone_colours(drones):
    """Pursuers in distinct shades of blue, the evader (and any other role) in red."""
    pursuers = [d[0] for d in drones if d[1] == "pursuer"]
    blues = plt.get_cmap("Blues")
    colours = {}
    for k, drone_id in enumerate(pursuers):
        shade = 0.45 + 0.5 * (k / max(len(pursuers) - 1, 1))
        colours[drone_id] = blues(shade)
    for drone_id, role, _ in drones:
        if role != "pursuer":
            colours[drone_id] = "tab:red"
    return colours


def finite_min(values):
    """The smallest finite value, or None if there is none."""
    finite = [v for v in values if math.isfinite(v)]
    return min(finite) if finite else None


def show_zero(ax, lowest):
    """Starts the y axis at 0 unless some plotted value is negative (then it autoscales)."""
    if all(v is None or v >= 0.0 for v in lowest):
        ax.set_ylim(bottom=0.0)


def limit_line(ax, value, label):
    if value is not None:
        ax.axhline(value, linestyle="--", color="0.3", linewidth=1.2, label=label)


def no_data(ax, what):
    ax.text(0.5, 0.5, f"no {what}", transform=ax.transAxes, ha="center", va="center",
            color="0.4")


def finish(fig, ax, path, legend=True):
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_referee_series(referee, column, title, ylabel, limit, limit_label, path):
    fig, ax = plt.subplots(figsize=FIGURE_SIZE_IN)
    lowest = None
    if referee and referee["t_s"]:
        ax.plot(referee["t_s"], referee[column], color="black", linewidth=1.5, label="referee")
        lowest = finite_min(referee[column])
    else:
        no_data(ax, "referee data")
    limit_line(ax, limit, limit_label)
    ax.set_title(title)
    ax.set_xlabel("mission time t (s)")
    ax.set_ylabel(ylabel)
    show_zero(ax, [lowest])
    finish(fig, ax, path)


def plot_clearance(referee, drones, colours, r_safe_m, path):
    fig, ax = plt.subplots(figsize=FIGURE_SIZE_IN)
    drawn = False
    lowest = []
    # The referee's minimum is wide and pale underneath, so the drone that sets it stays visible.
    if referee and referee["t_s"]:
        ax.plot(referee["t_s"], referee["min_obstacle_clearance_m"], color="black",
                linewidth=4.0, alpha=0.3, label="referee minimum", zorder=2)
        lowest.append(finite_min(referee["min_obstacle_clearance_m"]))
        drawn = True
    for drone_id, role, columns in drones:
        if columns["t_s"]:
            ax.plot(columns["t_s"], columns["clearance_m"], color=colours[drone_id],
                    linewidth=1.0, label=f"{role} {drone_id}", zorder=3)
            lowest.append(finite_min(columns["clearance_m"]))
            drawn = True
    if not drawn:
        no_data(ax, "clearance data")
    limit_line(ax, r_safe_m, f"r_s = {r_safe_m:g} m" if r_safe_m is not None else None)
    ax.set_title("Obstacle clearance")
    ax.set_xlabel("mission time t (s)")
    ax.set_ylabel("distance to the nearest obstacle point (m)")
    show_zero(ax, lowest)
    finish(fig, ax, path)


def finite_xy(columns):
    xs, ys = [], []
    for x, y in zip(columns["x"], columns["y"]):
        if math.isfinite(x) and math.isfinite(y):
            xs.append(x)
            ys.append(y)
    return xs, ys


def plot_top_view(drones, colours, map_points, world, path):
    fig, ax = plt.subplots(figsize=TOP_VIEW_SIZE_IN)
    if map_points and map_points["x"]:
        step = max(1, len(map_points["x"]) // MAX_MAP_POINTS)
        ax.scatter(map_points["x"][::step], map_points["y"][::step], s=MAP_POINT_SIZE_PT2,
                   color=MAP_GREY, marker=".", linewidths=0, zorder=1)
        ax.plot([], [], marker=".", color=MAP_GREY, linestyle="none", label="map points")
    if world is not None:
        (x0, y0, _), (x1, y1, _) = world
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.2", linewidth=1.2,
                label="Q", zorder=2)
    drawn = False
    for drone_id, role, columns in drones:
        xs, ys = finite_xy(columns)
        if not xs:
            continue
        colour = colours[drone_id]
        ax.plot(xs, ys, color=colour, linewidth=1.6, label=f"{role} {drone_id}", zorder=3)
        ax.plot(xs[0], ys[0], marker="o", color=colour, markersize=7, linestyle="none",
                zorder=4)
        ax.plot(xs[-1], ys[-1], marker="x", color=colour, markersize=9, markeredgewidth=2.0,
                linestyle="none", zorder=4)
        drawn = True
    if not drawn:
        no_data(ax, "drone paths")
    ax.plot([], [], marker="o", color="0.3", linestyle="none", label="start")
    ax.plot([], [], marker="x", color="0.3", linestyle="none", markeredgewidth=2.0, label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("Trajectories, top view")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    finish(fig, ax, path, legend=False)


def main(argv=None):
    parser = argparse.ArgumentParser(
        description="Write the PNG plots of a run folder (capture distance, obstacle clearance, "
        "pursuer separation, top view of the trajectories).",
        epilog="The CSV formats are described at the top of this script.")
    parser.add_argument("run_dir", metavar="RUN_DIR", help="the run folder to plot")
    parser.add_argument("--out", metavar="DIR", help="where to write the PNGs "
                        "(default: RUN_DIR/plots)")
    args = parser.parse_args(argv)

    run_dir = args.run_dir
    if not os.path.isdir(run_dir):
        print(f"plot_run: {run_dir}: no such run folder", file=sys.stderr)
        return EXIT_NO_RUN_DIR
    out_dir = args.out or os.path.join(run_dir, "plots")
    os.makedirs(out_dir, exist_ok=True)

    limits = read_summary(os.path.join(run_dir, "summary.json"))
    referee_path = os.path.join(run_dir, "referee.csv")
    if not os.path.isfile(referee_path):
        warn("no referee.csv")
    referee = read_csv(referee_path, REFEREE_COLUMNS)
    if not any(DRONE_FILE.match(name) for name in os.listdir(run_dir)):
        warn("no drone_<id>.csv")
    drones = read_drones(run_dir)
    map_points = read_csv(os.path.join(run_dir, "map_points.csv"), MAP_COLUMNS)
    colours = drone_colours(drones)
    r_c = limits["r_capture_m"]
    r_s = limits["r_safe_m"]

    plot_referee_series(referee, "capture_distance_m", "Capture distance",
                        "nearest pursuer to the evader (m)", r_c,
                        f"r_c = {r_c:g} m" if r_c is not None else None,
                        os.path.join(out_dir, "capture_distance.png"))
    plot_clearance(referee, drones, colours, r_s, os.path.join(out_dir, "obstacle_clearance.png"))
    two_r_s = 2.0 * r_s if r_s is not None else None
    plot_referee_series(referee, "min_pursuer_separation_m", "Pursuer separation",
                        "closest pair of pursuers (m)", two_r_s,
                        f"2 r_s = {two_r_s:g} m" if two_r_s is not None else None,
                        os.path.join(out_dir, "pursuer_separation.png"))
    plot_top_view(drones, colours, map_points, limits["world"],
                  os.path.join(out_dir, "trajectories_top.png"))
    print(f"plot_run: wrote 4 plots to {out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
