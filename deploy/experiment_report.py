#!/usr/bin/python3
"""Summarise and plot one experiment of the paper's section V from an sprr_sim output folder.

Usage: deploy/experiment_report.py OUT exp1|exp2

  exp1  SPRR against the evader policies (GP, MCP, PFP and the look-ahead ones); one group
        per evader policy (rows of trials.csv with method sprr)
  exp2  SPRR, B-ECBVC and BVC-G; one group per method, one section per evader policy (MCP
        first, as in the paper), paired by trial: trial k of every method starts from seed
        seed0 + k
  Both make one section per team size when trials.csv holds several (sprr_sim --pursuers
  4,8,12,16); the first section is also the summary's top-level "groups" and "paired".

Reads from OUT (written by build/bin/sprr_sim):

  trials.csv    one row per (method, policy, trial); columns method, policy, fidelity, trial,
                seed, captured (0/1), capture_time_s (t_limit when not captured),
                min_pursuer_separation_m, min_obstacle_clearance_m, unusable_regions,
                failed_plans, braking_plans, vehicle_faults, replan_p50_ms, replan_p99_ms,
                wall_s, and pursuers (optional; sim.json's first team size when absent).
                Column order does not matter, extra columns are ignored.
  history/<method>_<policy>_<pursuers>p_<trial>.csv (or <method>_<policy>_<trial>.csv)
                10 Hz samples: t_s, capture_distance_m, min_obstacle_clearance_m,
                min_pursuer_separation_m, evader_volume_m3 (only the figures read them)
  sim.json      fidelity, pursuers, trials, seed0, threads, wall_s, map, r_capture_m,
                r_safe_m, t_limit_s, methods, policies, machine {cpus, cpu_model}

Writes into OUT:

  summary.json  "sections" (one per team size, and per policy for exp2: pursuers, policy,
                groups, the table's Markdown, and for exp2 paired and fig5_trial) and per
                group: trials, captured, capture rate, capture-time statistics (over
                captured trials only), the smallest clearance and separation over all trials
                and whether they respect r_s and 2 r_s, summed counters; exp1 adds the
                representative trial of each group, exp2 the paired comparison of every
                baseline with SPRR. The "note" keys say how each number is computed.
  summary.md    the Markdown table and the one-line description printed on stdout
  figures/fig4_exp1.png   exp1: one row per evader policy (its representative trial),
                          columns capture distance, obstacle clearance, pursuer separation
                          over time with r_c, r_s and 2 r_s dashed
  figures/fig5_exp2.png   exp2: capture distance over time of the three methods in one trial
  figures/fig6_exp2.png   exp2: capture-time distribution per method, uncaptured trials as x
                          at t_limit

A missing or unreadable history file leaves its panel saying "no data"; a group without a
captured trial has null capture-time statistics. Exit status: 0; 2 if OUT or trials.csv is
missing, trials.csv lacks a column of the header above, or it holds no row of the experiment.

The interpreter is Debian's /usr/bin/python3 on purpose: its python3-matplotlib is the one the
install scripts put in place, whatever python3 a pyenv or virtualenv puts first on PATH.
"""

import argparse
import csv
import json
import math
import os
import statistics
import sys

try:
    import matplotlib
except ImportError:
    sys.exit(f"experiment_report: matplotlib is not installed for {sys.executable} "
             "(Debian: apt install python3-matplotlib)")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

EXIT_BAD_INPUT = 2
DPI = 120
FIG4_SIZE_IN = (13.0, 10.0)
FIG5_SIZE_IN = (8.0, 4.5)
FIG6_SIZE_IN = (8.0, 5.5)
JITTER_HALF_WIDTH = 0.12  # of the unit spacing between boxes
JITTER_SEED = 0  # the jitter is drawn from a fixed seed, so a figure is reproducible
TIE_TOLERANCE_S = 1e-9

TRIAL_TEXT_COLUMNS = ("method", "policy", "fidelity")
TRIAL_INT_COLUMNS = ("trial", "seed", "captured", "unusable_regions", "failed_plans",
                     "braking_plans", "vehicle_faults")
TRIAL_FLOAT_COLUMNS = ("capture_time_s", "min_pursuer_separation_m",
                       "min_obstacle_clearance_m", "replan_p50_ms", "replan_p99_ms", "wall_s")
TRIAL_COLUMNS = ("method", "policy", "fidelity", "trial", "seed", "captured", "capture_time_s",
                 "min_pursuer_separation_m", "min_obstacle_clearance_m", "unusable_regions",
                 "failed_plans", "braking_plans", "vehicle_faults", "replan_p50_ms",
                 "replan_p99_ms", "wall_s")
