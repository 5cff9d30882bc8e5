# Paper Fig. 7: x(0) = 0, x_d = 1, v_x(0) = 9 m/s; gains tuned so the settling-time bound is 4 s
# (`cfctl bounds --target 4`). Ideal model: `cfctl reproduce fig7` flies all three cases.
version: 1
name: fig7_vx9
description: Paper Fig. 7 convergence case, x 0 -> 1 with v_x(0) = 9 m/s (ideal model)
start: {x: 1.0, y: 0.0, z: 0.0, yaw: 0.0}
simulation:
  model: ideal
  disturbance: none
  initial_state: {x: 0.0, vx: 9}
segments:
  - {kind: hold, duration_s: 6.0}
