# The paper's simulation trajectory (Sec. 5.1, Figs. 3-6): x_d = y_d = z_d = 0.5 cos t, psi_d = 0,
# disturbance d_i = 0.5 sin 2t on all six channels, start at rest at the origin.
# It starts below ground (z_d(0) = 0.5 but the ideal model has no floor and z ranges over
# [-0.5, 0.5]), so it is a simulation-only scenario: `cfctl reproduce fig3..fig6` flies it in
# the paper's ideal setting. `paper_sim_flight.yaml` is the same shape lifted to fly.
version: 1
name: paper_sim
description: Paper Sec. 5.1 simulation trajectory (0.5 cos t on x, y, z) in the ideal model
start: {x: 0.5, y: 0.5, z: 0.5, yaw: 0.0}
simulation:
  model: ideal
  disturbance: paper
  initial_state: {x: 0.0, y: 0.0, z: 0.0}
segments:
  - kind: cosine
    duration_s: 10.0
    x: {amplitude: 0.5, omega_radps: 1.0}
    y: {amplitude: 0.5, omega_radps: 1.0}
    z: {amplitude: 0.5, omega_radps: 1.0}
