# Parameters of the roll_estimator node; docs/PARAMETERS.md lists every parameter. The values here
# are the schema's defaults. Load with: --ros-args --params-file config/roll_estimator.yaml
roll_estimator:
  ros__parameters:
    # Height sensors, comma-separated (a string: the schema has no string arrays); each subscribes
    # sensor_topic_prefix + name and expects frame sensor_frame_prefix + name.
    sensor_names: "left,right"  # read-only
    # Lateral position of each sensor from the boom centre, +y left, in sensor_names order (13 m: 1
    # m in from the tips of the 28 m boom, docs/MODEL.md).
    sensor_positions_m: [13.0, -13.0]  # [m], each in [-50, 50]
    # Sensor input topic = this + name (sensor_msgs/Range).
    sensor_topic_prefix: "/boom/height/"  # read-only
    # Expected header.frame_id = this + name; another frame is INVALID.
    sensor_frame_prefix: "boom_height_"  # read-only
    # Roll estimate output (boom_msgs/RollEstimate).
    output_topic: "/boom/roll"  # read-only
    # rate of the decimated copy of the roll estimate on <topic>/view, for the live view (first
    # message in each 1/rate interval of stamp time, sent in batches of 0.2 s of stamp time; sent
    # only while subscribed; 0 = none; docs/LIVE_VIEW.md).
    view_rate_hz: 50.0  # [Hz], in [0, 1000]
    # Publish the DiagnosticStatus reports every N periods (and on every change).
    diagnostics_every_pairs: 2000  # in [1, 1000000000]
    # No message from a sensor for longer than this: NO_COMMUNICATION; shorter gaps reuse its last
    # good reading (20 periods at 2 kHz; the lasers update at the control rate, a 100 Hz sensor
    # needs >= 0.01).
    sensor_timeout_s: 0.01  # [s], in [0, 10]
    # Longest hold of the last good roll; then valid = false and the controller holds the valve at
    # null (docs/SAFETY.md: about 0.4 deg of target roll at the 1.9 deg/s of test 1).
    hold_max_s: 0.2  # [s], in [0, 10]
    # With one good sensor left, estimate the roll from it and the centre height of the last fit
    # through two (error: the change of the centre height over the sensor's lever, 0.44 deg per
    # 0.1 m at 13 m) for at most this long after that fit; then hold and go invalid. 0 = off
    # (docs/SAFETY.md).
    single_sensor_max_s: 5.0  # [s], in [0, 3600]
    # Lowest plausible reading: below it OUT_OF_RANGE (the laser's near limit).
    min_height_m: 0.05  # [m], in [0, 100]
    # Highest plausible reading: above it OUT_OF_RANGE (above the highest working position of a
    # sprayer boom, about 2.5 m, with margin).
    max_height_m: 4.0  # [m], in [0, 100]
    # Noise sigma of a working height sensor (Banner LTF12 repeatability 1 mm as 2 sigma): sets the
    # spike allowance.
    height_noise_std_m: 0.0005  # [m], in [0, 0.1]
    # Fastest possible boom roll relative to the target (2x the 0.42 rad/s of a 10 deg platform roll
    # at the 0.225 Hz suspension mode): a faster jump is a SPIKE.
    max_roll_rate_rad_s: 1.0  # [rad/s], in (0, 100]
    # Fastest possible common height change (boom or target heave) allowed by the spike test.
    max_height_rate_m_s: 1.0  # [m/s], in [0, 100]
    # Within stuck_band_m of one value for longer than this: STUCK; 0 = off (needed for a noise-free
    # sensor; docs/SAFETY.md).
    stuck_time_s: 0.1  # [s], in [0, 100]
    # Interval between the height sensors' new readings when they update more slowly than they are
    # read (an output held between updates: 0.1 s for 10 Hz ultrasonic sensors); the spike test
    # gives a jump at least this long to build up. 0: a new reading every period (the lasers).
    sensor_update_period_s: 0.0  # [s], in [0, 10]
    # Band of 'the same value' for STUCK, and the quantisation allowance of the spike test (one 0.1
    # mm step of the simulated laser).
    stuck_band_m: 0.0001  # [m], in [0, 0.1]
    # With 3 or more good sensors, a line-fit residual beyond this is a SPIKE (a tenth of the 0.5 m
    # nozzle height).
    outlier_residual_m: 0.05  # [m], in (0, 10]
    # A stamp further ahead of the node clock is INVALID (clock offsets between computers, 40
    # periods).
    stamp_future_tolerance_s: 0.02  # [s], in [0, 10]
    # A stamp further behind the node clock is INVALID (transport delay allowance).
    stamp_max_age_s: 0.2  # [s], in [0, 100]
    # Wall time a period waits for a silent sensor before it completes without it (must stay below
    # plant_sim's lockstep_timeout_s, 1 s).
    pairing_timeout_s: 0.25  # [s], in [0.001, 10]
    # The installation's key file of the authenticated valve links (docs/SECURITY.md; make one with
    # `boom-params keygen PATH`, mode 0600); '' = links without a key: commands are taken from any
    # node on the domain, which the node reports at start and in its diagnostics (boom_graph always
    # gives its nodes a key).
    link_key_file: ""  # read-only
    # the sprayer's clock; boom_graph sets true for a simulated run (plant_sim publishes /clock).
    use_sim_time: false
