# The default scenario (DESIGN.md section 1): 4 pursuers chase one MCP evader in the 25 x 25 x 5 m
# box Q with the generated map of seed 1. Read by sprr::agents::LoadScenario (agents/scenario.h):
# the referee, every drone process and the launcher read this same file.
#
# This file is the reference for every key. Rules:
#   - Every section and key is optional and falls back to the value shown here, EXCEPT the
#     required team.pursuers and world.map.
#   - Unknown keys are errors (a typo such as r_safe instead of r_safe_m fails at load).
#   - Values outside their range fail at load; the error names the file, the key, the range and
#     the value, e.g. "x.yaml: limits.r_safe_m: must be in (0, 5) m, got -1 m".
#   - Relative paths (world.map.pcd, airframe) are relative to this file's folder.
#   - Ranges: [a, b] includes both ends, (a, b) excludes them.

name: default                 # run name, the run folder is runs/<name>/; 1..64 of [A-Za-z0-9_-]

team:
  pursuers: 4                 # REQUIRED. number of pursuers, [1, 31]; ids 0..n-1, the evader is id n
  method: sprr                # pursuer method (case-insensitive): sprr | bvc-g (or bvcg) |
                              #   b-ecbvc (or becbvc)
  evader_policy: mcp          # evader policy (case-insensitive): gp (or greedy) |
                              #   mcp (or centroid) | pfp (or potential) | lookahead (or la) |
                              #   cover (look-ahead evaders: README, "Evaders that plan")
  external: []                # drones flown by outside programs (idl/CONTRACT.md), ids in
                              #   [0, team.pursuers]: sprr_launch starts the others, prints how to
                              #   join and writes RUN/external.json; not with hosts:, no faults

world:
  min_m: [0.0, 0.0, 0.0]      # corner of Q, [x, y, z] in m (world frame, z up)
  max_m: [25.0, 25.0, 5.0]    # opposite corner, m; each side max_m - min_m in (0, 1000] m
  map:                        # REQUIRED. the map source: exactly one of seed or pcd
    seed: 1                   # generated map (perception::GenerateWorld), integer in [0, 2^64)
    # The following keys apply only with seed:
    pillars: 18               # floor-to-ceiling columns, [0, 1000]
    boxes: 10                 # boxes standing on the floor, [0, 1000]
    walls: 6                  # thin vertical walls, [0, 1000]
    resolution_m: 0.1         # surface sampling step (voxel size), m, [0.01, 1]
    # Instead of seed (and the keys above): a point-cloud map file, x y z in m, every point
    # inside Q; relative to this file's folder or absolute:
    #   pcd: ../maps/forest.pcd

start:                        # the drones' start positions: exactly one of seed or positions
  seed: 1                     # sampled free start (SampleStart), integer in [0, 2^64); at least 1 m
                              #   from obstacles and walls, pursuers 2 m apart, evader 4 m away
  # Instead of seed: team.pursuers + 1 points [x, y, z] in m, pursuers by id, then the evader.
  # Each inside Q and at least r_safe_m + planning_margin_m from every obstacle point; pursuers
  # at least 2 (r_safe_m + planning_margin_m) apart; the evader farther than r_capture_m from
  # every pursuer. E.g. for 2 pursuers:
  #   positions: [[2, 2, 1.5], [2, 6, 1.5], [20, 20, 2.5]]

limits:
  r_capture_m: 0.4            # capture radius r_c, m, (0, 5)
  r_safe_m: 0.3               # safety radius r_s (body + margin), m, (0, 5)
  planning_margin_m: 0.06     # regions are built with r_s + this (tracking error), m, [0, 5)
  v_max_mps: 1.0              # speed limit of every drone, m/s, [0.1, 20]
  a_max_mps2: 2.0             # acceleration limit of the planners, m/s^2, [0.1, 50]
  sensing_range_m: 6.0        # obstacle points seen within this, m, (r_safe_m + planning_margin_m, 100]
  t_limit_s: 120              # a run not captured by then is a failure, s, [1, 3600]
  goal_lookahead_m: 1.0       # motion layer, every method: a nearer goal moves out to this, m, [0, 50]

rates:                        # control_hz must be an integer multiple of state_hz and of replan_hz
  control_hz: 500             # each drone's model and tracking controller, Hz, [100, 2000]
  state_hz: 50                # AgentState publication, Hz, [1, control_hz]
  replan_hz: 10               # SPRR + strategy + Hybrid-A* + MINCO, Hz, [1, 50]

peers:
  lost_after_s: 0.5           # a peer whose newest state is older than this is lost, s, [0.05, 1]
  rejoin_s: 15                # a lost drone's grace: the referee aborts only once the evader was
                              #   lost this long; a drone waits as long for a silent referee,
                              #   s, [0, 600]
  wait_s: 20                  # the referee starts once every drone is ready or after this, s, [0, 600]

# Rigid-body airframe parameters (dynamics::LoadQuadrotorParams), relative to this file's folder
# or absolute; the file must exist and be valid. Absent: the built-in default airframe (the same
# values as deploy/airframes/default.yaml).
airframe: ../airframes/default.yaml

