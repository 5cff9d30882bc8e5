# The paper's experimental step trajectory (Sec. 5.3, Fig. 10-11):
#   z_d = 0.25 m, psi_d = 0,
#   x_d = 0 (0-5 s), 1 (5-15 s), 0 (15-25 s),
#   y_d = 0 (0-10 s), -1 (10-20 s), 0 (20-25 s).
# The firmware's high-level commander takes off to 0.25 m first and lands afterwards.
version: 1
name: paper_step
description: Paper Sec. 5.3 step trajectory at 0.25 m (x 0->1->0, y 0->-1->0, 25 s)
start: {x: 0.0, y: 0.0, z: 0.25, yaw: 0.0}
takeoff: {height_m: 0.25, duration_s: 2.0}
landing: {height_m: 0.0, duration_s: 2.0}
geofence: {x: [-1.5, 2.0], y: [-2.0, 1.5], z: [-0.1, 1.0]}
max_tilt_deg: 35
control_rate_hz: 100
segments:
  - kind: steps
    duration_s: 25.0
    x: [[0.0, 0.0], [5.0, 1.0], [15.0, 0.0]]
    y: [[0.0, 0.0], [10.0, -1.0], [20.0, 0.0]]
    z: [[0.0, 0.25]]
    yaw: [[0.0, 0.0]]