COUNTERS = ("unusable_regions", "failed_plans", "braking_plans", "vehicle_faults")
HISTORY_COLUMNS = ("t_s", "capture_distance_m", "min_obstacle_clearance_m",
                   "min_pursuer_separation_m", "evader_volume_m3")

EXPERIMENTS = {
    # group key in trials.csv, the rows kept (column, value), the preferred order of groups
    "exp1": {"group_by": "policy", "keep": ("method", "sprr"), "section_by": None,
             "order": ("gp", "mcp", "pfp", "lookahead", "cover")},
    "exp2": {"group_by": "method", "keep": None, "section_by": "policy",
             "order": ("sprr", "b_ecbvc", "bvc_g")},
}
SECTION_ORDER = ("mcp", "gp", "pfp", "lookahead", "cover")
REFERENCE_METHOD = "sprr"
DISPLAY = {"sprr": "SPRR", "b_ecbvc": "B-ECBVC", "bvc_g": "BVC-G",
           "gp": "GP", "mcp": "MCP", "pfp": "PFP", "lookahead": "look-ahead",
           "cover": "look-ahead + cover"}
METHOD_COLOURS = {"sprr": "tab:red", "b_ecbvc": "tab:blue", "bvc_g": "tab:green"}

CAPTURE_TIME_NOTE = ("capture_time_* are over captured trials only (null when none was "
                     "captured); capture_time_std_s is the sample standard deviation (n - 1), "
                     "null below 2 captured trials. min_obstacle_clearance_m and "
                     "min_pursuer_separation_m are the smallest over all trials of the group; "
                     "clearance_ok is min_obstacle_clearance_m >= r_safe_m, separation_ok is "
                     "min_pursuer_separation_m >= 2 r_safe_m (null when unknown). The counters "
                     "are sums over the group's trials; replan_p50_ms_median is the median of "
                     "the trials' p50, replan_p99_ms_max the largest of their p99.")
REPRESENTATIVE_NOTE = ("representative_trial: the captured trial whose capture time is the "
                       "median of its group's captured times (for an even count, the trial "
                       "nearest to that median); ties go to the lowest trial number. Null "
                       "when the group captured nothing; Fig. 4 then shows its lowest trial.")
PAIRED_NOTE = ("Paired by trial number (the same start seed for every method). "
               "time_ratio_* = baseline capture time / SPRR capture time over the trials both "
               "captured (null when there is none). sprr_faster_* count every paired trial, an "
               "uncaptured trial counting as t_limit_s; a tie (e.g. both uncaptured) is not "
               "faster. sprr_faster_fraction = sprr_faster_trials / trials_paired.")
FIG5_NOTE = ("fig5_trial: the trial in which every method captured and SPRR's capture time is "
             "nearest to SPRR's median (ties: lowest trial); trial 0 (or the lowest trial) "
             "when there is none.")


def warn(message):
    print(f"experiment_report: {message}", file=sys.stderr)


def display(name):
    return DISPLAY.get(name, name)


def finite_or_none(value):
    return value if value is not None and math.isfinite(value) else None


class InputError(Exception):
    """trials.csv cannot be used; the message names the file and the problem."""


def read_trials(path):
    """The rows of trials.csv as dicts of typed values. Raises InputError if the file is absent
    or its header lacks a column; rows that cannot be read are skipped with one warning."""
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file (did sprr_sim run?)")
    rows = []
    skipped = 0
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise InputError(f"{path}: empty file, expected the header "
                             f"{','.join(TRIAL_COLUMNS)}")
        header = [h.strip() for h in header]
        missing = [c for c in TRIAL_COLUMNS if c not in header]
        if missing:
            raise InputError(f"{path}: wrong header, no column {', '.join(missing)} "
                             f"(expected {','.join(TRIAL_COLUMNS)})")
        index = {c: header.index(c) for c in TRIAL_COLUMNS}
        pursuers_index = header.index("pursuers") if "pursuers" in header else None
        for row in reader:
            if not row or all(not field.strip() for field in row):
                continue
            try:
                if len(row) < len(header):
                    raise ValueError("short row")
                values = {c: row[index[c]].strip() for c in TRIAL_TEXT_COLUMNS}
                values.update({c: int(row[index[c]]) for c in TRIAL_INT_COLUMNS})
                values.update({c: float(row[index[c]]) for c in TRIAL_FLOAT_COLUMNS})
                values["pursuers"] = (int(row[pursuers_index]) if pursuers_index is not None
                                      else None)
                if values["captured"] not in (0, 1):
                    raise ValueError("captured is not 0 or 1")
                if not math.isfinite(values["capture_time_s"]):
                    raise ValueError("capture_time_s is not finite")
            except (ValueError, IndexError):
                skipped += 1
                continue
            rows.append(values)
    if skipped:
        warn(f"{os.path.basename(path)}: skipped {skipped} unreadable row(s)")
    return rows


