#!/usr/bin/env python3
"""An outside evader in a real run, as another team would fly it.

Installs the stack (cmake --install) into a scratch prefix, builds tests/outside_drone against
that installed tree alone (its IDL and idl/CONTRACT.md; no project header), launches a run whose
scenario leaves the evader to an outside process (team.external), starts the outside evader with
what the launcher wrote to external.json, and checks that the run is judged as any other:
captured, safe, every sample of the outside drone taken by the referee and by every pursuer (their
own reports), the launcher's exit code, the outside program's own log.

With --discovery server the team discovers through a Fast DDS discovery server, and the outside
evader is that server's client, as external.json names it.

Usage: run_mission.py --build-dir BUILD --work DIR [--discovery peers|server]
Exit 0 when every check holds, 1 otherwise (each failed check is printed).
"""

import argparse
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

SOURCE = pathlib.Path(__file__).resolve().parents[2]
EVADER = 3  # team.pursuers 3: pursuers 0..2, the evader 3


def run(cmd, log, timeout):
    """Runs cmd to completion, output appended to log; raises on failure."""
    with open(log, "a") as out:
        out.write("$ " + " ".join(map(str, cmd)) + "\n")
        out.flush()
        subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, check=True, timeout=timeout)


def scenario_text(prefix, discovery):
    network = "network: {discovery: server}\n" if discovery == "server" else ""
    return f"""name: outside
team:
  pursuers: 3
  external: [{EVADER}]
world:
  min_m: [0.0, 0.0, 0.0]
  max_m: [14.0, 14.0, 4.0]
  map: {{seed: 3, pillars: 0, boxes: 0, walls: 0}}  # the outside evader knows no map
limits:
  t_limit_s: 90
peers:
  wait_s: 30
airframe: {prefix}/share/sprr/airframes/default.yaml
security: off
""" + network


def outside_args(external, binary):
    """The outside evader's command line, from external.json alone."""
    me = next(d for d in external["external"] if d["id"] == EVADER)
    world = external["world"]
    limits = external["limits"]
    return [str(binary),
            "--domain", str(external["domain_id"]),
            "--id", str(me["id"]),
            "--team", str(len(external["team"])),
            "--participant-id", str(me["participant_id"]),
            "--start", *map(str, me["start_m"]),
            "--box", *map(str, world["min_m"] + world["max_m"]),
            "--v-max", str(limits["v_max_mps"]),
            "--a-max", str(limits["a_max_mps2"]),
            "--peer", external["network"]["initial_peers"][0],
            *[a for s in external["network"]["discovery_servers"]
              for a in ("--server", s["address"], str(s["port"]), s["guid_prefix"])]]


def wait_for(path, seconds, alive):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size > 0:
            return True
        if not alive():
            return False
        time.sleep(0.1)
    return False


