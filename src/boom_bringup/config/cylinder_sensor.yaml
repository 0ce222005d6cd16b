# Parameters of the cylinder_sensor node (a hardware driver, docs/DRIVERS.md); docs/PARAMETERS.md lists
# every parameter. The values here are the schema's defaults. Load with:
# --ros-args --params-file config/cylinder_sensor.yaml
cylinder_sensor:
  ros__parameters:
    # Configure and activate the lifecycle node at start.
    autostart: true  # read-only
    # Where the samples come from: sim (the sim_* values) or can (sensor module frame,
    # docs/DRIVERS.md).
    backend: "sim"  # one of sim, can, read-only
    # Output topic (boom_msgs/CylinderState).
    topic: "/boom/cylinder/state"  # read-only
    # header.frame_id of the samples.
    frame_id: "boom_cylinder"  # read-only
    # python-can interface of the can backend.
    can_interface: "socketcan"  # read-only
    # CAN channel of the can backend.
    can_channel: "can0"  # read-only
    # 11-bit frame id of the sensor module (0x181, this project's layout).
    can_id: 385  # in [0, 2047], read-only
    # Rod position the sim backend reads (0 = mid stroke).
    sim_position_m: 0.0  # [m], in [-0.1, 0.1]
    # Chamber A pressure the sim backend reads (half the 10 MPa supply: a centred, unloaded servo
    # cylinder).
    sim_pressure_a_pa: 5000000.0  # [Pa], in [0, 650000000]
    # Chamber B pressure the sim backend reads.
    sim_pressure_b_pa: 5000000.0  # [Pa], in [0, 650000000]
    # Poll the backend this often (the 0.5 ms control period).
    poll_period_s: 0.0005  # [s], in (0, 1], read-only
    # Publish a DiagnosticStatus every N polls.
    diagnostics_every_polls: 2000  # in [1, 1000000000]
    # rate of the decimated copy of the cylinder state on <topic>/view, for the live view (first
    # message in each 1/rate interval of stamp time, sent in batches of 0.2 s of stamp time; sent
    # only while subscribed; 0 = none; docs/LIVE_VIEW.md).
    view_rate_hz: 50.0  # [Hz], in [0, 1000]
    # The installation's key file of the authenticated valve links (docs/SECURITY.md; make one with
    # `boom-params keygen PATH`, mode 0600); '' = links without a key: commands are taken from any
    # node on the domain, which the node reports at start and in its diagnostics (boom_graph always
    # gives its nodes a key).
    link_key_file: ""  # read-only
    # the sensor's readings are stamped with the computer's clock (a driver of real hardware;
    # plant_sim stands in for it in simulation).
    use_sim_time: false