def read_sim(path):
    """sim.json as a dict ({} if absent or unreadable, with a warning)."""
    if not os.path.isfile(path):
        warn("no sim.json; limits, machine and wall time unknown")
        return {}
    try:
        with open(path, encoding="utf-8") as f:
            sim = json.load(f)
    except (OSError, ValueError) as e:
        warn(f"sim.json: unreadable ({e}); limits, machine and wall time unknown")
        return {}
    if not isinstance(sim, dict):
        warn("sim.json: not an object; ignored")
        return {}
    return sim


def number(sim, key):
    value = sim.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return value


def history_path(out_dir, method, policy, trial, pursuers):
    """history/<method>_<policy>_<pursuers>p_<trial>.csv, or the name without the team size
    that older sprr_sim runs wrote."""
    if pursuers is not None:
        path = os.path.join(out_dir, "history", f"{method}_{policy}_{pursuers}p_{trial}.csv")
        if os.path.isfile(path):
            return path
    return os.path.join(out_dir, "history", f"{method}_{policy}_{trial}.csv")


def read_history(out_dir, method, policy, trial, pursuers=None):
    """A trial's history as dict column -> list of floats (non-finite values as NaN, so they
    leave gaps), or None when the file is absent or has no usable header."""
    path = history_path(out_dir, method, policy, trial, pursuers)
    if not os.path.isfile(path):
        warn(f"history/{os.path.basename(path)}: missing; its panels say no data")
        return None
    columns = None
    skipped = 0
    try:
        with open(path, newline="", encoding="utf-8", errors="replace") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None or "t_s" not in [h.strip() for h in header]:
                warn(f"history/{os.path.basename(path)}: no header with t_s; ignored")
                return None
            header = [h.strip() for h in header]
            present = [c for c in HISTORY_COLUMNS if c in header]
            columns = {c: [] for c in present}
            for row in reader:
                if not row:
                    continue
                try:
                    if len(row) < len(header):
                        raise ValueError("short row")
                    values = {c: float(row[header.index(c)]) for c in present}
                    if not math.isfinite(values["t_s"]):
                        raise ValueError("t_s not finite")
                except (ValueError, IndexError):
                    skipped += 1
                    continue
                for c, v in values.items():
                    columns[c].append(v if math.isfinite(v) else math.nan)
    except (OSError, csv.Error) as e:
        warn(f"history/{os.path.basename(path)}: read stopped early ({e})")
    if skipped:
        warn(f"history/{os.path.basename(path)}: skipped {skipped} unreadable row(s)")
    return columns


def ordered(names, preferred):
    return [n for n in preferred if n in names] + sorted(n for n in names if n not in preferred)


def select_sections(rows, experiment, default_pursuers):
    """The experiment's rows as sections, one per team size (and per policy for exp2), each
    {"pursuers", "policy", "groups": {group: {trial: row}}}, in the preferred order."""
    spec = EXPERIMENTS[experiment]
    kept = rows
    if spec["keep"] is not None:
        keep_column, keep_value = spec["keep"]
        kept = [r for r in rows if r[keep_column] == keep_value]
        dropped = len(rows) - len(kept)
        if dropped:
            warn(f"trials.csv: ignored {dropped} row(s) with {keep_column} other than "
                 f"{keep_value}")
    by_section = {}
    duplicates = 0
    for r in kept:
        pursuers = r["pursuers"] if r["pursuers"] is not None else default_pursuers
        policy = r[spec["section_by"]] if spec["section_by"] else None
        groups = by_section.setdefault((pursuers, policy), {})
        trials = groups.setdefault(r[spec["group_by"]], {})
        if r["trial"] in trials:
            duplicates += 1
            continue
        trials[r["trial"]] = r
    if duplicates:
        warn(f"trials.csv: {duplicates} duplicate (section, group, trial) row(s); the first "
             "kept")
    sizes = sorted({k[0] for k in by_section}, key=lambda n: (n is None, n))
    sections = []
    for n in sizes:
        policies = ordered({k[1] for k in by_section if k[0] == n}, SECTION_ORDER)
        for policy in policies:
            groups = by_section[(n, policy)]
            order = ordered(set(groups), spec["order"])
            missing = [g for g in spec["order"] if g not in groups]
            if missing and experiment == "exp2":
                warn(f"trials.csv: {n} pursuers, {policy}: no rows for {', '.join(missing)}")
            sections.append({"pursuers": n, "policy": policy,
                             "groups": {g: dict(sorted(groups[g].items())) for g in order}})
    return sections


