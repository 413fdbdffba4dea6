#!/usr/bin/env python3
"""deploy/faults.py's rule that a fault must have acted: the drones' notices of it, as
summary.json records them (faults[].noticed_by, drones_on_hosts), judged without running."""
import json
import os
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy"))
import faults  # noqa: E402


def cut(noticed_by):
    return {"action": "cut", "drone": None, "hosts": ["far"], "drones_on_hosts": [3, 4],
            "detail": "link down: far", "noticed_by": noticed_by}


class UnnoticedTest(unittest.TestCase):
    def test_a_cut_both_sides_noticed_passes(self):
        summary = {"capture_time_s": 28.0, "faults": [cut({"0": 0.5, "2": 0.6, "3": 0.5})]}
        self.assertEqual(faults.unnoticed("cut_far_3s", summary), [])

    def test_a_cut_one_side_noticed_fails_and_says_who(self):
        # the near side lost the far drones, the far drones still heard the group
        summary = {"capture_time_s": 28.0,
                   "faults": [cut({"0": 0.5, "1": 0.5, "2": 0.6, "3": None, "4": None})]}
        why = faults.unnoticed("cut_far_3s", summary)
        self.assertEqual(len(why), 1)
        self.assertIn("only drones [0, 1, 2] noticed the cut", why[0])

    def test_a_kill_nobody_noticed_fails_and_names_the_drone(self):
        summary = {"capture_time_s": 29.5,
                   "faults": [{"action": "kill", "drone": 1, "noticed_by": {"0": None}}]}
        self.assertEqual(faults.unnoticed("kill_pursuer", summary),
                         ["no drone noticed the kill (drone 1)"])

    def test_a_kill_one_drone_noticed_passes(self):
        summary = {"capture_time_s": 29.5,
                   "faults": [{"action": "kill", "drone": 1, "noticed_by": {"0": 0.5, "2": None}}]}
        self.assertEqual(faults.unnoticed("kill_pursuer", summary), [])

    def test_a_mission_over_within_a_second_of_the_fault_is_excused(self):
        # kill_pursuer kills at 10 s; a capture at 10.4 s leaves nobody the time to notice
        summary = {"capture_time_s": 10.4,
                   "faults": [{"action": "kill", "drone": 1, "noticed_by": {"0": None}}]}
        self.assertEqual(faults.unnoticed("kill_pursuer", summary), [])

    def test_the_end_of_a_fault_and_loss_need_no_notice(self):
        summary = {"capture_time_s": 25.0,
                   "faults": [{"action": "partition_end", "drone": None, "drones_on_hosts": [3],
                               "noticed_by": {}},
                              {"action": "loss", "drone": None, "drones_on_hosts": [0, 3],
                               "noticed_by": {}}]}
        self.assertEqual(faults.unnoticed("loss_20", summary), [])


class ServerFaultTest(unittest.TestCase):
    """A killed discovery server: nobody is to notice it, nobody may lose a peer after it, as
    each drone's own report says."""

    def setUp(self):
        self.dir = tempfile.mkdtemp()
        self.summary = {"capture_time_s": 25.0,
                        "faults": [{"action": "kill", "drone": None, "process": "discovery",
                                    "wall_ns": 1000, "noticed_by": {}}]}

    def tearDown(self):
        shutil.rmtree(self.dir)

    def report(self, drone, events):
        with open(os.path.join(self.dir, "drone_%d.json" % drone), "w") as f:
            json.dump({"id": drone, "peer_events": events}, f)

    def test_no_notice_is_asked_of_anybody(self):
        self.assertEqual(faults.unnoticed("discovery_server_killed", self.summary), [])

    def test_a_peer_lost_after_the_kill_is_named_and_one_before_it_is_not(self):
        self.report(0, [{"kind": "peer_lost", "id": 3, "wall_ns": 500},
                        {"kind": "peer_joined", "id": 2, "wall_ns": 1500}])
        self.report(1, [{"kind": "peer_lost", "id": 4, "wall_ns": 2000}])
        self.assertEqual(faults.lost_after_server(self.dir, self.summary),
                         ["drone_1 lost peers [4] after the server's kill"])

    def test_the_second_servers_kill_is_judged_alike(self):
        self.summary["faults"][0]["process"] = "discovery2"
        self.report(1, [{"kind": "peer_lost", "id": 4, "wall_ns": 2000}])
        self.assertEqual(faults.lost_after_server(self.dir, self.summary),
                         ["drone_1 lost peers [4] after the server's kill"])

    def test_a_team_that_flew_on_passes(self):
        self.report(0, [{"kind": "peer_lost", "id": 3, "wall_ns": 999}])
        self.assertEqual(faults.lost_after_server(self.dir, self.summary), [])

    def test_a_server_started_again_is_judged_by_both_its_runs(self):
        summary = {"captured": True, "faults": [],
                   "processes": [{"name": "discovery", "ending": "fault_killed"},
                                 {"name": "drone_0", "ending": "clean"},
                                 {"name": "discovery", "ending": "crashed"}]}
        self.assertEqual(faults.endings(summary), {"discovery": "fault_killed",
                                                   "drone_0": "clean",
                                                   "discovery (run 2)": "crashed"})
        safe = {"separation_ok": True, "clearance_ok": True}
        ok, why = faults.judge("discovery_server_restarted_late_drone", summary, safe, 0, [])
        self.assertFalse(ok)
        self.assertIn("'discovery (run 2)': 'crashed'", why)
        summary["processes"][2]["ending"] = "clean"
        self.assertEqual(faults.judge("discovery_server_restarted_late_drone", summary, safe, 0,
                                      []), (True, ""))


class ServersListedTest(unittest.TestCase):
    """hosts.json must name each discovery server where it was started (launch_events.csv)."""

    def setUp(self):
        self.dir = tempfile.mkdtemp()
        with open(os.path.join(self.dir, "launch_events.csv"), "w") as f:
            f.write("wall_ns,kind,drone,detail\n"
                    "1,start,,discovery pid 7: ip netns exec sprr9-ds /usr/bin/fast-discovery-server"
                    " -i 0 -l 10.77.0.4 -p 25402 -x /r/discovery.xml\n"
                    "2,start,,referee pid 8: ip netns exec sprr9-ground /b/sprr_referee\n")

    def tearDown(self):
        shutil.rmtree(self.dir)

    def hosts(self, servers):
        with open(os.path.join(self.dir, "hosts.json"), "w") as f:
            json.dump({"switch": "sprr9.switch", "hosts": [], "discovery_servers": servers}, f)

    def test_the_server_where_it_was_started_passes(self):
        self.hosts([{"name": "discovery", "address": "10.77.0.4", "port": 25402,
                     "guid_prefix": "44.53.00.5f.45.50.52.4f.53.49.4d.41"}])
        self.assertEqual(faults.servers_misnamed(self.dir), [])

    def test_another_port_or_a_missing_server_is_named(self):
        self.hosts([{"name": "discovery", "address": "10.77.0.4", "port": 11811}])
        self.assertIn("11811", faults.servers_misnamed(self.dir)[0])
        self.hosts([])
        self.assertIn("25402", faults.servers_misnamed(self.dir)[0])

    def test_no_hosts_file_is_said(self):
        self.assertIn("unreadable", faults.servers_misnamed(self.dir)[0])


if __name__ == "__main__":
    unittest.main()
