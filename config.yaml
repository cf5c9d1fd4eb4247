# Embedded default configuration (validated on load: `gcs config check [FILE]`).
# SI units, world frame z up (converted to MAVLink NED only at the link boundary).
seed: 0

vehicle:                      # the airframe (also what the diagnoser and the scenarios take)
  name: bebop-2               # Parrot Bebop 2
  dynamics: rigid_body        # rigid_body (6-DOF) | reduced_z (thesis eq. 5.8/5.9)
  mass_kg: 0.5
  arm_length_m: 0.12
  rotor_radius_m: 0.0762
  n_rotors: 4                 # the SITL flies an X quad
  inertia_kg_m2: [0.0022, 0.0022, 0.004]
  thrust_to_weight: 2.5
  torque_to_thrust_m: 0.016
  motor_time_constant_s: 0.02
  gravity_m_s2: 9.81
  rest_height_m: 0.05         # centre of mass and rotor hubs above ground when landed
  imu_accel_noise_m_s2: 0.05
  imu_gyro_noise_rad_s: 0.002
  baro_noise_pa: 1.0

world:
  boxes: []                   # e.g. [{x_min_m: 1, x_max_m: 2, y_min_m: -0.5, y_max_m: 0.5, height_m: 0.7}]
  ceiling_m: null
  floor_texture: procedural   # procedural (seeded) or an image file path
  texture_size_m: 8.0
  texture_px_per_m: 400.0     # 400: enough ORB corners down to 0.3 m height

ground_effect:                # plugins.ground_effect: `gcs plugins` lists them
  name: thesis                # eq. (5.36), R = 4 r
  params: {}

effects: []                   # other effects, e.g. [{name: linear_drag, params: {coefficient: 0.1}}]

altimeter:
  period_s: 0.2               # Bebop 2 publishes its altitude every 0.2 s
  noise_m: 0.002
  range_weight: 0.9           # fusion weight of the downward range sensor vs barometer
  fault:
    name: stochastic_ge
    params: {}

inner_loop:
  rate_hz: 100.0
  kp_vz: 10.0                 # thesis: k_p2 = k_i2 = 10
  ki_vz: 10.0
  max_vz_m_s: 1.0
  max_vxy_m_s: 1.0
  max_tilt_deg: 25.0
  kp_vxy: 2.0
  ki_vxy: 0.5
  kp_att: 8.0
  kp_rate: 0.15
  max_yaw_rate_deg_s: 90.0
  attitude_rate_hz: 500.0
  kp_yaw_rate: 0.1
  flow_pos_noise_m: 0.005     # noise of the autopilot's own x-y estimate (optical flow)
  flow_vel_noise_m_s: 0.01

camera:
  enabled: true
  width_px: 320
  height_px: 240
  hfov_deg: 70.0
  pitch_deg: -83.0            # from the horizon, as on the thesis's Bebop 2
  roll_deg: 0.0               # mount: about the optical axis, then
  yaw_deg: 0.0                # about the body z axis
  calibration_file: null      # lens: OpenCV / ROS camera_info YAML (gcs calibrate writes one)
  rate_hz: 15.0
  jpeg_quality: 70
  noise_std: 2.0
  motion_blur: false
  color: gray                 # gray | bgr
  exposure_s: 0.01
  offset_body_m: [0.0, 0.0, 0.0]
  fec_parity_fraction: 0.5    # parity chunks per data chunk (0 = off); frames survive 20 % loss
  header_copies: 3            # trigger + handshake sent 3 times (docs/image-protocol.md, Parity)
  rtp_url: null               # e.g. udp://127.0.0.1:5600: also stream RTP H.264 (PyAV, extra 'video'),
  rtp_bitrate_bps: 1500000    # announced as VIDEO_STREAM_INFORMATION by camera component 100
  mavlink_images: true        # the MAVLink image protocol (false: RTP only, a lighter link)

front_camera:                 # second camera, MAVLink component 101 (MAV_COMP_ID_CAMERA2):
  enabled: false              # the forward view of the optical-flow GE detector (thesis 5.3)
  width_px: 160
  height_px: 120
  hfov_deg: 70.0
  pitch_deg: -15.0
  roll_deg: 0.0
  yaw_deg: 0.0
  calibration_file: null
  rate_hz: 20.0
  jpeg_quality: 70
  noise_std: 2.0
  motion_blur: false
  color: gray
  exposure_s: 0.01
  offset_body_m: [0.0, 0.0, 0.0]
  fec_parity_fraction: 0.5
  header_copies: 3
  rtp_url: null
  rtp_bitrate_bps: 1500000
  mavlink_images: true

autopilot:
  personality: px4            # px4 | ardupilot
  system_id: 1
  component_id: 1
  urls: ["udpout://127.0.0.1:14540", "udpout://127.0.0.1:14550"]
  unhealthy_sensors: []      # e.g. [ABSOLUTE_PRESSURE]: SYS_STATUS reports them unhealthy, arming refused
  takeoff_altitude_m: 1.0
  takeoff_speed_m_s: 0.5
  land_speed_m_s: 0.4
  home_lat_deg: 47.397742
  home_lon_deg: 8.545594
  home_alt_amsl_m: 488.0
  signing_key_hex: null   # MAVLink 2 signing key (64 hex digits); unsigned input is then rejected
  failsafe:
    com_of_loss_t_s: 1.0      # PX4 COM_OF_LOSS_T
    hold_before_land_s: 2.0
    guid_timeout_s: 3.0       # ArduPilot GUID_TIMEOUT
    offboard_loss_action: land
    disarm_after_land_s: 2.0
    disarm_preflight_s: 10.0
  stream_rates_hz:            # simulation-time rates; clients change them with SET_MESSAGE_INTERVAL
    HEARTBEAT: 1.0
    SYS_STATUS: 1.0
    ATTITUDE: 50.0
    LOCAL_POSITION_NED: 30.0
    ALTITUDE: 10.0
    DISTANCE_SENSOR: 10.0
    SCALED_PRESSURE: 10.0
    HIGHRES_IMU: 50.0
    EXTENDED_SYS_STATE: 2.0
    HOME_POSITION: 0.5
    SIM_STATE: 30.0           # simulator ground truth
    NAMED_VALUE_FLOAT: 30.0   # ALT_DELTA: the true altimeter fault (simulator only)

