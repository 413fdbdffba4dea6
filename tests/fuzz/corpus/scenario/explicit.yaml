name: explicit-start
team: {pursuers: 2, method: bvc-g, evader_policy: gp}
world: {min_m: [0, 0, 0], max_m: [20, 15, 4], map: {seed: 3, pillars: 4, boxes: 2, walls: 1, resolution_m: 0.2}}
start: {positions: [[1, 1, 1], [3, 3, 1], [15, 10, 2]]}
limits: {r_capture_m: 0.5, r_safe_m: 0.25, planning_margin_m: 0.05, v_max_mps: 1.5, sensing_range_m: 5.0, t_limit_s: 60}
rates: {control_hz: 400, state_hz: 40, replan_hz: 20}
peers: {lost_after_s: 0.5, wait_s: 10}
network: {transport: udp, interface: 127.0.0.1, initial_peers: [127.0.0.1], domain_id: 7}
launch:
  start_delay_s: {2: 5.5}
  faults:
    - {at_s: 10, drone: 1, action: stop}
    - {at_s: 12.5, drone: 1, action: resume}