def stop(proc):
    """Ends a process group this script started (and only that)."""
    if proc is None or proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=5)
    except (subprocess.TimeoutExpired, ProcessLookupError):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", required=True, type=pathlib.Path)
    parser.add_argument("--work", required=True, type=pathlib.Path)
    parser.add_argument("--discovery", choices=("peers", "server"), default="peers",
                        help="how the team discovers (network.discovery); default peers")
    args = parser.parse_args()
    work = args.work.resolve()
    if work.exists():
        subprocess.run(["rm", "-rf", str(work)], check=True)
    work.mkdir(parents=True)
    log = work / "build.log"
    prefix = work / "prefix"
    failures = []

    # The outside program may use nothing of the project's but idl/.
    for source in (SOURCE / "tests/outside_drone").glob("*.cpp"):
        for n, line in enumerate(source.read_text().splitlines(), 1):
            if re.match(r'\s*#\s*include\s*[<"]sprr/', line):
                failures.append(f"{source.name}:{n}: includes a project header: {line.strip()}")

    try:
        run(["cmake", "--install", str(args.build_dir.resolve()), "--prefix", str(prefix)], log, 120)
        od_build = work / "outside_build"
        run(["cmake", "-S", str(SOURCE / "tests/outside_drone"), "-B", str(od_build),
             f"-DSPRR_PREFIX={prefix}"], log, 120)
        run(["cmake", "--build", str(od_build)], log, 600)
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as e:
        print(log.read_text())
        print(f"run_mission: building the outside drone failed: {e}")
        return 1
    binary = od_build / "sprr_outside_drone"

    scenario = work / "outside.yaml"
    scenario.write_text(scenario_text(prefix, args.discovery))
    run_dir = work / "run"
    launcher = outsider = None
    launcher_log = work / "launcher.log"
    outsider_log = work / "outside_drone.log"
    try:
        with open(launcher_log, "w") as out:
            launcher = subprocess.Popen(
                [str(prefix / "bin/sprr_launch"), str(scenario), "--out", str(run_dir),
                 "--quiet"], stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        external_file = run_dir / "external.json"
        if not wait_for(external_file, 60, lambda: launcher.poll() is None):
            print(launcher_log.read_text())
            print("run_mission: the launcher wrote no external.json")
            return 1
        time.sleep(0.2)  # written whole before the launcher prints the line
        external = json.loads(external_file.read_text())
        servers = external["network"]["discovery_servers"]
        if (external["network"]["discovery"] == "server") != (args.discovery == "server") or \
                len(servers) != (1 if args.discovery == "server" else 0):
            failures.append(f"external.json's discovery is not the scenario's: {external['network']}")
        with open(outsider_log, "w") as out:
            outsider = subprocess.Popen(outside_args(external, binary), stdout=out,
                                        stderr=subprocess.STDOUT, start_new_session=True)
        try:
            launcher_rc = launcher.wait(timeout=300)
        except subprocess.TimeoutExpired:
            launcher_rc = None
            failures.append("the launcher did not end within 300 s")
        try:
            outsider_rc = outsider.wait(timeout=30)
        except subprocess.TimeoutExpired:
            outsider_rc = None
            failures.append("the outside drone did not end within 30 s of the run")
    finally:
        stop(outsider)
        stop(launcher)

    launcher_text = launcher_log.read_text()
    outsider_text = outsider_log.read_text()
    if f"drone {EVADER} (evader) is external: join within" not in launcher_text:
        failures.append("the launcher did not say how to join")
    if args.discovery == "server" and ", through the discovery server 127.0.0.1:" not in launcher_text:
        failures.append("the launcher did not say which server to join through")
    if launcher_rc != 0:
        failures.append(f"the launcher exited {launcher_rc}, not 0 (captured)")
    if outsider_rc != 0:
        failures.append(f"the outside drone exited {outsider_rc}, not 0")
    if args.discovery == "server" and "discovery server 127.0.0.1:" not in outsider_text:
        failures.append("the outside drone did not say it discovers through the server")
    if "mission captured" not in outsider_text:
        failures.append("the outside drone never heard the capture")

    summary_path = run_dir / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    if not summary.get("captured"):
        failures.append(f"not captured: {summary.get('reason')}")
    safety = summary.get("safety", {})
    # The map has no obstacles (the outside evader knows none): no clearance to judge, and none
    # breached.
    if not (safety.get("separation_ok") and safety.get("clearance_ok") is not False
            and safety.get("clearance_breaches") == 0):
        failures.append(f"not safe: {safety}")
    if summary.get("drones", {}).get(str(EVADER)) != "external":
        failures.append("summary.json does not list the evader as external")
    if summary.get("rejected_messages") != 0:
        failures.append(f"samples were dropped: {summary.get('rejected_by_reason')}")
    # The pursuers' own reports: each took every sample of the outside evader.
    for k in range(EVADER):
        report_path = run_dir / f"drone_{k}.json"
        if not report_path.exists():
            failures.append(f"drone {k} left no report")
            continue
        report = json.loads(report_path.read_text())
        dropped = report.get("rejected_messages", 0)
        if dropped:
            failures.append(f"drone {k} dropped {dropped} samples: {report.get('rejected_by_reason')}")
        if report.get("exit_reason") != "mission captured":
            failures.append(f"drone {k} ended with '{report.get('exit_reason')}'")

    if failures:
        print(launcher_text)
        print(outsider_text)
        for f in failures:
            print("run_mission: FAILED: " + f)
        return 1
    print(f"run_mission: captured at {summary['capture_time_s']:.2f} s by drone "
          f"{summary['captured_by']}, separation {summary['min_pursuer_separation_m']:.3f} m, "
          f"no sample dropped: the outside evader was heard by every process")
    return 0


if __name__ == "__main__":
    sys.exit(main())
