# The paper's experiment (Gupta et al., SwarmHive), as a calibrated simulation profile.
# Units SI, angles in radians unless a key says _deg. Every key is optional except
# vehicles and drones; unknown keys are errors. See docs/scenarios.md.
name: paper
description: >-
  One 0.262 kg leader with a forward camera and two 0.032 kg Crazyflie 2.1 followers land in
  a Delta formation on a differential-drive robot (pad at 0.70 m) driving a straight line.

vehicles:
  crazyflie21:
    mass_kg: 0.032                 # paper, section IV: Crazyflie 2.1 with 240 mAh 1S battery
    arm_length_m: 0.046            # Bitcraze datasheet: 92 mm motor-to-motor diagonal
    body_radius_m: 0.07            # arm + 23 mm prop radius, rounded up
    inertia_kgm2: [1.657e-5, 1.666e-5, 2.926e-5]   # Landry 2015 (MIT thesis), CF2 identification
    thrust_coeff: 2.3e-8           # rotorpy crazyflie_params (14.5 g at 2500 rad/s; Foerster 2015)
    torque_coeff: 7.8e-10          # rotorpy crazyflie_params (Foerster 2015)
    rotor_speed_max_rad_s: 2500.0  # rotorpy crazyflie_params: T/W = 0.575 N / 0.314 N = 1.83
    motor_time_constant_s: 0.03    # assumption: coreless 7x16 motor rise; rotorpy's 0.072 s
                                   # (Eschmann 2024) lumps the ESC-less PWM path and is slower
    rotor_radius_m: 0.0225         # 45 mm props
    drag_coeff: [0.0068, 0.0068, 0.0076]   # Foerster 2015 rotor drag K_aero x sum of hover
                                           # rotor speeds (4 x 1850 rad/s)
  # The leader is not a stock airframe: the paper gives only its mass (0.262 kg with a 450 mAh
  # 3S battery, a Crazyflie 2.1 as flight controller, a Pi 4 and a camera). We sized it as the
  # smallest frame that carries a Pi 4 (85 x 56 mm board): 160 mm motor-to-motor diagonal with
  # 3-inch (76 mm) props, which just clear each other (113 mm between adjacent motors).
  leader262:
    mass_kg: 0.262                 # paper, section IV: with 450 mAh 3S battery, Pi 4 and camera
    arm_length_m: 0.08             # 160 mm diagonal frame carrying the Pi 4
    body_radius_m: 0.12            # arm + 38 mm (3-inch) prop radius
    # Point-mass estimate: 4 motors+props 30 g at 80 mm, 35 g of arms, and a 197 g central stack
    # (Pi, battery, FC, camera, wiring) as an 85 x 56 x 50 mm box.
    inertia_kgm2: [2.5e-4, 3.0e-4, 4.5e-4]
    # 3-inch prop on 1104-class motors at 3S: T = C_T rho n^2 D^4 with C_T ~ 0.12 gives
    # 1.2e-7 N/(rad/s)^2, 1.47 N per rotor at 3500 rad/s (~33 krpm): T/W = 5.9 N / 2.57 N = 2.3,
    # hover at 2310 rad/s (44 % of max thrust), margin for the tilts the controller allows.
    thrust_coeff: 1.2e-7
    torque_coeff: 1.8e-9           # k_m / k_f = 0.015 m: C_Q / C_T x D for a 3-inch prop
    rotor_speed_max_rad_s: 3500.0
    motor_time_constant_s: 0.03    # small brushless motor with ESC, 20-40 ms rise
    rotor_radius_m: 0.038
    drag_coeff: [0.03, 0.03, 0.035]   # Crazyflie values scaled by rotor disc area x tip speed
    camera_mount_m: [0.06, 0.0, 0.03]   # Pi camera at the front, 3 cm above the feet

# Onboard controller gains per vehicle type (sim.controller). The controller works in
# accelerations (the mixer divides by mass and inertia), so one set of gains suits both: the
# Crazyflie firmware PID defaults in SI (see config.ControllerGains).
controllers:
  crazyflie21:
    kp_pos: [2.0, 2.0, 2.0]
    kp_vel: [4.6, 4.6, 7.0]
    ki_vel: [0.17, 0.17, 2.0]
    kp_att: [8.0, 8.0, 4.0]
    kp_rate: [25.0, 25.0, 15.0]
    max_tilt_rad: 0.35             # firmware rpLimit 20 deg
    max_velocity_mps: 2.5          # firmware xyVelMax, raised from 1 m/s by the ground station
  leader262:
    kp_pos: [2.0, 2.0, 2.0]
    kp_vel: [4.6, 4.6, 7.0]
    ki_vel: [0.17, 0.17, 2.0]
    kp_att: [8.0, 8.0, 4.0]
    kp_rate: [25.0, 25.0, 15.0]
    max_tilt_rad: 0.35
    max_velocity_mps: 2.5

drones:
  - {name: leader, role: leader, vehicle: leader262}
  - {name: follower_2L, role: follower, vehicle: crazyflie21}
  - {name: follower_3R, role: follower, vehicle: crazyflie21}

robot:
  path:
    kind: line
    speed_mps: 0.0                 # set per condition by the campaign (--speeds) or --speed
    accel_mps2: 1.0                # a differential drive reaches 1.5 m/s in 1.5 s
    start_delay_s: 0.0             # the robot drives off as the swarm takes off

planner:
  # The paper limits the drones' speed "to prevent the crash" (section IV-C): 2 m/s lets the
  # swarm close on a 1.5 m/s robot from 4 m behind in about 10 s.
  max_velocity_mps: 2.0

vision:
  latency:
    # The calibration's one free figure (docs/calibration.md): the Pi 4's
    # compute per frame. 30 ms for a full-frame AprilTag 3 search and 18 ms in tracking mode
    # (ROI detection, pose, flow, hand-off, publishing) put every speed of Table I within 30 %
    # of the paper; the per-step derivation is in swarmhive/vision/latency.py.
    full_frame_compute_mean_s: 0.030
    roi_compute_mean_s: 0.018
