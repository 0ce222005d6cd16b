replay:
  ros__parameters:
    # replay is a time source (it publishes /clock): no use_sim_time here.
    # rosbag2 bag folder to replay (required).
    bag: ""  # read-only
    # playback speed factor (2 = twice as fast as recorded).
    rate: 1.0  # in (0, 1000], read-only
    # start again at the beginning after the last message.
    loop: false  # read-only
    # skip this much bag time from the first message.
    start_offset_s: 0.0  # [s], in [0, 10000000], read-only
    # topics to replay: 'all' or names separated by spaces.
    topics: "all"  # read-only
    # publish /clock with the bag time (the bag's own /clock is then not replayed).
    clock: true  # read-only
    # publish /clock whenever the bag time advanced by at least this much (0.5 ms = every control
    # period of the graph).
    clock_period_s: 0.0005  # [s], in (0, 10], read-only
    # wall time to wait after start before the first message, so that subscribers are discovered
    # (DDS discovery).
    start_delay_s: 1.0  # [s], in [0, 600], read-only
    # period of the wall-clock timer that publishes what is due.
    tick_s: 0.0005  # [s], in (0, 1], read-only
    # publisher history depth (reliable, keep last).
    queue_depth: 100  # in [1, 100000], read-only
