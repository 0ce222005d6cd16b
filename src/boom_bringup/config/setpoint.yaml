setpoint:
  ros__parameters:
    # control period the filter is discretised for (paper: 0.5 ms; boom_graph sets the
    # scenario's); input stamps that do not step by it are refused.
    control_period_s: 0.0005  # [s], in [0.0001, 0.01], read-only
    # τ of the IMC filter Q(s) = (6τs+1)/(τs+1)^6.
    filter_time_constant_s: 0.03  # [s], in [0.001, 1]
    # soft limit on |y_d|, inside the ±0.1 m end stops.
    stroke_limit_m: 0.095  # [m], in [0.001, 0.1]
    # suspension model numerator c0 (β in deg, l_d in m).
    model.c0: 174.2  # [deg/m], in (0, 10000]
    # numerator c1.
    model.c1: 67.29  # [deg s/m], in (0, 10000]
    # denominator b0 = ω_n².
    model.b0: 1.993  # [1/s²], in (0, 1000]
    # denominator b1 = 2ζω_n.
    model.b1: 0.834  # [1/s], in (0, 1000]
    # hold when no good /boom/roll for this long (input timeout: 10 control periods; above the 1 ms
    # worst timer lateness measured at 2 kHz (docs/GRAPH.md), 1/900 of the boom's 4.4 s period).
    roll_timeout_s: 0.005  # [s], in [0.001, 1], read-only
    # hold when no good /boom/cylinder/state for this long (same reasoning as roll_timeout_s).
    state_timeout_s: 0.005  # [s], in [0.001, 1], read-only
    # reject messages stamped further ahead of the node clock (the clock may lag a message by a few
    # periods across processes).
    max_future_s: 0.005  # [s], in [0, 1]
    # header.frame_id required on /boom/roll.
    roll_frame_id: "boom"
    # header.frame_id required on /boom/cylinder/state.
    state_frame_id: "boom_cylinder"
    # hand-over from the cylinder to the roll-derived trajectory after a hold (C³ blend). 0.5 s: a
    # 10 mm difference then needs at most 44 mm/s, a ninth of the valve's 0.41 m/s, so the ARC does
    # not saturate.
    reengage_time_s: 0.5  # [s], in [0.001, 10]
    # publish /diagnostics every N periods (and at every hold or re-engage).
    diagnostics_every_periods: 2000  # in [1, 1000000000]
    # rate of the decimated copy of the setpoint on <topic>/view, for the live view (first message
    # in each 1/rate interval of stamp time, sent in batches of 0.2 s of stamp time; sent only while
    # subscribed; 0 = none; docs/LIVE_VIEW.md).
    view_rate_hz: 50.0  # [Hz], in [0, 1000]
    # The installation's key file of the authenticated valve links (docs/SECURITY.md; make one with
    # `boom-params keygen PATH`, mode 0600); '' = links without a key: commands are taken from any
    # node on the domain, which the node reports at start and in its diagnostics (boom_graph always
    # gives its nodes a key).
    link_key_file: ""  # read-only
    # the sprayer's clock; boom_graph sets true for a simulated run (plant_sim publishes /clock).
    use_sim_time: false