def effective_time(row, t_limit_s):
    """Capture time, or the time limit for an uncaptured trial."""
    if row["captured"]:
        return row["capture_time_s"]
    return t_limit_s if t_limit_s is not None else row["capture_time_s"]


def nearest_to(values_by_trial, target):
    """The trial whose value is nearest to target; ties go to the lowest trial."""
    best = None
    for trial, value in sorted(values_by_trial.items()):
        if best is None or abs(value - target) < best[1] - TIE_TOLERANCE_S:
            best = (trial, abs(value - target))
    return best[0] if best else None


def group_summary(trials, r_safe_m):
    rows = list(trials.values())
    times = [r["capture_time_s"] for r in rows if r["captured"]]
    clearances = [r["min_obstacle_clearance_m"] for r in rows]
    separations = [r["min_pursuer_separation_m"] for r in rows]
    # NaN would poison min(); +inf (no obstacle in range) is a legitimate "far".
    clearance = min((c for c in clearances if not math.isnan(c)), default=None)
    separation = min((s for s in separations if not math.isnan(s)), default=None)
    p50 = [r["replan_p50_ms"] for r in rows if math.isfinite(r["replan_p50_ms"])]
    p99 = [r["replan_p99_ms"] for r in rows if math.isfinite(r["replan_p99_ms"])]
    summary = {
        "trials": len(rows),
        "captured": len(times),
        "capture_rate": len(times) / len(rows) if rows else None,
        "capture_time_mean_s": statistics.fmean(times) if times else None,
        "capture_time_median_s": statistics.median(times) if times else None,
        "capture_time_max_s": max(times) if times else None,
        "capture_time_std_s": statistics.stdev(times) if len(times) >= 2 else None,
        "min_obstacle_clearance_m": finite_or_none(clearance),
        "min_pursuer_separation_m": finite_or_none(separation),
        "separation_ok": (separation >= 2.0 * r_safe_m
                          if separation is not None and r_safe_m is not None else None),
        "clearance_ok": (clearance >= r_safe_m
                         if clearance is not None and r_safe_m is not None else None),
    }
    for counter in COUNTERS:
        summary[counter] = sum(r[counter] for r in rows)
    summary["replan_p50_ms_median"] = statistics.median(p50) if p50 else None
    summary["replan_p99_ms_max"] = max(p99) if p99 else None
    return summary


def representative_trial(trials):
    captured = {t: r["capture_time_s"] for t, r in trials.items() if r["captured"]}
    if not captured:
        return None
    return nearest_to(captured, statistics.median(captured.values()))


def paired_summary(reference, baseline, t_limit_s):
    common = sorted(set(reference) & set(baseline))
    seeds_differ = [t for t in common if reference[t]["seed"] != baseline[t]["seed"]]
    if seeds_differ:
        warn(f"trials {seeds_differ[:5]}: seeds differ between methods; paired anyway")
    both = [t for t in common if reference[t]["captured"] and baseline[t]["captured"]]
    ratios = [baseline[t]["capture_time_s"] / reference[t]["capture_time_s"] for t in both
              if reference[t]["capture_time_s"] > 0.0]
    faster = sum(1 for t in common if effective_time(reference[t], t_limit_s)
                 < effective_time(baseline[t], t_limit_s))
    return {
        "trials_paired": len(common),
        "trials_both_captured": len(both),
        "time_ratio_mean": statistics.fmean(ratios) if ratios else None,
        "time_ratio_median": statistics.median(ratios) if ratios else None,
        "sprr_faster_trials": faster,
        "sprr_faster_fraction": faster / len(common) if common else None,
        "sprr_captured_baseline_not": sum(1 for t in common if reference[t]["captured"]
                                          and not baseline[t]["captured"]),
        "baseline_captured_sprr_not": sum(1 for t in common if baseline[t]["captured"]
                                          and not reference[t]["captured"]),
    }


def fig5_trial(groups):
    """The trial every method captured with SPRR's time nearest to SPRR's median."""
    trial_sets = [set(t for t, r in trials.items() if r["captured"]) for trials in groups.values()]
    all_captured = set.intersection(*trial_sets) if trial_sets else set()
    reference = groups.get(REFERENCE_METHOD)
    if reference and all_captured:
        captured = [r["capture_time_s"] for r in reference.values() if r["captured"]]
        median = statistics.median(captured)
        return nearest_to({t: reference[t]["capture_time_s"] for t in all_captured}, median)
    every = sorted(set().union(*[set(trials) for trials in groups.values()]))
    return 0 if 0 in every else (every[0] if every else None)


