# A leader and nine Crazyflie followers landing in rings around the leader. Only what differs
# from the paper profile is given; `swarmhive scenario show --resolved swarm10` prints the whole.
base: paper
name: swarm10
description: >-
  A leader and nine Crazyflie followers landing in rings around
  the leader on a pad sized for ten.

drones:                            # a list replaces the base's whole list
  - {name: leader, role: leader, vehicle: leader262}
  - {name: follower_2L, role: follower, vehicle: crazyflie21}
  - {name: follower_3R, role: follower, vehicle: crazyflie21}
  - {name: follower_4L, role: follower, vehicle: crazyflie21}
  - {name: follower_5R, role: follower, vehicle: crazyflie21}
  - {name: follower_6L, role: follower, vehicle: crazyflie21}
  - {name: follower_7R, role: follower, vehicle: crazyflie21}
  - {name: follower_8L, role: follower, vehicle: crazyflie21}
  - {name: follower_9R, role: follower, vehicle: crazyflie21}
  - {name: follower_10L, role: follower, vehicle: crazyflie21}

# A pad for 10 drones, in rings around the leader (the 'disc' layout: 6 at 0.28 m, 3 at
# 0.56 m). The renderer does not draw drones, so the two slots ahead of the leader do not hide
# the tag in simulation; on a real pad they would.
pad:
  layout: disc
  slot_spacing_m: 0.28             # as the paper profile: 9 cm clearance leader-follower
  radius_m: 0.72                   # outer slot at 0.56 m + the leader's 0.12 m
                                   # radius (any drone may take any slot) + 4 cm
tag:
  position_m: [0.70, 0.0, 0.11]    # the tag stays at the pad's front edge
