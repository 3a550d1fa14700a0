# The paper's swarm landing on a robot that drives 4 s, stops 4 s, and so on. Only what
# differs from the paper profile is given; `swarmhive scenario show --resolved stop_and_go`.
base: paper
name: stop_and_go
description: >-
  The paper's swarm landing on a robot that drives 4 s, stops 4 s, and so on.

robot:
  path:
    kind: stop_and_go
    stop_period_s: 4.0             # drive 4 s, stand 4 s