def fmt(value, digits=1):
    if value is None:
        return "-"
    return f"{value:.{digits}f}"


def fmt_ok(value, ok):
    if value is None:
        return "-"
    return f"{value:.2f}" + ("" if ok is None else (" ok" if ok else " **VIOLATED**"))


def section_table(summary, section):
    groups = section["groups"]
    if summary["experiment"] == "exp1":
        lines = ["| evader | captured | capture time mean (s) | median (s) | max (s) | "
                 "min obstacle clearance (m) | min pursuer separation (m) | failed plans | "
                 "braking plans | vehicle faults |",
                 "|---|---|---|---|---|---|---|---|---|---|"]
        for name, g in groups.items():
            lines.append(
                f"| {display(name)} | {g['captured']}/{g['trials']} | "
                f"{fmt(g['capture_time_mean_s'])} | {fmt(g['capture_time_median_s'])} | "
                f"{fmt(g['capture_time_max_s'])} | "
                f"{fmt_ok(g['min_obstacle_clearance_m'], g['clearance_ok'])} | "
                f"{fmt_ok(g['min_pursuer_separation_m'], g['separation_ok'])} | "
                f"{g['failed_plans']} | {g['braking_plans']} | {g['vehicle_faults']} |")
        return "\n".join(lines)
    paired = section.get("paired", {})
    lines = ["| method | captured | capture time mean (s) | median (s) | max (s) | std (s) | "
             "SPRR faster (paired trials) | time / SPRR's (median) | "
             "min pursuer separation (m) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, g in groups.items():
        p = paired.get(name)
        if p is None:
            faster = ratio = "-"
        else:
            faster = (f"{p['sprr_faster_trials']}/{p['trials_paired']}"
                      + (f" ({100.0 * p['sprr_faster_fraction']:.0f} %)"
                         if p["sprr_faster_fraction"] is not None else ""))
            ratio = fmt(p["time_ratio_median"], 2)
        lines.append(
            f"| {display(name)} | {g['captured']}/{g['trials']} | "
            f"{fmt(g['capture_time_mean_s'])} | {fmt(g['capture_time_median_s'])} | "
            f"{fmt(g['capture_time_max_s'])} | {fmt(g['capture_time_std_s'])} | {faster} | "
            f"{ratio} | {fmt_ok(g['min_pursuer_separation_m'], g['separation_ok'])} |")
    return "\n".join(lines)


def section_heading(summary, section):
    against = (f", against the {display(section['policy'])} evader"
               if section["policy"] is not None else "")
    return f"{section['pursuers']} pursuers{against}:"


def markdown_table(summary):
    """One table per section; a heading line before each when there are several."""
    sections = summary["sections"]
    if len(sections) == 1:
        return section_table(summary, sections[0])
    return "\n\n".join(f"{section_heading(summary, sec)}\n\n{section_table(summary, sec)}"
                        for sec in sections)


def describe_machine(machine):
    if not isinstance(machine, dict):
        return "unknown"
    cpus = machine.get("cpus")
    model = machine.get("cpu_model")
    parts = []
    if cpus is not None:
        parts.append(f"{cpus} CPU{'s' if cpus != 1 else ''}")
    if model:
        parts.append(str(model))
    return ", ".join(parts) if parts else "unknown"


def description_line(summary):
    wall = summary["wall_s"]
    wall_text = "unknown" if wall is None else f"{wall:.0f} s"
    if wall is not None and wall >= 120.0:
        wall_text += f" ({wall / 60.0:.1f} min)"
    pursuers = summary["pursuers"]
    if isinstance(pursuers, list):
        pursuers = ", ".join(str(n) for n in pursuers)
    t_limit = summary["t_limit_s"]
    return (f"Fidelity {summary['fidelity']}, {summary['trials_per_group']} trials per group, "
            f"{pursuers if pursuers is not None else 'unknown number of'} pursuers, "
            f"t_limit {'unknown' if t_limit is None else f'{t_limit:g} s'}; "
            f"machine: {describe_machine(summary['machine'])}; wall time {wall_text}.")


def limit_line(ax, value, label):
    if value is not None:
        ax.axhline(value, linestyle="--", color="0.3", linewidth=1.2, label=label)


def no_data(ax, what="no data"):
    ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center", color="0.4")


def lowest_finite(values):
    finite = [v for v in values if math.isfinite(v)]
    return min(finite) if finite else None


def plot_series(ax, history, column, colour, label=None):
    """Draws one history column; False when there is nothing to draw."""
    if history is None or column not in history or not history["t_s"]:
        return False
    if lowest_finite(history[column]) is None:
        return False
    ax.plot(history["t_s"], history[column], color=colour, linewidth=1.4, label=label)
    return True


def fig4(out_dir, summary, groups, path, pursuers):
    r_c = summary["r_capture_m"]
    r_s = summary["r_safe_m"]
    two_r_s = 2.0 * r_s if r_s is not None else None
    panels = (("capture_distance_m", "capture distance", "nearest pursuer to evader (m)",
               r_c, "r_c"),
              ("min_obstacle_clearance_m", "obstacle clearance",
               "nearest pursuer to obstacle (m)", r_s, "r_s"),
              ("min_pursuer_separation_m", "pursuer separation", "closest pursuer pair (m)",
               two_r_s, "2 r_s"))
    names = list(groups)
    fig, axes = plt.subplots(len(names), 3, figsize=(FIG4_SIZE_IN[0],
                                                    FIG4_SIZE_IN[1] * len(names) / 3.0),
                             squeeze=False)
    letters = "abcdefghijklmnopqrstuvwxyz"
    for i, name in enumerate(names):
        trials = groups[name]
        trial = summary["groups"][name].get("representative_trial")
        captured = trial is not None
        if trial is None:
            trial = min(trials)
        row = trials[trial]
        history = read_history(out_dir, REFERENCE_METHOD, name, trial, pursuers)
        if captured:
            outcome = f"captured at {row['capture_time_s']:.1f} s"
        else:
            outcome = f"not captured (none of its {len(trials)} trials was)"
        for j, (column, what, ylabel, limit, limit_name) in enumerate(panels):
            ax = axes[i][j]
            drawn = plot_series(ax, history, column, "black")
            if not drawn:
                no_data(ax, f"no data\n(history/{REFERENCE_METHOD}_{name}_{trial}.csv: "
                            f"{'no ' + column if history is not None else 'missing'})")
            if limit is not None:
                limit_line(ax, limit, f"{limit_name} = {limit:g} m")
            if captured and drawn:
                ax.axvline(row["capture_time_s"], linestyle=":", color="tab:red",
                           linewidth=1.0, label="capture")
            ax.set_title(f"({letters[(3 * i + j) % 26]}) {display(name)}: {what}\n"
                         f"trial {trial} (seed {row['seed']}), {outcome}", fontsize="medium")
            ax.set_xlabel("time t (s)")
            ax.set_ylabel(ylabel)
            if drawn:
                low = lowest_finite(history[column])
                if low is None or low >= 0.0:
                    ax.set_ylim(bottom=0.0)
            ax.grid(True, alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="best", fontsize="small", framealpha=0.9)
    fig.suptitle(f"Exp1: {pursuers} SPRR pursuers against {len(names)} evader policies, fidelity "
                 f"{summary['fidelity']}, representative trial (median capture time) per policy",
                 fontsize="large")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig5(out_dir, summary, groups, trial, path, policy, pursuers):
    fig, ax = plt.subplots(figsize=FIG5_SIZE_IN)
    r_c = summary["r_capture_m"]
    drawn_any = False
    seed = None
    for name, trials in groups.items():
        row = trials.get(trial)
        if row is None:
            continue
        seed = row["seed"]
        history = read_history(out_dir, name, policy, trial, pursuers)
        colour = METHOD_COLOURS.get(name)
        outcome = (f"captured at {row['capture_time_s']:.1f} s" if row["captured"]
                   else "not captured")
        label = f"{display(name)} ({outcome})"
        if plot_series(ax, history, "capture_distance_m", colour, label):
            drawn_any = True
            if row["captured"]:
                ax.plot(row["capture_time_s"], r_c if r_c is not None else 0.0, marker="o",
                        color=ax.lines[-1].get_color(), linestyle="none")
        else:
            ax.plot([], [], color=colour, label=f"{label}: no data")
    if not drawn_any:
        no_data(ax)
        if summary["t_limit_s"] is not None:
            ax.set_xlim(0.0, summary["t_limit_s"])
    limit_line(ax, r_c, f"r_c = {r_c:g} m" if r_c is not None else None)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("capture distance: nearest pursuer to evader (m)")
    seed_text = f" (seed {seed})" if seed is not None else ""
    ax.set_title(f"Exp2: single trial {trial}{seed_text}, {display(policy)} evader, fidelity "
                 f"{summary['fidelity']}")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def fig6(summary, groups, path, policy):
    rng = np.random.default_rng(JITTER_SEED)
    fig, ax = plt.subplots(figsize=FIG6_SIZE_IN)
    names = list(groups)
    t_limit = summary["t_limit_s"]
    captured_times = [[r["capture_time_s"] for r in groups[n].values() if r["captured"]]
                      for n in names]
    positions = list(range(1, len(names) + 1))
    with_data = [(p, t) for p, t in zip(positions, captured_times) if t]
    if with_data:
        ax.boxplot([t for _, t in with_data], positions=[p for p, _ in with_data], widths=0.5,
                   showmeans=True, showfliers=False, medianprops={"color": "black"},
                   meanprops={"marker": "D", "markerfacecolor": "white",
                              "markeredgecolor": "black", "markersize": 6})
    uncaptured_counts = []
    for p, name, times in zip(positions, names, captured_times):
        colour = METHOD_COLOURS.get(name, "tab:gray")
        if times:
            jitter = rng.uniform(-JITTER_HALF_WIDTH, JITTER_HALF_WIDTH, len(times))
            ax.scatter(p + jitter, times, s=14, color=colour, alpha=0.6, zorder=3)
        missed = [r for r in groups[name].values() if not r["captured"]]
        uncaptured_counts.append(len(missed))
        if missed:
            y = t_limit if t_limit is not None else max(r["capture_time_s"] for r in missed)
            jitter = rng.uniform(-JITTER_HALF_WIDTH, JITTER_HALF_WIDTH, len(missed))
            ax.scatter(p + jitter, [y] * len(missed), marker="x", s=30, color=colour,
                       zorder=3)
    if t_limit is not None:
        ax.axhline(t_limit, linestyle="--", color="0.3", linewidth=1.0)
    ax.set_xticks(positions)
    ax.set_xticklabels([f"{display(n)}\n{summary['groups'][n]['captured']}/"
                        f"{summary['groups'][n]['trials']} captured" for n in names])
    if not with_data and not any(uncaptured_counts):
        no_data(ax)
    ax.set_xlim(0.4, len(names) + 0.6)
    ax.set_ylim(bottom=0.0, top=(t_limit * 1.06 if t_limit is not None else None))
    ax.set_ylabel("capture time (s)")
    ax.set_xlabel(f"pursuit method (against the {display(policy)} evader)")
    ax.set_title(f"Exp2: capture time over {summary['trials_per_group']} seeded starts, "
                 f"fidelity {summary['fidelity']}")
    limit_text = f"t_limit = {t_limit:g} s" if t_limit is not None else "t_limit"
    handles = [
        Line2D([], [], color="black", label="median (box: quartiles, whiskers: 1.5 IQR)"),
        Line2D([], [], marker="D", markerfacecolor="white", markeredgecolor="black",
               linestyle="none", label="mean of captured trials"),
        Line2D([], [], marker="o", color="0.4", alpha=0.6, linestyle="none",
               label="one captured trial"),
        Line2D([], [], marker="x", color="0.4", linestyle="none",
               label=f"not captured, drawn at {limit_text}: " + ", ".join(
                   f"{display(n)} {c}" for n, c in zip(names, uncaptured_counts))),
    ]
    # Below the axes, so that it never hides a point.
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2,
              fontsize="small", frameon=False)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def sim_pursuers(sim):
    """sim.json's team sizes as a list (older runs wrote one number), or None."""
    value = sim.get("pursuers")
    if isinstance(value, list) and all(isinstance(n, int) for n in value) and value:
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return [value]
    return None


