#!/usr/bin/env python3
"""The standard fault campaign on simulated hosts (README, "Fault campaign").

Usage: deploy/faults.py [--short] [--seeds N] [--cases a,b,...] [--out DIR] [--bin DIR]

Each case is deploy/scenarios/hosts3.yaml (referee and pursuers 0-1 on ground, pursuer 2 on
relay, pursuer 3 and the evader on far) with one fault or network setting added, run by
sprr_launch as separate processes in network namespaces (root needed), once per start seed.
Per run it keeps the run folder and recomputes safety from the drones' own logs
(deploy/check_run.py); it prints a table, writes DIR/campaign.json and DIR/campaign.png, and
checks what each case must show (the "expect" column). Exits 0 when every run met its case's
expectation, 1 when one did not, 77 when namespaces cannot be made here (a clean skip).
"""
import argparse
import csv
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import check_run  # noqa: E402

SKIP = 77
BASE = os.path.join(HERE, "scenarios", "hosts3.yaml")
FIVE_HOSTS = [
    {"name": "ground", "runs": ["referee", 0]},
    {"name": "h1", "runs": [1]},
    {"name": "h2", "runs": [2]},
    {"name": "h3", "runs": [3]},
    {"name": "far", "runs": [4]},
]
WITH_SERVER = [
    {"name": "ground", "runs": ["referee", 0, 1]},
    {"name": "relay", "runs": [2]},
    {"name": "far", "runs": [3, 4]},
    {"name": "ds", "runs": ["discovery"]},
]
# Two servers, the second beside the referee: either may go, a drone started later still meets
# the team through the other.
WITH_TWO_SERVERS = [
    {"name": "ground", "runs": ["referee", "discovery2", 0, 1]},
    {"name": "relay", "runs": [2]},
    {"name": "far", "runs": [3, 4]},
    {"name": "ds", "runs": ["discovery"]},
]
# The same with the server on the referee's host: the processes beside the server must be
# discovered too (Fast DDS answers one of its own addresses by loopback unless told otherwise).
SERVER_BESIDE_REFEREE = [
    {"name": "ground", "runs": ["referee", "discovery", 0, 1]},
    {"name": "relay", "runs": [2]},
    {"name": "far", "runs": [3, 4]},
]
ALL = ["ground", "relay", "far"]
END_S = 3600  # a loss for the whole run
MULTICAST = {"state_multicast": "239.255.0.1"}


def fault(at, action, **kw):
    return dict({"at_s": at, "action": action}, **kw)


def late_drone_after_kill(server):
    """A case of two servers on WITH_TWO_SERVERS, `server` killed at 5 s and pursuer 3 started
    at 10 s, which must capture with every process clean but the killed server."""
    return ({"network": {"discovery": "server", "discovery_servers": 2},
             "hosts": WITH_TWO_SERVERS, "security": "off", "start_delay_s": {3: 10.0},
             "faults": [fault(5, "kill", process=server)]}, "capture", False)


