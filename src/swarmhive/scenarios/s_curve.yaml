# The paper's swarm landing on a robot that drives an S-curve. Only what differs from the
# paper profile is given; `swarmhive scenario show --resolved s_curve` prints the whole.
base: paper
name: s_curve
description: >-
  The paper's swarm landing on a robot that drives an S-curve
  y = 1 m sin(2 pi x / 6 m).

robot:
  path:
    kind: s_curve
    s_curve_amplitude_m: 1.0       # 1 m either side
    s_curve_wavelength_m: 6.0      # one period per 6 m
