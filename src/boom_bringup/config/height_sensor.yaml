# Parameters of the height_sensor node (a hardware driver, docs/DRIVERS.md); docs/PARAMETERS.md lists
# every parameter. The values here are the schema's defaults. Load with:
# --ros-args --params-file config/height_sensor.yaml
height_sensor:
  ros__parameters:
    # Configure and activate the lifecycle node at start.
    autostart: true  # read-only
    # Where the readings come from: sim (sim_distance_m) or serial (ASCII R dddd CR sensor,
    # docs/DRIVERS.md).
    backend: "sim"  # one of sim, serial, read-only
    # Output topic (sensor_msgs/Range).
    topic: "/boom/height/left"  # read-only
    # header.frame_id of the readings.
    frame_id: "boom_height_left"  # read-only
    # Serial device of the serial backend.
    serial_port: "/dev/ttyUSB0"  # read-only
    # Baud rate of the serial backend (HRXL-MaxSonar: 9600).
    baud: 9600  # [Bd], in [300, 4000000], read-only
    # Value the sensor sends for no target (HRXL-MaxSonar 5 m models: 5000, 10 m models: 9999).
    no_target_mm: 5000  # [mm], in [0, 9999], read-only
    # Distance the sim backend reads.
    sim_distance_m: 1.0  # [m], in [0, 100]
    # Range.radiation_type: infrared (laser) or ultrasound.
    radiation_type: "infrared"  # one of infrared, ultrasound, read-only
    # Range.field_of_view (laser spot; as plant_sim's simulated lasers; an ultrasonic cone is about
    # 0.3).
    field_of_view_rad: 0.002  # [rad], in (0, 3.2], read-only
    # Range.min_range; shorter readings are published as -Inf (Banner LTF12 laser, as plant_sim).
    min_range_m: 0.05  # [m], in [0, 100], read-only
    # Range.max_range; longer readings and no target are +Inf.
    max_range_m: 12.0  # [m], in (0, 100], read-only
    # Poll the backend this often (the 0.5 ms control period).
    poll_period_s: 0.0005  # [s], in (0, 1], read-only
    # Publish a DiagnosticStatus every N polls.
    diagnostics_every_polls: 2000  # in [1, 1000000000]
    # the sensor's readings are stamped with the computer's clock (a driver of real hardware;
    # plant_sim stands in for it in simulation).
    use_sim_time: false