def summarise_section(experiment, section, r_safe_m, t_limit_s):
    groups = section["groups"]
    out = {"pursuers": section["pursuers"], "policy": section["policy"],
           "groups": {name: group_summary(trials, r_safe_m) for name, trials in groups.items()}}
    if experiment == "exp1":
        for name, trials in groups.items():
            out["groups"][name]["representative_trial"] = representative_trial(trials)
        return out
    reference = groups.get(REFERENCE_METHOD)
    out["paired"] = {}
    if reference is None:
        warn(f"{section['pursuers']} pursuers, {section['policy']}: no sprr rows, no paired "
             "comparison")
        return out
    for name, trials in groups.items():
        if name == REFERENCE_METHOD:
            continue
        paired = paired_summary(reference, trials, t_limit_s)
        out["paired"][name] = paired
        out["groups"][name]["sprr_faster_fraction"] = paired["sprr_faster_fraction"]
    out["fig5_trial"] = fig5_trial(groups)
    return out


def build_summary(experiment, sections, sim, rows):
    r_safe_m = number(sim, "r_safe_m")
    t_limit_s = number(sim, "t_limit_s")
    counts = sorted(set(len(t) for sec in sections for t in sec["groups"].values()))
    if len(counts) > 1:
        warn(f"groups hold different numbers of trials: {counts}")
    fidelities = sorted(set(r["fidelity"] for r in rows))
    fidelity = sim.get("fidelity") or ",".join(fidelities)
    if sim.get("fidelity") and fidelities and fidelities != [sim["fidelity"]]:
        warn(f"sim.json says fidelity {sim['fidelity']}, trials.csv {','.join(fidelities)}")
    summarised = [summarise_section(experiment, sec, r_safe_m, t_limit_s) for sec in sections]
    first = summarised[0]
    sizes = sorted({sec["pursuers"] for sec in sections if sec["pursuers"] is not None})
    summary = {
        "experiment": experiment,
        "fidelity": fidelity,
        "trials_per_group": (number(sim, "trials") if number(sim, "trials") is not None
                             else (counts[-1] if counts else 0)),
        "pursuers": (sizes[0] if len(sizes) == 1 else sizes) if sizes else None,
        "map": sim.get("map"),
        "t_limit_s": t_limit_s,
        "r_capture_m": number(sim, "r_capture_m"),
        "r_safe_m": r_safe_m,
        "wall_s": number(sim, "wall_s"),
        "machine": sim.get("machine"),
        "seed0": number(sim, "seed0"),
        "note": CAPTURE_TIME_NOTE,
        "groups": first["groups"],
        "sections": summarised,
    }
    if experiment == "exp1":
        summary["representative_note"] = REPRESENTATIVE_NOTE
    else:
        summary["paired"] = first["paired"]
        summary["paired_note"] = PAIRED_NOTE
        summary["fig5_trial"] = first["fig5_trial"]
        summary["fig5_note"] = FIG5_NOTE
    return summary


