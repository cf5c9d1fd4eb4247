# gcs fly's settings for ArduCopter SITL firmware with sitl/data/arducopter-bebop.parm
# (`gcs fly --config sitl/data/arducopter-bebop.gcs.yaml --url tcp:127.0.0.1:5760 ...`).
# Only what differs from the embedded config.yaml; every other key keeps its default.
#
# The firmware's inner loop (GUIDED velocity -> AC_PosControl) obeys its EKF3 height, which
# follows the faulty rangefinder with a lag, and the EKF's vz carries the same fault. So:
# - y_r stays LOCAL_POSITION_NED's z (the EKF height the inner loop obeys; ArduPilot has no
#   ALTITUDE message), and y_i comes from the SLAM altitude's rate: with the EKF's own vz the
#   residual's rate term d/dt y_r - y_i (thesis eq. 5.18) stays ~0.
# - J_th 0.1 instead of the thesis's 0.2: the EKF passes the fault filtered (its error peaked at
#   0.17 m for a 0.15 m fault on seed 1, J at 0.18), so 0.2 never flagged; in a fault-free
#   hold J stays at 0.02-0.06 (SLAM ~3 mm, the EKF height smooth). W stays Table 5.5's.
preflight:
  vertical_speed: vision
detector:
  name: residual
  params:
    w: [1.0, 0.5]
    j_th: 0.1
# FTC 1's k_a: 0.9 both ways (the product's PRODUCT_KA) instead of Table 5.5's 0.5 / 0.2. The
# firmware's inner loop holds the EKF height, so a fault displaces the vehicle by the EKF's whole
# error (the thesis's Bebop moved less on upward commands, hence its asymmetry; ArduCopter's
# position controller acts alike both ways): k_a ~ 1 cancels it.
controller:
  name: ftc1
  params:
    ka_pos: 0.9
    ka_neg: 0.9
