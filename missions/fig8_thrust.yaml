# Paper Fig. 8: control input u1 of FTDO-FTSMC vs the switching fixed-time SMC of ref. [15],
# z(0) = -1, z_d = 1, v_z(0) = 0, d_z = 0.5 sin 2t, both tuned to a 4 s bound (ideal model).
version: 1
name: fig8_thrust
description: Paper Fig. 8 thrust comparison, z -1 -> 1 under d_z = 0.5 sin 2t (ideal model)
start: {x: 0.0, y: 0.0, z: 1.0, yaw: 0.0}
simulation:
  model: ideal
  disturbance: paper_z
  initial_state: {z: -1.0}
segments:
  - {kind: hold, duration_s: 6.0}
