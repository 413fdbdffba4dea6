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
  wait_s: 20                  # the referee starts once every drone is ready or after this, s, [0, 600]

# Rigid-body airframe parameters (dynamics::LoadQuadrotorParams), relative to this file's folder
# or absolute; the file must exist and be valid. Absent: the built-in default airframe (the same
# values as deploy/airframes/default.yaml).
airframe: ../airframes/default.yaml

network:
  transport: udp              # udp (UDPv4 only, for multi-host and fault runs) | shm (shared
                              #   memory only, one host) | builtin (Fast DDS default: shm + UDPv4)
  interface: 127.0.0.1        # the one local IPv4 address to use; "" = every interface
  initial_peers: [127.0.0.1]  # unicast discovery peers, IPv4 addresses (at most 256); [] = multicast
  domain_id: auto             # DDS domain: auto (the launcher picks a fresh one) or [0, 232]
  participant_lease_s: 2.0    # participant liveliness lease, s, [0.1, 60]
  announcement_period_s: 0.25 # participant announcements, s, [0.01, participant_lease_s)
  liveliness_lease_s: 0.5     # MANUAL_BY_TOPIC lease of the state writers, s, [0.05, 1]
                              #   (a lost drone is seen within 1 s)

launch:
  start_delay_s: {}           # drone id -> seconds after the others it is started, [0, 3600] s;
                              #   ids in [0, team.pursuers]; absent ids start at once. E.g. {2: 5.0}
  shutdown_grace_s: 10        # after the mission ends, time to exit before a kill, s, [0, 600]
  faults: []                  # fault schedule: a list of {at_s, drone, action}, all three required:
                              #   at_s   seconds after the drones were started, [0, 3600]
                              #   drone  drone id, [0, team.pursuers]
                              #   action kill (SIGKILL) | stop (SIGSTOP, freeze) | resume (SIGCONT)
                              #   e.g. [{at_s: 20.0, drone: 1, action: kill}]