# name: (what it adds to the scenario, what it must show, the short campaign's too)
# expect: "capture"  captured, every process clean, safe
#         "safe"     every process clean (or fault_killed / refused as the case says), safe,
#                    the mission not aborted by the fault
CASES = {
    "baseline": ({}, "capture", True),
    "kill_pursuer": ({"faults": [fault(10, "kill", drone=1)]}, "capture", False),
    "freeze_pursuer_3s": ({"faults": [fault(10, "stop", drone=2), fault(13, "resume", drone=2)]},
                          "capture", False),
    "freeze_evader_2s": ({"faults": [fault(10, "stop", drone=4), fault(12, "resume", drone=4)]},
                         "capture", False),
    # "safe", not "capture": whether a 4-pursuer team catches within 120 s after one drone
    # lost 5 s of planning is the mission's luck (seed 2 did not; its baseline takes 56 s).
    "hang_planner_5s": ({"faults": [fault(10, "hang_planner", drone=1),
                                    fault(15, "release_planner", drone=1)]}, "safe", True),
    "cut_far_3s": ({"faults": [fault(10, "cut", until_s=13, hosts=["far"])]}, "capture", True),
    "partition_far_3s": ({"faults": [fault(10, "partition", until_s=13, hosts=["far"])]},
                         "capture", True),
    "partition_far_10s": ({"faults": [fault(8, "partition", until_s=18, hosts=["far"])]},
                          "capture", False),
    "loss_20": ({"faults": [fault(0, "loss", until_s=END_S, hosts=ALL, percent=20)]},
                "capture", True),
    "loss_40": ({"faults": [fault(0, "loss", until_s=END_S, hosts=ALL, percent=40)]},
                "safe", False),
    "clock_plus_100ms": ({"faults": [fault(0, "clock_offset", drone=3, offset_ms=100)]},
                         "refused", False),
    "clock_minus_100ms": ({"faults": [fault(0, "clock_offset", drone=3, offset_ms=-100)]},
                          "refused", False),
    # Security off: Fast DDS 2.9's discovery server cannot be secured (2.10 can; the scenario
    # loader refuses server discovery with security on).
    "discovery_server": ({"network": {"discovery": "server"}, "hosts": WITH_SERVER,
                          "security": "off"}, "capture", False),
    "discovery_server_beside_referee": ({"network": {"discovery": "server"},
                                         "hosts": SERVER_BESIDE_REFEREE, "security": "off"},
                                        "capture", True),
    # The server gone once the team has met: nobody needs it any more, nobody may lose a peer.
    "discovery_server_killed": ({"network": {"discovery": "server"}, "hosts": WITH_SERVER,
                                 "security": "off",
                                 "faults": [fault(8, "kill", process="discovery")]},
                                "capture", False),
    # The first of two servers gone 5 s in, pursuer 3 started at 10 s: it must meet the team
    # through the second and fly (with one server it hears nobody, exit 3, not clean).
    "discovery_server_killed_late_drone": late_drone_after_kill("discovery"),
    # The same with the second server (beside the referee) gone instead.
    "discovery2_killed_late_drone": late_drone_after_kill("discovery2"),
    # One server gone 5 s in and started again on its host at 8 s, pursuer 3 started at 10 s:
    # it must meet the team through the server started again.
    "discovery_server_restarted_late_drone": ({"network": {"discovery": "server"},
                                               "hosts": WITH_SERVER, "security": "off",
                                               "start_delay_s": {3: 10.0},
                                               "faults": [fault(5, "kill", process="discovery"),
                                                          fault(8, "restart",
                                                                process="discovery")]},
                                              "capture", False),
    "five_hosts": ({"hosts": FIVE_HOSTS}, "capture", False),
    # States as one multicast datagram to the group (network.state_multicast, as the swarms
    # run): the partition must cut the group's traffic as it cuts unicast, and loss thin it.
    "multicast_partition_far_3s": ({"network": MULTICAST,
                                    "faults": [fault(10, "partition", until_s=13, hosts=["far"])]},
                                   "capture", True),
    "multicast_loss_20": ({"network": MULTICAST,
                           "faults": [fault(0, "loss", until_s=END_S, hosts=ALL, percent=20)]},
                          "capture", False),
}


def scenario_for(case, seed, folder):
    """The case's scenario file (absolute paths, so it can live in the campaign folder)."""
    with open(BASE) as f:
        s = yaml.safe_load(f)
    s["name"] = "%s-s%d" % (case, seed)
    s["airframe"] = os.path.normpath(os.path.join(os.path.dirname(BASE), s["airframe"]))
    s["start"] = {"seed": seed}
    add = CASES[case][0]
    for key in ("faults", "start_delay_s"):
        if key in add:
            s.setdefault("launch", {})[key] = add[key]
    if "network" in add:
        s.setdefault("network", {}).update(add["network"])
    if "hosts" in add:
        s["hosts"] = add["hosts"]
    if "security" in add:
        s["security"] = add["security"]
    path = os.path.join(folder, s["name"] + ".yaml")
    with open(path, "w") as f:
        yaml.safe_dump(s, f, sort_keys=False)
    return path


def endings(summary):
    """Each process's ending by name; a server started again has a second run, "NAME (run 2)"."""
    out = {}
    for p in summary.get("processes", []):
        name, run = p["name"], 2
        while name in out:
            name, run = "%s (run %d)" % (p["name"], run), run + 1
        out[name] = p["ending"]
    return out


