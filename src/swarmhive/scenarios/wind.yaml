# The paper's swarm on the straight line in a 3 m/s mean wind. Only what differs from the
# paper profile is given; `swarmhive scenario show --resolved wind` prints the whole.
base: paper
name: wind
description: >-
  The paper's swarm on the straight line in a 3 m/s mean wind
  with Dryden gusts, acting on every drone.

# 3 m/s mean wind from the front-left (a quartering headwind against the robot's +x heading)
# with 1 m/s Dryden gusts (MIL-F-8785C 'light to moderate' near the ground is sigma = 0.1 x the
# wind at 6 m: about 1 m/s for a 10 m/s day; we take 1 m/s over 3 m/s).
wind:
  mean_mps: [-2.6, -1.5, 0.0]      # |v| = 3.0 m/s
  gust_intensity_mps: 1.0
  gust_length_scale_m: 10.0        # L at ~1 m altitude