network:
  transport: udp              # udp (UDPv4 only, for multi-host and fault runs) | shm (shared
                              #   memory only, one host; it discovers over shared memory:
                              #   initial_peers [] or absent) | builtin (Fast DDS default:
                              #   shm + UDPv4)
  interface: 127.0.0.1        # the one local IPv4 address to use; "" = every interface
  initial_peers: [127.0.0.1]  # unicast discovery peers, IPv4 addresses (at most 256); [] = multicast
  domain_id: auto             # DDS domain: auto (the launcher picks a fresh one) or [0, 232]
  participant_lease_s: 2.0    # participant liveliness lease, s, [0.1, 60]
  announcement_period_s: 0.25 # participant announcements, s, [0.01, participant_lease_s)
  liveliness_lease_s: 0.5     # MANUAL_BY_TOPIC lease of the state writers, s, [0.05, 1]
                              #   (a lost drone is seen within 1 s)
  discovery: peers            # peers (every participant announces itself to initial_peers) |
                              #   server (Fast DDS discovery server, fast-discovery-server; every
                              #   process its client; with hosts: a host runs discovery;
                              #   security: off only: Fast DDS 2.9's server cannot be
                              #   secured, 2.10's can)
  discovery_servers: 1        # server: how many, [1, 2]; every process is a client of each, so
                              #   with one lost a drone started later still meets the team
                              #   through the other (with hosts: a host runs discovery2)
  discovery_server: 127.0.0.1 # server: their address without hosts: (with hosts, each its host's)
  discovery_port: auto        # server: the first's UDP port, [1024, 65535] (65534 with two:
                              #   the second's is the next), or auto: 7402 + 250 domain_id, the
                              #   domain's own (two runs never share a server)
  state_multicast: ""         # "" = each state sample goes to every reader by unicast (N - 1
                              #   sends a sample) | an IPv4 multicast group, e.g. 239.255.0.1:
                              #   state readers also listen there (port 7401 + 250 domain_id) and
                              #   a drone sends each sample once; for large teams on a network
                              #   that carries multicast (loopback, one switch)

# DDS Security (README, "Security"): on | off. On: every process authenticates with its own
# certificate (PKI-DH), drone K may publish only as drone K and only the referee the mission
# status (Access-Permissions), every sample and discovery message is encrypted (AES-GCM-GMAC).
# sprr_launch makes a fresh PKI in the run folder (or takes --pki DIR); sprr_agent and
# sprr_referee need --pki DIR (deploy/security/make-pki.sh). Off: plain DDS, where the receivers'
# checks are the only wall. Costs 1.3x the CPU per drone in this run (8.3 % against 6.6 %).
security: on

# Where each process runs (README, "Multi-host runs"). Absent: every process on this host, on the
# network: settings above (the default). Present: a list of hosts, each {name, runs, address}:
#   name     [a-z0-9_-], 1..12 characters
#   runs     referee, discovery (network.discovery: server), discovery2 (with
#            network.discovery_servers: 2) and drone ids; each exactly once
#   address  its IPv4 address, default 10.77.0.<position + 1>; every host in one /24
# sprr_launch makes each host a network namespace of its own on a bridge (as root; nothing
# outside those namespaces is touched) and runs each process inside its host; each process
# takes network.interface = its host's address and initial_peers = every host's address. On real
# machines, run each process on its machine with the same file (its id says which host it is).
# E.g. (deploy/scenarios/hosts3.yaml):
#   hosts:
#     - {name: ground, runs: [referee, 0, 1]}
#     - {name: relay, runs: [2]}
#     - {name: far, runs: [3, 4]}

launch:
  start_delay_s: {}           # drone id -> seconds after the others it is started, [0, 3600] s;
                              #   ids in [0, team.pursuers]; absent ids start at once. E.g. {2: 5.0}
  shutdown_grace_s: 10        # after the mission ends, time to exit before a kill, s, [0, 600]
  faults: []                  # fault schedule, a list. Process faults {at_s, drone, action}:
                              #   at_s   seconds after the drones were started, [0, 3600]
                              #   drone  drone id, [0, team.pursuers]
                              #   action kill (SIGKILL) | stop (SIGSTOP, freeze) | resume (SIGCONT) |
                              #          hang_planner (SIGUSR1: the planner hangs, control flies on) |
                              #          release_planner (SIGUSR2) |
                              #          clock_offset (the drone's clock runs offset_ms off from its
                              #          start, [-10000, 10000] ms, at_s 0: an unsynchronised host;
                              #          beyond 50 ms it refuses to fly and exits 4)
                              #   process discovery (or discovery2) instead of drone: that
                              #          discovery server (network.discovery: server), kill |
                              #          stop | resume | restart (started again, its log
                              #          appended to, >= participant_lease_s after a kill)
                              # Network faults (need hosts:) {at_s, until_s, hosts, action}:
                              #   until_s undone then, (at_s, 3600] s; hosts: names of hosts:
                              #   action cut (each host's link down) | partition (the hosts named
                              #          against all others; each side keeps its own traffic) |
                              #          loss (each host drops percent % of the UDP it receives,
                              #          percent in (0, 100])
                              #   e.g. [{at_s: 20.0, drone: 1, action: kill},
                              #         {at_s: 0, drone: 2, action: clock_offset, offset_ms: 100},
                              #         {at_s: 10, until_s: 13, hosts: [far], action: partition},
                              #         {at_s: 5, until_s: 60, hosts: [far], action: loss, percent: 20}]