NOTICED = {"kill", "stop", "cut", "partition"}  # a drone goes out of sight
REJOINED = {"resume", "cut_end", "partition_end"}  # it comes back


def notice(summary):
    """Slowest notice of a drone going out of sight (kill, stop, cut, partition) and of its
    coming back (resume, the end of a cut or partition), over every drone, in s. Loss and clock
    faults have none: nobody is meant to go out of sight."""
    lost, back = [], []
    for f in summary.get("faults", []):
        values = [v for v in (f.get("noticed_by") or {}).values() if v is not None]
        if not values:
            continue
        if f["action"] in NOTICED:
            lost.append(max(values))
        elif f["action"] in REJOINED:
            back.append(max(values))
    return (max(lost) if lost else None), (max(back) if back else None)


def stalls(run_dir, case):
    """Drones whose own loop fell behind the mission clock ("resumed" in their report) though
    nobody froze them: a control loop must never wait for the network."""
    frozen = {f.get("drone") for f in CASES[case][0].get("faults", []) if f["action"] == "stop"}
    out = []
    for name in sorted(os.listdir(run_dir)):
        if not (name.startswith("drone_") and name.endswith(".json")):
            continue
        try:
            with open(os.path.join(run_dir, name)) as f:
                report = json.load(f)
        except (OSError, ValueError):
            continue
        drone = int(name[6:-5])
        if drone in frozen:
            continue
        if any(e.get("kind") == "resumed" for e in report.get("peer_events", [])):
            out.append(drone)
    return out


def replan_hz(run_dir):
    """The run's replan rate (its copy of the scenario; the stack's default without one)."""
    try:
        with open(os.path.join(run_dir, "scenario.yaml")) as f:
            return float((yaml.safe_load(f).get("rates") or {}).get("replan_hz", 10))
    except (OSError, ValueError, AttributeError, yaml.YAMLError):
        return 10.0


def replanned_after(timing_csv, t_s):
    """Whether a drone's timing log (drone_K_timing.csv) has a replan after mission time t_s."""
    try:
        with open(timing_csv) as f:
            return any(float(row["t_s"]) > t_s for row in csv.DictReader(f))
    except (OSError, ValueError, KeyError):
        return False


def hang_evidence(run_dir, case):
    """For a case that hangs a planner: what the hung drone's own report and log lack of it
    (its replans missed for the hang's length, the log lines), as reasons; [] when all there."""
    faults = CASES[case][0].get("faults", [])
    hangs = [f for f in faults if f["action"] == "hang_planner"]
    why = []
    for h in hangs:
        end = next((f["at_s"] for f in faults
                    if f["action"] == "release_planner" and f["drone"] == h["drone"]), None)
        stem = os.path.join(run_dir, "drone_%d" % h["drone"])
        try:
            with open(stem + ".json") as f:
                report = json.load(f)
            replan = report["deadlines"]["replan"]
            with open(stem + ".log") as f:
                log = f.read()
        except (OSError, ValueError, KeyError) as e:
            why.append("drone %d: no report (%s)" % (h["drone"], e))
            continue
        # A replan a period: all but the one held and the one at each edge missed.
        want = int((end - h["at_s"]) * replan_hz(run_dir)) - 3 if end is not None else 1
        if replan["missed"] < want:
            why.append("drone %d missed %d replans, the hang should cost %d" %
                       (h["drone"], replan["missed"], want))
        # Released, it plans again: a replan in its timing log after the release (mission time).
        released = re.search(r"t = ([0-9.]+) s: planner released", log)
        if (released and report.get("flight_s", 0) > float(released.group(1)) + 1 and
                not replanned_after(stem + "_timing.csv", float(released.group(1)))):
            why.append("drone %d did not plan again after its release" % h["drone"])
        if "planner hung" not in log or (end is not None and "planner released" not in log):
            why.append("drone %d's log does not say its planner hung and was released" %
                       h["drone"])
    return why