def main(argv=None):
    parser = argparse.ArgumentParser(
        description="Write summary.json, summary.md and the figures of an sprr_sim output "
        "folder, and print its Markdown table.",
        epilog="The input and output formats are described at the top of this script.")
    parser.add_argument("out_dir", metavar="OUT", help="the folder sprr_sim wrote")
    parser.add_argument("experiment", choices=sorted(EXPERIMENTS), help="which experiment")
    args = parser.parse_args(argv)

    out_dir = args.out_dir
    if not os.path.isdir(out_dir):
        print(f"experiment_report: {out_dir}: no such folder", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        rows = read_trials(os.path.join(out_dir, "trials.csv"))
    except (InputError, OSError) as e:
        print(f"experiment_report: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    sim = read_sim(os.path.join(out_dir, "sim.json"))
    sizes = sim_pursuers(sim)
    sections = select_sections(rows, args.experiment, sizes[0] if sizes else None)
    if not sections:
        spec = EXPERIMENTS[args.experiment]
        what = (f"with {spec['keep'][0]} {spec['keep'][1]}" if spec["keep"] is not None
                else "")
        print(f"experiment_report: {os.path.join(out_dir, 'trials.csv')}: no readable row "
              f"{what}, nothing to report for {args.experiment}", file=sys.stderr)
        return EXIT_BAD_INPUT
    summary = build_summary(args.experiment, sections, sim, rows)
    first = sections[0]
    groups = first["groups"]

    figures = os.path.join(out_dir, "figures")
    os.makedirs(figures, exist_ok=True)
    if args.experiment == "exp1":
        written = ["fig4_exp1.png"]
        fig4(out_dir, summary, groups, os.path.join(figures, written[0]), first["pursuers"])
    else:
        written = ["fig5_exp2.png", "fig6_exp2.png"]
        if summary["fig5_trial"] is not None:
            fig5(out_dir, summary, groups, summary["fig5_trial"],
                 os.path.join(figures, written[0]), first["policy"], first["pursuers"])
        fig6(summary, groups, os.path.join(figures, written[1]), first["policy"])

    for sec in summary["sections"]:
        sec["table_md"] = section_table(summary, sec)
    with open(os.path.join(out_dir, "summary.json"), "w", encoding="utf-8") as f:
        json.dump(summary, f, indent=2, allow_nan=False)
        f.write("\n")
    table = markdown_table(summary)
    line = description_line(summary)
    with open(os.path.join(out_dir, "summary.md"), "w", encoding="utf-8") as f:
        f.write(f"{table}\n\n{line}\n")
    print(table)
    print()
    print(line)
    print(f"experiment_report: wrote summary.json, summary.md and figures/"
          f"{', figures/'.join(written)} in {out_dir}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
