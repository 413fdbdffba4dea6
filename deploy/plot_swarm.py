#!/usr/bin/python3
"""Plot the swarm benchmark: one drone's replan cycle against the team size.

Usage: deploy/plot_swarm.py BENCH_JSON [--out DIR]

BENCH_JSON is the line `sprr_bench --stage swarm --json` prints (a file holding it; other
stages' lines in the same file are skipped). Writes into DIR (default: BENCH_JSON's folder):

  swarm.png   per drone and cycle, mean and p99 in ms (left axis) and the receiver's cost per
              state sample in microseconds (right axis), against the drones in the team, with
              the target line: twice the mean at the smallest team
  swarm.md    the same figures as a Markdown table, for the README

Exit 0 on success, 2 on a missing or malformed input (one line naming the file and what was
wrong).
"""
import argparse
import json
import os
import sys


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            lines = [line for line in f if line.strip()]
    except OSError as e:
        raise ValueError(f"{path}: {e.strerror}") from e
    for n, line in enumerate(lines, 1):
        try:
            stage = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{n}: not JSON ({e.msg})") from e
        if stage.get("stage") == "swarm":
            teams = stage.get("teams")
            if not isinstance(teams, list) or not teams:
                raise ValueError(f"{path}:{n}: the swarm stage has no 'teams' list")
            for t in teams:
                for key in ("drones", "cycle_ms_mean", "cycle_ms_p99", "intake_us_per_sample"):
                    if not isinstance(t.get(key), (int, float)):
                        raise ValueError(f"{path}:{n}: a team lacks the number '{key}'")
            return stage
    raise ValueError(f"{path}: no line of the swarm stage (sprr_bench --stage swarm --json)")


def table(stage):
    rows = ["| drones | cycle mean ms | p50 ms | p99 ms | Decide ms | Plan ms | intake us/sample |",
            "|---:|---:|---:|---:|---:|---:|---:|"]
    for t in stage["teams"]:
        rows.append(
            f"| {t['drones']} | {t['cycle_ms_mean']:.3f} | {t.get('cycle_ms_p50', 0):.3f} | "
            f"{t['cycle_ms_p99']:.3f} | {t.get('decide_ms_mean', 0):.3f} | "
            f"{t.get('plan_ms_mean', 0):.3f} | {t['intake_us_per_sample']:.2f} |")
    ratio = stage.get("mean_ratio_32_to_4", 0.0)
    rows.append("")
    rows.append(f"Mean cycle at 32 drones / at 4: {ratio:.2f} (target <= 2).")
    return "\n".join(rows) + "\n"


def plot(stage, out_png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    teams = stage["teams"]
    n = [t["drones"] for t in teams]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(n, [t["cycle_ms_mean"] for t in teams], "o-", color="tab:blue", label="cycle mean")
    ax.plot(n, [t["cycle_ms_p99"] for t in teams], "s--", color="tab:blue", alpha=0.6,
            label="cycle p99")
    ax.axhline(2.0 * teams[0]["cycle_ms_mean"], color="grey", ls=":",
               label=f"2 x mean at {n[0]} drones")
    ax.set_xscale("log", base=2)
    ax.set_xticks(n)
    ax.set_xticklabels([str(x) for x in n])
    ax.set_xlabel("drones in the team")
    ax.set_ylabel("one drone's replan cycle (ms)")
    ax.set_ylim(bottom=0.0)
    right = ax.twinx()
    right.plot(n, [t["intake_us_per_sample"] for t in teams], "^-", color="tab:orange",
               label="intake per state sample")
    right.set_ylabel("intake per state sample (us)", color="tab:orange")
    right.set_ylim(bottom=0.0)
    lines = ax.get_legend_handles_labels()
    more = right.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], loc="center right", fontsize=8)
    ax.set_title("sprr_bench --stage swarm: cost per drone per cycle")
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bench_json")
    parser.add_argument("--out", help="output folder (default: the input's folder)")
    args = parser.parse_args()
    try:
        stage = load(args.bench_json)
    except ValueError as e:
        print(f"plot_swarm: {e}", file=sys.stderr)
        return 2
    out = args.out or os.path.dirname(os.path.abspath(args.bench_json))
    os.makedirs(out, exist_ok=True)
    plot(stage, os.path.join(out, "swarm.png"))
    with open(os.path.join(out, "swarm.md"), "w", encoding="utf-8") as f:
        f.write(table(stage))
    print(f"plot_swarm: wrote {os.path.join(out, 'swarm.png')} and swarm.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
