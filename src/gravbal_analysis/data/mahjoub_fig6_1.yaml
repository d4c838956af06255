# Mahjoub 1990 (thesis, Univ. of Ottawa), Fig. 6.1: minimum global field index (sec. 6.3).
# A planar parallel-drive arm (kind: parallel_drive), read by models/description.py and modelled by
# models/parallel_drive.py. docs/mahjoub.md documents the reading.
#
# GIVEN BY THE THESIS (Fig. 6.1): m1, m2, h1, h2, L1, L2 and phi_g = -1.0.
# Positions: theta_1, theta_2 = absolute angles of the lower and the upper arm from the horizontal
# (rad, positive upwards), both motors at the base (sec. 3.2, appendix C). Base frame: shoulder at
# the origin, the arm in the x-z plane, z up (REP 103), gravity -z. h_i is measured along link i
# from its joint (h < 0: behind the joint).
#
# CHOSEN HERE (the thesis gives no values):
# - payload m_p = 0: eqs. 3.2 and 6.4 give the printed global index -1 only with m_p = 0.
# - torque limits 120 N m for both motors: the thesis gives neither motor constants K_m nor the
#   power P of eqs. 4.1-4.7; it says the two motors of such arms are usually identical (sec. 4.2)
#   and sizes P so that the magnitude index (eq. 4.20) stays below 1 but comes close to it
#   (sec. 4.3.1, Fig. 4.5). For Fig. 3.4's arm the largest holding torque is
#   g0 hypot(A1, A2) = 112.07 N m (both links horizontal), so 120 N m gives a largest magnitude
#   index of 0.934. Chapter 6 keeps the link lengths and motors, so its arms share these limits.
#   The ellipsoid bound sum (tau_i / limit_i)^2 <= 1 is eq. 4.2 with P = 1, K_mi = limit_i.
# - link inertias about the centres of mass I_i = m_i L_i^2 / 12 (uniform slender rods of the
#   links' lengths). They enter M(q) (eq. 5.3) only: never W, the force radius, the payload
#   capacity or the field indices.
kind: parallel_drive
name: mahjoub_fig6_1
description: "Mahjoub 1990 Fig. 6.1: parallel-drive arm, minimum global field index (sec. 6.3)"
gravity: [0.0, 0.0, -9.81]          # m/s^2, base frame
links:                              # 1: lower arm (shoulder-elbow), 2: upper arm (elbow-end)
  - {name: lower_arm, length: 0.50, mass: 20.0, com: -0.20, inertia: 0.4166666666666667}
  - {name: upper_arm, length: 0.70, mass: 8.0, com: 0.30, inertia: 0.32666666666666666}
payload: 0.0                        # m_p, kg, point mass at the end point (eq. 3.2)
actuators:
  names: [theta_1, theta_2]
  torque_limit: [120.0, 120.0]      # N m (chosen, see above)
analysis_region:                    # default region of workspace maps (rad): theta_1 x theta_2 inside
  axes: [theta_1, theta_2]          # the branch theta_2 < theta_1 < theta_2 + pi (sec. 3.2), away
  lower: [0.2, -1.4]                # from its singular edges theta_1 - theta_2 = 0 and pi
  upper: [1.4, -0.2]
  samples: [25, 25]
balancing:                          # chosen here: a point counterweight behind each joint, on the
  counterweight:                    # link's line, sized so that A1 = A2 = 0 (no gravity torque)
    distance: [0.25, 0.25]          # m, behind the shoulder (link 1) and behind the elbow (link 2)
thesis:
  figure: '6.1'
  global_field_index: -1.0            # Fig. 6.1
  local_field_index: 0.0              # sec. 6.3
  note: "A1 = m1 h1 + (m2 + m_p) L1 = 0: tau_1 = 0 in every posture"
