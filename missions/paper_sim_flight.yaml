# The paper's simulation trajectory (Sec. 5.1) made flyable: 0.5 cos t on x and y, and
# 0.25 cos t around 0.6 m on z so it stays above the floor. With disturbance "paper" in the SITL.
version: 1
name: paper_sim_flight
description: Paper Sec. 5.1 cosine trajectory lifted to fly (x, y 0.5 cos t; z 0.6 + 0.25 cos t)
start: {x: 0.5, y: 0.5, z: 0.85, yaw: 0.0}
takeoff: {height_m: 0.5, duration_s: 2.0}
landing: {height_m: 0.0, duration_s: 2.5}
simulation:
  disturbance: paper
segments:
  - kind: waypoints
    points:
      - {x: 0.5, y: 0.5, z: 0.85, duration_s: 2.0}
  - kind: cosine
    duration_s: 12.566
    x: {amplitude: 0.5, omega_radps: 1.0}
    y: {amplitude: 0.5, omega_radps: 1.0}
    z: {amplitude: 0.25, omega_radps: 1.0, offset: 0.6}
