# A leader and four Crazyflie followers landing side by side. Only what differs from the paper
# profile is given; `swarmhive scenario show --resolved swarm5` prints the whole.
base: paper
name: swarm5
description: >-
  A leader and four Crazyflie followers landing side by side in a
  line on a pad sized for five.

drones:                            # a list replaces the base's whole list
  - {name: leader, role: leader, vehicle: leader262}
  - {name: follower_2L, role: follower, vehicle: crazyflie21}
  - {name: follower_3R, role: follower, vehicle: crazyflie21}
  - {name: follower_4L, role: follower, vehicle: crazyflie21}
  - {name: follower_5R, role: follower, vehicle: crazyflie21}

# A pad for 5 drones, side by side across the pad as the paper's three (the 'line' layout keeps
# the leader's view of the tag clear).
pad:
  layout: line
  slot_spacing_m: 0.28             # as the paper profile: 9 cm clearance leader-follower
  radius_m: 0.72                   # outer slot at 0.56 m + the leader's 0.12 m
                                   # radius (any drone may take any slot) + 4 cm
tag:
  position_m: [0.70, 0.0, 0.11]    # the tag stays at the pad's front edge
