# The paper's swarm landing on a robot that drives left circles. Only what differs from the
# paper profile is given; `swarmhive scenario show --resolved circle` prints the whole.
base: paper
name: circle
description: >-
  The paper's swarm landing on a robot that drives left circles
  of 2 m radius (speed set by the campaign's --speeds).

robot:
  path:
    kind: circle
    radius_m: 2.0                  # a 2 m circle: 0.5 m/s^2 centripetal at 1 m/s
