# gcs fly's settings for PX4 SITL firmware with sitl/data/px4-bebop.params
# (`gcs fly --firmware px4` uses this file unless --config is given).
# Only what differs from the embedded config.yaml; every other key keeps its default.
#
# PX4's inner loop (OFFBOARD velocity -> mc_pos_control) obeys its EKF2 height, which follows
# the faulty barometer, and EKF2's vz carries the same fault, as ArduCopter's EKF3 does with its
# rangefinder (sitl/data/arducopter-bebop.gcs.yaml gives the reasoning for each key): y_i from
# the SLAM altitude's rate, the residual detector's J_th 0.1, FTC 1's k_a 0.9 both ways.
preflight:
  vertical_speed: vision
detector:
  name: residual
  params:
    w: [1.0, 0.5]
    j_th: 0.1
controller:
  name: ftc1
  params:
    ka_pos: 0.9
    ka_neg: 0.9
