# The paper's swarm on a world drawn per trial from its seed (docs/scenarios.md, randomize).
# Only world sections are drawn; the ground station is the paper's.
# `swarmhive scenario show --resolved random` prints the whole.
base: paper
name: random
description: >-
  The paper's swarm on a randomized world: path (lines, arcs, circles, S-curves, stop-and-go,
  waypoint routes), the robot's heading, speed, acceleration, start delay, swarm start
  at any bearing, wind, mocap and link noise and latency, camera noise, drawn per trial.

randomize:
  robot:
    kinds: [line, arc, circle, s_curve, stop_and_go, waypoints]
    speed_mps: [0.0, 2.0]          # a campaign's --speeds pins it, condition by condition
    accel_mps2: [0.3, 2.5]         # gentle to a hard brake of a differential drive
    radius_m: [1.0, 6.0]           # arcs, circles and the routes' fillets, no tighter than 1 m
    arc_angle_rad: [0.5, 3.1]
    s_curve_amplitude_m: [0.3, 1.5]   # capped so the crests bend no tighter than 1 m either
    s_curve_wavelength_m: [4.0, 12.0]
    stop_period_s: [1.0, 6.0]      # stop-and-go: drive, then stand, each this long
    start_delay_s: [0.0, 3.0]
    stop_for_good_prob: 0.1        # a robot that brakes and stands still from stop_at_s on
    stop_at_s: [2.0, 15.0]
    leg_count: [2, 5]              # a route of 2 to 5 straight legs
    leg_m: [2.0, 8.0]
    turn_rad: [0.3, 2.0]           # left or right at each corner
    heading_rad: [-3.14159, 3.14159]   # the robot's heading at t=0
  start:
    distance_m: [1.0, 5.0]         # from the robot, to the middle of the swarm's line
    bearing_rad: [-3.14159, 3.14159]   # behind (pi), beside (+-pi/2) or ahead (0)
  wind:
    mean_mps: [0.0, 4.0]           # from any direction
    gust_intensity_mps: [0.0, 1.5] # Dryden sigma
  mocap:
    position_noise_m: [0.0002, 0.003]   # a Vicon's 0.5 mm to a poorly calibrated room
    attitude_noise_rad: [0.0005, 0.01]
    latency_s: [0.002, 0.03]
  link:
    command_drop_prob: [0.0, 0.05] # per command packet
    command_latency_s: [0.002, 0.03]
    detection_link_mean_s: [0.002, 0.03]  # the leader's detections to the ground station
  camera_sensor:
    noise_std: [0.5, 6.0]          # grey levels (0-255)
    defocus_sigma_px: [0.0, 0.8]
