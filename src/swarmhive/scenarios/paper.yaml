# The paper's experiment (Gupta et al., SwarmHive), as a calibrated simulation profile.
# Units SI, angles in radians unless a key says _deg. Every key is optional except
# vehicles and drones; unknown keys are errors. See README "Scenario files".
name: paper
description: >-
  One 0.262 kg leader with a forward camera and two 0.032 kg Crazyflie 2.1 followers land in
  a Delta formation on a differential-drive robot (pad at 0.70 m) driving a straight line.

vehicles:
  crazyflie21:
    mass_kg: 0.032                 # paper, section IV: Crazyflie 2.1 with 240 mAh 1S battery
    arm_length_m: 0.046            # Bitcraze datasheet: 92 mm motor-to-motor diagonal
    body_radius_m: 0.07            # arm + 23 mm prop radius, rounded up
    inertia_kgm2: [1.657e-5, 1.666e-5, 2.926e-5]   # Foerster 2015, CF2.0 identification
    thrust_coeff: 2.3e-8           # rotorpy crazyflie_params (14.5 g at 2500 rad/s)
    torque_coeff: 7.8e-10          # rotorpy crazyflie_params (Foerster 2015)
    rotor_speed_max_rad_s: 2500.0  # rotorpy crazyflie_params
    motor_time_constant_s: 0.03    # rise of 7x16 mm coreless motors; see README Vehicle models
    rotor_radius_m: 0.0225         # 45 mm props
    drag_coeff: [0.01, 0.01, 0.015]   # N/(m/s): Foerster 2015 order of magnitude
  leader262:
    mass_kg: 0.262                 # paper, section IV: with 450 mAh 3S battery, Pi 4 and camera
    arm_length_m: 0.08             # 160 mm diagonal frame carrying the Pi 4
    body_radius_m: 0.12            # arm + 38 mm (3-inch) prop radius
    inertia_kgm2: [6.0e-4, 6.0e-4, 1.1e-3]   # point masses of battery, Pi and motors
    thrust_coeff: 1.2e-7           # 3-inch prop: ~1.47 N at 3500 rad/s, T/W 2.3
    torque_coeff: 2.4e-9           # k_m / k_f = 0.02 m, typical of small props
    rotor_speed_max_rad_s: 3500.0
    motor_time_constant_s: 0.03
    rotor_radius_m: 0.038
    drag_coeff: [0.04, 0.04, 0.06]
    camera_mount_m: [0.06, 0.0, 0.01]   # Pi camera at the front of the frame

drones:
  - {name: leader, role: leader, vehicle: leader262}
  - {name: follower_2L, role: follower, vehicle: crazyflie21}
  - {name: follower_3R, role: follower, vehicle: crazyflie21}
