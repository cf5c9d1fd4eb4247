# gcs fly's settings for PX4 SITL firmware with sitl/data/px4-bebop.params
# (`gcs fly --firmware px4` uses this file unless --config is given).
# Only what differs from the embedded config.yaml; every other key keeps its default.
#
# PX4's inner loop (OFFBOARD velocity -> mc_pos_control) obeys its EKF2 height, which follows
# the faulty barometer, and EKF2's vz carries the same fault, as ArduCopter's EKF3 does with its
# rangefinder (sitl/data/arducopter-bebop.gcs.yaml gives the reasoning for each key): y_i from
# the SLAM altitude's rate, the residual detector's J_th 0.1, FTC 1's k_a 0.9 both ways.
# inner_loop: the vertical velocity loop inner_model cancels through is PX4's, not the
# thesis's k_p2 = k_i2 = 10: mc_pos_control's PositionControl::_velocityControl
# (src/modules/mc_pos_control/PositionControl/PositionControl.cpp) is
# acc = MPC_Z_VEL_P_ACC (v_sp - v) + integral of MPC_Z_VEL_I_ACC (v_sp - v), D 0, with the
# defaults 4.0 and 2.0 (multicopter_position_control_gain_params.yaml), on EKF2's vz.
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
inner_loop:
  kp_vz: 4.0
  ki_vz: 2.0
