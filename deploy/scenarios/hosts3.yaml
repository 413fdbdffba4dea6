# The default scenario on three simulated hosts (README, "Multi-host runs"): the referee and
# pursuers 0-1 on ground, pursuer 2 on relay, pursuer 3 and the evader on far. sprr_launch makes
# each host a network namespace on a bridge (run it as root); deploy/faults.sh adds faults to it.
name: hosts3
team:
  pursuers: 4
world:
  map:
    seed: 1
airframe: ../airframes/default.yaml
hosts:
  - {name: ground, runs: [referee, 0, 1]}
  - {name: relay, runs: [2]}
  - {name: far, runs: [3, 4]}

# DDS Security (README "Security"): a fresh PKI in the run folder, a bundle of keys per host.
security: on