def unnoticed(case, summary):
    """A drone out of sight that no drone lost sight of, or a cut or partition one side of it
    never noticed: the fault did not act (a partition that let the state multicast through one
    way, say), and the case proved nothing. A mission over within a second of the fault is
    excused: nobody had the time."""
    at = {f["action"]: f["at_s"] for f in CASES[case][0].get("faults", [])}
    ended = summary.get("capture_time_s")
    why = []
    for f in summary.get("faults", []):
        start = at.get(f["action"])
        if f.get("process") is not None:
            continue  # a server is not in sight: lost_after_server says what it cost
        if f["action"] not in NOTICED or (None not in (ended, start) and ended < start + 1.0):
            continue
        noticers = {int(k) for k, v in (f.get("noticed_by") or {}).items() if v is not None}
        what = f.get("detail") or "drone %s" % f.get("drone")
        if not noticers:
            why.append("no drone noticed the %s (%s)" % (f["action"], what))
        elif f.get("drones_on_hosts") is not None:
            inside = set(f["drones_on_hosts"])
            if not noticers & inside or not noticers - inside:
                why.append("only drones %s noticed the %s (%s)" %
                           (sorted(noticers), f["action"], what))
    return why


def lost_after_server(run_dir, summary):
    """Peers a drone logged lost (its own report) after the discovery server's fault, as
    reasons: drones that have met keep talking without the server."""
    why = []
    for f in summary.get("faults", []):
        if not str(f.get("process", "")).startswith("discovery"):
            continue
        for name in sorted(os.listdir(run_dir)):
            if not (name.startswith("drone_") and name.endswith(".json")):
                continue
            try:
                with open(os.path.join(run_dir, name)) as r:
                    events = json.load(r).get("peer_events", [])
            except (OSError, ValueError):
                why.append("%s unreadable" % name)
                continue
            lost = sorted({e["id"] for e in events if e.get("kind") == "peer_lost" and
                           e.get("wall_ns", 0) >= f["wall_ns"]})
            if lost:
                why.append("%s lost peers %s after the server's %s" % (name[:-5], lost,
                                                                      f["action"]))
    return why


def servers_misnamed(run_dir):
    """Reasons where hosts.json's discovery_servers differ from the address and port each server
    was started with (launch_events.csv): what a team points its other drones at must be true."""
    started = {}
    try:
        with open(os.path.join(run_dir, "launch_events.csv")) as f:
            for row in csv.DictReader(f):
                m = re.match(r"(discovery2?) pid \d+: .* -l (\S+) -p (\d+) ", row.get("detail") or "")
                if row.get("kind") == "start" and m:
                    started[m.group(1)] = (m.group(2), int(m.group(3)))
        with open(os.path.join(run_dir, "hosts.json")) as f:
            listed = {s["name"]: (s["address"], s["port"])
                      for s in json.load(f).get("discovery_servers", [])}
    except (OSError, ValueError, KeyError, TypeError) as e:
        return ["hosts.json or launch_events.csv unreadable: %s" % e]
    if listed != started:
        return ["hosts.json lists the servers %s, they were started at %s" % (listed, started)]
    return []


def judge(case, summary, offline, code, stalled, run_dir=None):
    """(ok, why) against the case's expectation."""
    expect = CASES[case][1]
    ends = endings(summary)
    why = hang_evidence(run_dir, case) if run_dir else []
    if stalled:
        why.append("drones %s fell behind the mission clock" % stalled)
    if not offline["separation_ok"] or not offline["clearance_ok"]:
        why.append("breach in the drones' logs")
    allowed = {"clean"}
    if any(f["action"] == "kill" for f in CASES[case][0].get("faults", [])):
        allowed.add("fault_killed")
    if run_dir and os.path.isdir(run_dir):
        why += lost_after_server(run_dir, summary)
        why += servers_misnamed(run_dir)
    if expect == "refused":
        allowed.add("refused")
        if ends.get("drone_3") != "refused":
            why.append("drone 3 was not refused (%s)" % ends.get("drone_3"))
    bad = {n: e for n, e in ends.items() if e not in allowed}
    if bad:
        why.append("processes ended %s" % bad)
    if len(ends) == 0:
        why.append("no process outcomes (launcher exit %d)" % code)
    why += unnoticed(case, summary)
    if expect in ("capture", "refused") and not summary.get("captured"):
        why.append("not captured (%s)" % summary.get("reason"))
    if expect == "safe" and summary.get("phase") == "aborted":
        why.append("aborted (%s)" % summary.get("reason"))
    return not why, "; ".join(why)


