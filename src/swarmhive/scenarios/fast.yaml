# The paper's swarm with raised speed limits and a level camera. Only what differs from the
# paper profile is given; `swarmhive scenario show --resolved fast` prints the whole.
base: paper
name: fast
description: >-
  The paper's swarm with raised speed limits and a level camera, landing on a
  robot driving a straight line at up to 5 m/s (the MBZIRC vehicle's 15 km/h
  is 4.2 m/s).

controllers:
  crazyflie21:
    max_tilt_rad: 0.26             # 15 deg (2.6 m/s^2, above the robot's 1.5): a steeper
                                   # nose-up brake tips the level camera off the tag
    max_velocity_mps: 7.0          # xyVelMax raised to chase a 5 m/s robot
  leader262:
    max_tilt_rad: 0.26             # 15 deg, as the followers
    max_velocity_mps: 7.0

robot:
  path:
    accel_mps2: 1.5                # 0 to 15 km/h in 2.8 s (a ground vehicle)
    start_delay_s: 1.5             # the robot drives off once the swarm is up at tracking
                                   # height with the tag in view (a launch handshake):
                                   # otherwise a 4-5 m/s robot is out of the camera's ~5 m
                                   # range before the swarm has climbed

# What the ground station is told of the robot: the fast campaign drives at up to 6 m/s.
platform:
  max_speed_mps: 6.0

planner:
  max_velocity_mps: 6.5            # 1.5 x the 4.2 m/s MBZIRC vehicle, to close on it

# The camera looks level. Chasing, the leader pitches nose-down by up to its tilt limit; with
# the paper's 10 deg camera pitch and 20 deg tilt the view's top edge (24.4 deg half vfov) dips
# below the tag, a few degrees under the horizon from 3-4 m behind. Level, with 15 deg tilt,
# the tag stays in view accelerating, braking on arrival (tag 7-14 deg below the horizon) and
# at touchdown.
camera:
  pitch_down_deg: 0.0
