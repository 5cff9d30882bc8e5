# The paper's Tables 1–3 for the Crazyflie 2.0 + Flow deck v2 flight (Sec. 5.2–5.3).
# Units: SI. Firmware names: group ctrlFtsmc (see cfctl.params.FIRMWARE_NAMES).
# Note: with the Sec. 5.1 disturbance 0.5 sin 2t (L = 1) k3 = k6 = 4 sits exactly on the
# boundary of k3 > 4 L1 (Theorems 1 and 3), so loading warns; `cfctl bounds` shows all terms.
version: 1
name: paper
description: FTDO-FTSMC gains of Tables 1-3; mass of a CF2.0 with battery and Flow deck v2
vehicle:
  mass_kg: 0.029            # CF2.0 + Flow deck (firmware CF_MASS for CF2); the ideal reproduction uses 0.027
  inertia_kgm2:             # Table 1 (x and y are swapped relative to Förster's identification; 0.5 %)
    xx: 1.66556e-5
    yy: 1.65717e-5
    zz: 2.92617e-5
position_observer:          # Table 2, eqs (12)-(13)
  k1: 3.0
  k2: 0.5
  k3: 4.0
  mu1: 0.5
  lambda1: 2.0
  y0: zero                  # Y1(0) = 0 as in (13); "error" starts with Y1(0) = e_v(0)
attitude_observer:          # Table 2, eqs (38)-(39)
  k4: 3.0
  k5: 0.5
  k6: 4.0
  mu2: 0.5
  lambda2: 2.0
  y0: zero
position_controller:        # Table 3, eqs (25)-(28)
  alpha1: 5.0
  beta1: 0.1
  alpha2: 2.0
  beta2: 1.0
  m1: 5
  n1: 3
  p1: 3
  q1: 5
  # sat(e_p/0.05) instead of sgn(e_p) in (25) for flight: S1 jumps by 2*alpha1*beta1^1.5 =
  # 0.32 m/s where e_p crosses 0, which with the attitude loop's lag leaves a 3-5 cm limit
  # cycle (measured in SITL host mode; README "Reproducing the paper"). 0 = sgn(e_p) as printed;
  # `cfctl reproduce` always uses the printed law.
  boundary_layer_m: 0.05
attitude_controller:        # Table 3, eqs (43)-(47)
  alpha3: 0.25
  beta3: 2.0
  alpha4: 2.0
  beta4: 1.0
  m2: 5
  n2: 3
  p2: 3
  q2: 5
  boundary_layer_rad: 0.05  # sat(e/0.05) in (43) for flight (same reason as above); 0 = sgn
rates:
  position_hz: 100          # firmware POSITION_RATE; host mode default
  attitude_hz: 500          # firmware ATTITUDE_RATE (onboard mode)
command_filter:             # second-order filter giving Θ_d, dΘ_d/dt, d²Θ_d/dt² (paper silent)
  # 30 rad/s for flight: with the ~70 ms motor lag of a CF2.0, 100 rad/s asks for Θ̈_d
  # feed-forward the motors cannot deliver and the attitude loop diverges in onboard mode
  # (SITL, 1 m step); 30 rad/s tracks it. `cfctl reproduce` uses its own 100 rad/s.
  omega_radps: 30.0
  zeta: 1.0
limits:
  max_tilt_deg: 15.0        # onboard, the attitude law overshoots a 20° command by ~14° with the motor lag; 15° peaks at ~26°
  max_thrust_n: 0.48        # firmware map: 4 x 0.12 N
  min_u3_mps2: 0.5          # guard u~3 > 0 in (10)
  max_torque_nm: [0.01, 0.01, 0.005]
host:
  yaw_kp: 2.0
  max_yawrate_dps: 200.0
disturbance_bounds:         # |d'_i| <= L (Assumptions 1 and 3) used for the theorem checks
  L1: 1.0
  L2: 1.0
