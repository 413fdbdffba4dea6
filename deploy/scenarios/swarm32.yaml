# 32 drones (31 pursuers and the MCP evader) on four hosts of eight drones each: the scale run of
# README "Large swarms". Every key not given is default.yaml's. Run as root (network namespaces):
#   sudo build/bin/sprr_launch deploy/scenarios/swarm32.yaml
# States go out at 20 Hz instead of 50: a drone uses its peers' states at each replan (10 Hz)
# and to notice a lost peer (0.5 s), and at 32 drones the receivers' cost (every drone reads
# every state) is the largest share of a drone's CPU. For the same reason a drone sends each
# state sample once, to a multicast group on the hosts' switch, instead of once to each of its
# 31 peers, and participants announce themselves every 1 s instead of 0.25 s (the participant
# lease stays 2 s; a lost drone is seen by its states' age and liveliness within 1 s either way).
# Discovery goes through Fast DDS discovery servers: a drone then learns its peers from the
# servers and checks the servers' leases alone, not each of its 31 peers' (with peer discovery
# Fast DDS 2.9 aborted in 2 of 54 real-time runs when such a check met a peer's removal as the
# team shut down), so the control loops run real time (README, "Large swarms"). Two of them, on
# alpha and charlie, each knowing the whole team: with either gone, a drone started (or
# restarted) later still meets the team through the other; the second cost no measurable CPU.
# The referee waits up to 60 s for the team.
# Security is off: Fast DDS 2.9's discovery server cannot be secured (2.10 can; the loader refuses
# server discovery with security on), and on a 2-core machine carrying all 33 processes, 33 secured
# participants did not finish authenticating each other pairwise within that wait (README,
# "Large swarms"); with a computer per drone, or fewer drones per machine, set it on with
# network.discovery: peers.
name: swarm32
team:
  pursuers: 31
world:
  map:
    seed: 1
rates:
  state_hz: 20
peers:
  wait_s: 60
airframe: ../airframes/default.yaml
hosts:
  - {name: alpha, runs: [referee, discovery, 0, 1, 2, 3, 4, 5, 6, 7]}
  - {name: bravo, runs: [8, 9, 10, 11, 12, 13, 14, 15]}
  - {name: charlie, runs: [discovery2, 16, 17, 18, 19, 20, 21, 22, 23]}
  - {name: delta, runs: [24, 25, 26, 27, 28, 29, 30, 31]}
security: off
network:
  announcement_period_s: 1.0
  state_multicast: 239.255.0.1
  discovery: server
  discovery_servers: 2
