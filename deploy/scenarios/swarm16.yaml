# 16 pursuers and the MCP evader as 17 processes on this one host (loopback): the 16-pursuer run
# of README "Large swarms". Every key not given is default.yaml's:
#   build/bin/sprr_launch deploy/scenarios/swarm16.yaml
# States go out at 20 Hz instead of 50 and security is off, as in swarm32.yaml (see its header):
# on a 2-core machine carrying every process, these two halve a drone's CPU. As there too, each
# state sample goes to the peers as one multicast datagram instead of 16 unicast ones, and
# participants announce themselves every 1 s instead of 0.25 s (each drone hears all 17):
# together a tenth of a drone's CPU. The control loops run SCHED_FIFO (sprr_agent's default)
# where the machine can take it (up to 10 drones a core).
name: swarm16
team:
  pursuers: 16
world:
  map:
    seed: 1
rates:
  state_hz: 20
airframe: ../airframes/default.yaml
security: off
network:
  announcement_period_s: 1.0
  state_multicast: 239.255.0.1
