# A 1 m square at 0.5 m with minimum-jerk moves between corners.
version: 1
name: square
description: 1 m square at 0.5 m, minimum-jerk waypoints
start: {x: 0.0, y: 0.0, z: 0.5, yaw: 0.0}
takeoff: {height_m: 0.5, duration_s: 2.0}
landing: {height_m: 0.0, duration_s: 2.5}
segments:
  - kind: waypoints
    smoothing: min_jerk
    points:
      - {x: 1.0, duration_s: 3.0}
      - {y: 1.0, duration_s: 3.0}
      - {x: 0.0, duration_s: 3.0}
      - {y: 0.0, duration_s: 3.0}
  - {kind: hold, duration_s: 2.0}