def run_case(case, seed, folder, bin_dir):
    scenario = scenario_for(case, seed, folder)
    run_dir = os.path.join(folder, "%s-s%d" % (case, seed))
    started = time.time()
    with open(run_dir + ".launch.log", "w") as log:
        launcher = subprocess.Popen([os.path.join(bin_dir, "sprr_launch"), scenario, "--out",
                                     run_dir, "--quiet"], stdout=log, stderr=subprocess.STDOUT)
        try:
            code = launcher.wait()
        except BaseException:
            # Ctrl-C or a test timeout: the launcher ends its processes and removes its hosts
            # on SIGINT; wait for that rather than leave namespaces behind.
            launcher.send_signal(signal.SIGINT)
            launcher.wait()
            raise
    return analyse(case, seed, run_dir, code, round(time.time() - started, 1))


def analyse(case, seed, run_dir, code, wall_s):
    """One row of the table from a run folder (its summary.json and the drones' own logs)."""
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            summary = json.load(f)
    except (OSError, ValueError):
        summary = {}
    try:
        offline = check_run.check(run_dir)
    except (OSError, ValueError) as e:
        offline = {"separation_ok": False, "clearance_ok": False, "error": str(e),
                   "min_pursuer_separation_m": None, "min_obstacle_clearance_m": None}
    stalled = stalls(run_dir, case) if os.path.isdir(run_dir) else []
    ok, why = judge(case, summary, offline, code, stalled, run_dir)
    lost, back = notice(summary)
    ends = endings(summary)
    return {
        "case": case, "seed": seed, "run_dir": run_dir, "launch_exit": code, "wall_s": wall_s,
        "expect": CASES[case][1], "ok": ok, "why": why,
        "captured": bool(summary.get("captured")),
        "capture_time_s": summary.get("capture_time_s"),
        "phase": summary.get("phase"), "reason": summary.get("reason"),
        "min_separation_m": offline.get("min_pursuer_separation_m"),
        "min_clearance_m": offline.get("min_obstacle_clearance_m"),
        "referee_separation_m": summary.get("min_pursuer_separation_m"),
        "crashed": len(summary.get("crashed_processes") or []),
        "not_clean": sorted(n for n, e in ends.items() if e != "clean"),
        "rejected": summary.get("rejected_messages"),
        "notice_s": lost, "rejoin_s": back,
    }


def fmt(v, digits=2):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else \
        ("%.*f" % (digits, v))


def table(rows):
    head = ("case", "seed", "captured", "t_cap s", "min sep m", "min clr m", "crashed",
            "not clean", "rejected", "notice s", "rejoin s", "expect", "ok")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join([
            r["case"], str(r["seed"]), "yes" if r["captured"] else "no",
            fmt(r["capture_time_s"]), fmt(r["min_separation_m"], 3), fmt(r["min_clearance_m"], 3),
            str(r["crashed"]), ",".join(r["not_clean"]) or "-", str(r["rejected"]),
            fmt(r["notice_s"]), fmt(r["rejoin_s"]), r["expect"],
            "yes" if r["ok"] else "NO: " + r["why"]]) + " |")
    return "\n".join(lines)


def plot(rows, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.45 * len(cases) + 1.8), sharey=True)
    for y, case in enumerate(cases):
        mine = [r for r in rows if r["case"] == case]
        caps = [r["capture_time_s"] for r in mine if r["captured"]]
        axes[0].scatter(caps, [y] * len(caps), color="tab:blue")
        missed = [r for r in mine if not r["captured"]]
        axes[0].scatter([0] * len(missed), [y] * len(missed), color="tab:red", marker="x")
        seps = [r["min_separation_m"] for r in mine if r["min_separation_m"] is not None]
        clrs = [r["min_clearance_m"] for r in mine if r["min_clearance_m"] is not None]
        axes[1].scatter(seps, [y] * len(seps), color="tab:green", label="separation" if y == 0 else None)
        axes[1].scatter(clrs, [y] * len(clrs), color="tab:orange", marker="s",
                        label="clearance" if y == 0 else None)
    r_safe = 0.3
    axes[1].axvline(2 * r_safe, color="tab:green", linestyle="--", linewidth=1)
    axes[1].axvline(r_safe, color="tab:orange", linestyle="--", linewidth=1)
    axes[0].set_yticks(range(len(cases)))
    axes[0].set_yticklabels(cases)
    axes[0].set_xlabel("capture time, s (x: not captured)")
    axes[1].set_xlabel("min from the drones' logs, m (dashed: 2 r_s, r_s)")
    axes[1].legend(loc="lower right")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Fault campaign on simulated hosts")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return True