clock:
  mode: realtime              # realtime | lockstep
  speed_factor: 1.0
  physics_dt_s: 0.001
  gcs_latency_s: null         # e.g. 0.015: the SITL waits for gcs fly's FRAME_ACK (tests on busy machines)

link:
  url: udpin://0.0.0.0:14540
  backend: pymavlink          # pymavlink | mavsdk
  target_system: 1
  target_component: 1
  own_system: 246            # not 255/190 (QGroundControl); ArduPilot's FS_GCS watches MAV_GCS_SYSID only
  own_component: 190
  heartbeat_timeout_s: 5.0
  signing_key_hex: null
  signing_key_file: null      # MAVLink 2 signing key in a file (64 hex digits), never logged or recorded
  signing_setup: false        # true: give the vehicle the key at connect (SETUP_SIGNING, disarmed only)
  camera_components: [100, 101]   # components of the vehicle's system whose image stream is taken

slam:
  n_features: 300             # 300 x 4 levels: 0.73x the track time of 600 x 6, same ATE (bench_slam_budget)
  track_width_px: null        # e.g. 320 for a 640x480 camera: track at that pyramid level (docs/slam-real-sizes.md)
  camera_file: null           # the SLAM's camera (OpenCV/ROS YAML | pinhole); null: camera section
  init_altitude_m: 1.0
  scale_source: range_sensor  # range_sensor (downward DISTANCE_SENSOR, else y_r) | altitude (y_r)
  keyframe_translation_m: 0.15
  min_inliers: 25
  refine: true                # local bundle adjustment over the newest keyframes (bench_slam: table-pass ATE 0.47/0.34 cm vs 0.99/0.66, hover not worse)
  n_levels: 4
  scale_factor: 1.2
  fast_threshold: 12
  match_radius_px: 8.0
  reprojection_px: 2.0
  ransac_iterations: 50
  keyframe_inlier_ratio: 0.6
  min_parallax_deg: 1.0
  refine_window: 5
  max_keyframes: 50           # keyframe budget: the most redundant one is forgotten beyond it (flat memory)
  tilt_prior_deg: 0.5

detector:
  name: residual              # eq. (5.18)-(5.20)
  params: {}

controller:
  name: ftc1                  # pd | ftc1 | ftc2 | multi
  params: {}

safety:                       # applied after the controller plugin; cannot be bypassed
  min_altitude_m: 0.15
  max_altitude_m: 3.0
  max_vz_m_s: 0.5
  max_vxy_m_s: 0.5
  setpoint_rate_hz: 20.0
  vision_timeout_s: 0.5
  link_timeout_s: 1.0
  land_timeout_s: 3.0

preflight:                    # gcs fly checks these before it arms (vehicle seconds)
  stream_window_s: 2.0        # stream rates measured over this window
  min_rate_hz: 2.0            # a stream slower than this counts as missing
  min_stream_rate_fraction: 0.5  # below this fraction of the rate asked for, a stream was lowered
                                 # (router, other GCS, slow link): refused if the control loop
                                 # uses it (stream_rate_action), else warned; asked again in flight
  stream_rate_action: refuse     # refuse | warn
  stream_hold_s: 24.0            # vehicle at --url: rates watched this long before arming
                                 # (MAVProxy re-sends its --streamrate every 15 s;
                                 # a fall is seen within 2 windows)
  health_timeout_s: 60.0      # SYS_STATUS / EKF_STATUS_REPORT / ESTIMATOR_STATUS health
  origin_wait_s: 15.0         # ArduPilot: wait this long for a GPS before SET_GPS_GLOBAL_ORIGIN
  min_battery_percent: 20.0
  frame_window_s: 2.0
  min_frame_rate_fraction: 0.5   # of camera.rate_hz
  max_ground_altitude_m: 0.3     # |y_r| on the ground (the altimeter sets SLAM's scale)
  min_contrast: 8.0              # grey levels (blurred std): below it the floor has no texture
  vertical_speed: autopilot      # y_i: autopilot (its vz) | vision (d/dt of the SLAM altitude):
                                 # a real EKF fuses the faulty height into vz as into z, so
                                 # d/dt y_r - y_i of eq. (5.18) stays ~0 (ArduCopter firmware)

scenario:                     # bebop-hover: thesis Table 5.5 set-up
  name: bebop-hover
  start_altitude_m: 1.0
  reference_m: 0.48
  duration_s: 30.0
  outer_period_s: 0.05
  vision_noise_m: 0.003       # in-process twin only (gcs sim): the flown mission uses real SLAM
  vision_delay_s: 0.05
  vision_period_s: 0.06666666666666667  # 1/15 s
  vision_jitter_s: 0.02

rerun:
  mode: file                  # off | spawn | connect | file
  address: null
  camera_every_n: 1           # record every n-th received frame (~15 MB/min at 1, ~9 at 2)

record:
  directory: runs
  images: tlog                # tlog (image packets in the .tlog) | side_file (JPEGs in flight.mjpeg: 0.64x the bytes)
