# Take off to 0.5 m, hover 10 s, land.
version: 1
name: hover
description: Hover at 0.5 m for 10 s
start: {x: 0.0, y: 0.0, z: 0.5, yaw: 0.0}
takeoff: {height_m: 0.5, duration_s: 2.0}
landing: {height_m: 0.0, duration_s: 2.5}
segments:
  - {kind: hold, duration_s: 10.0}
