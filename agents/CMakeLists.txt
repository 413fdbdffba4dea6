# agents/: the drones, the referee, the simulator and the launcher, in five rooms with one
# library each (agents/README.md). Arrows point down only: core <- config <- {sim, net, launch};
# only net links Fast DDS.
add_subdirectory(core)
add_subdirectory(config)
add_subdirectory(sim)
add_subdirectory(net)
add_subdirectory(launch)