def can_make_namespaces():
    name = "sprr%d-probe" % os.getpid()
    try:
        made = subprocess.call(["ip", "netns", "add", name], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL) == 0
    except OSError:
        return False
    if made:
        subprocess.call(["ip", "netns", "del", name], stderr=subprocess.DEVNULL)
    return made


def main():
    # A timeout's SIGTERM unwinds like Ctrl-C, through the launcher's clean-up.
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="Cases: " + ", ".join(CASES))
    parser.add_argument("--short", action="store_true",
                        help="the short campaign of deploy/test.sh (baseline, planner hung 5 s, cut 3 s, "
                             "partition 3 s, with state multicast too, loss 20 %%, a discovery "
                             "server beside the referee; one seed)")
    parser.add_argument("--seeds", type=int, default=2, help="start seeds 1..N (default 2)")
    parser.add_argument("--cases", help="comma-separated case names (default all)")
    parser.add_argument("--out", default=None, help="campaign folder (default runs/faults-<time>)")
    parser.add_argument("--report", metavar="DIR",
                        help="rebuild the table, campaign.json/md/png of an earlier campaign "
                             "folder from its run folders, running nothing")
    parser.add_argument("--bin", default=os.path.join(HERE, "..", "build", "bin"),
                        help="folder of sprr_launch (default build/bin)")
    args = parser.parse_args()

    cases = list(CASES)
    if args.cases:
        cases = args.cases.split(",")
        unknown = [c for c in cases if c not in CASES]
        if unknown:
            parser.error("unknown case %s (known: %s)" % (", ".join(unknown), ", ".join(CASES)))
    seeds = list(range(1, args.seeds + 1))
    if args.report:
        with open(os.path.join(args.report, "campaign.json")) as f:
            earlier = json.load(f)
        rows = [analyse(r["case"], r["seed"], r["run_dir"], r["launch_exit"], r["wall_s"])
                for r in earlier["runs"]]
        return finish(os.path.abspath(args.report), earlier["cases"], earlier["seeds"], rows)
    if args.short:
        cases = [c for c in cases if CASES[c][2]]
        seeds = [1]
    if not os.access(os.path.join(args.bin, "sprr_launch"), os.X_OK):
        print("faults: %s/sprr_launch not found (build first, or --bin)" % args.bin, file=sys.stderr)
        return 2
    if not can_make_namespaces():
        print("faults: SKIP: cannot make network namespaces here (needs root: ip netns add)")
        return SKIP
    folder = os.path.abspath(args.out or os.path.join(
        "runs", "faults-" + time.strftime("%Y%m%d-%H%M%S")))
    os.makedirs(folder, exist_ok=True)

    rows = []
    for case in cases:
        for seed in seeds:
            row = run_case(case, seed, folder, args.bin)
            rows.append(row)
            print("faults: %-18s seed %d: %s%s (%.0f s)" % (
                case, seed, "captured at %s s" % fmt(row["capture_time_s"]) if row["captured"]
                else "not captured", "" if row["ok"] else "  FAILED: " + row["why"],
                row["wall_s"]), flush=True)
    return finish(folder, cases, seeds, rows)


def finish(folder, cases, seeds, rows):
    """Prints the table, writes campaign.json/md/png; the exit code."""
    text = table(rows)
    print("\n" + text)
    with open(os.path.join(folder, "campaign.json"), "w") as f:
        json.dump({"cases": cases, "seeds": seeds, "runs": rows}, f, indent=2)
    with open(os.path.join(folder, "campaign.md"), "w") as f:
        f.write(text + "\n")
    if plot(rows, os.path.join(folder, "campaign.png")):
        print("faults: %s/campaign.{json,md,png}" % folder)
    failed = [r for r in rows if not r["ok"]]
    if failed:
        print("faults: %d of %d runs did not show what their case must" % (len(failed), len(rows)))
        return 1
    print("faults: all %d runs showed what their case must" % len(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
