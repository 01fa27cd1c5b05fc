"""Applications on top of the library: the teleoperation app (browser view), the
bead task, the demo, bead-scene layout and replay of recorded trajectories."""
