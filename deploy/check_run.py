#!/usr/bin/env python3
"""Safety of one run recomputed from the drones' own logs, not from what the referee reports.

Usage: deploy/check_run.py RUN_DIR [--json]

Reads RUN_DIR/drone_<K>.csv (each drone's own 50 Hz log: t_s on the mission clock, position,
role, clearance_m measured by the drone against the map) and RUN_DIR/scenario.yaml (r_safe_m),
puts every drone on one 50 Hz grid of mission time (linear interpolation; a drone counts only
between its first and last logged row, so a killed drone stops counting where its log ends)
and reports, over every pair of pursuers at every instant, the smallest distance, and over every
drone the smallest clearance. Prints one line (or JSON with --json); exits 1 on a breach
(separation < 2 r_s or clearance < r_s), 2 when the logs are unusable.
"""
import csv
import json
import math
import os
import sys

import numpy as np
import yaml

GRID_DT_S = 0.02


def read_log(path):
    """t, xyz (n x 3), clearance, role of one drone CSV; a cut-off last row is skipped."""
    t, p, c, role = [], [], [], None
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            try:
                values = [float(row[k]) for k in ("t_s", "x", "y", "z", "clearance_m")]
            except (KeyError, TypeError, ValueError):
                continue  # a killed writer cuts its last line
            if not all(math.isfinite(v) for v in values):
                continue
            t.append(values[0])
            p.append(values[1:4])
            c.append(values[4])
            role = row.get("role", role)
    return np.array(t), np.array(p).reshape(-1, 3), np.array(c), role


def check(run_dir):
    with open(os.path.join(run_dir, "scenario.yaml")) as f:
        scenario = yaml.safe_load(f) or {}
    r_safe = float((scenario.get("limits") or {}).get("r_safe_m", 0.3))
    logs = {}
    for name in sorted(os.listdir(run_dir)):
        if name.startswith("drone_") and name.endswith(".csv") and name[6:-4].isdigit():
            t, p, c, role = read_log(os.path.join(run_dir, name))
            if len(t) >= 2:
                logs[int(name[6:-4])] = (t, p, c, role)
    if not logs:
        raise ValueError(run_dir + ": no drone_<K>.csv with at least two rows")
    t0 = min(v[0][0] for v in logs.values())
    t1 = max(v[0][-1] for v in logs.values())
    grid = np.arange(t0, t1 + GRID_DT_S / 2, GRID_DT_S)
    pos = {}
    for k, (t, p, _, _) in logs.items():
        inside = (grid >= t[0]) & (grid <= t[-1])
        xyz = np.full((len(grid), 3), np.nan)
        for axis in range(3):
            xyz[inside, axis] = np.interp(grid[inside], t, p[:, axis])
        pos[k] = xyz
    pursuers = sorted(k for k, v in logs.items() if v[3] == "pursuer")
    best = (math.inf, None, None)
    for i_index, i in enumerate(pursuers):
        for j in pursuers[i_index + 1:]:
            d = np.linalg.norm(pos[i] - pos[j], axis=1)
            if np.all(np.isnan(d)):
                continue
            at = int(np.nanargmin(d))
            if d[at] < best[0]:
                best = (float(d[at]), (i, j), float(grid[at]))
    clearance = min(float(np.min(v[2])) for v in logs.values())
    separation, pair, at_s = best
    return {
        "drones": sorted(logs),
        "min_pursuer_separation_m": separation if math.isfinite(separation) else None,
        "closest_pair": list(pair) if pair else None,
        "closest_at_s": at_s,
        "min_obstacle_clearance_m": clearance,
        "r_safe_m": r_safe,
        "separation_ok": not math.isfinite(separation) or separation >= 2 * r_safe,
        "clearance_ok": clearance >= r_safe,
    }


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) >= 2 else 2
    try:
        result = check(argv[1])
    except (OSError, ValueError, yaml.YAMLError) as e:
        print("check_run: " + str(e), file=sys.stderr)
        return 2
    if "--json" in argv:
        print(json.dumps(result))
    else:
        sep = result["min_pursuer_separation_m"]
        print("drones %s: min pursuer separation %s (pair %s at %.2f s), min clearance %.3f m, %s"
              % (result["drones"], "n/a" if sep is None else "%.3f m" % sep,
                 result["closest_pair"], result["closest_at_s"] or 0.0,
                 result["min_obstacle_clearance_m"],
                 "safe" if result["separation_ok"] and result["clearance_ok"] else "BREACH"))
    return 0 if result["separation_ok"] and result["clearance_ok"] else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
