# Parameters of the importance estimator node (ros2 run importance_node estimator).
# Mirrors every declared parameter and its default (checked by a test).
# Units in brackets; read-only parameters are fixed at start. The estimator.* keys are
# EstimatorConfig's dotted keys (importance_node/core/config.py), changeable at run time;
# `ros2 param describe` shows each one's description, unit and range.
# The calibrated keys (threshold, normalization.*) are left to calibration_file and only
# listed here as comments, with the values used without a calibration: uncomment one to
# override the calibration.
/**:
  ros__parameters:
    lidar_topic: "/carla/ego_vehicle/lidar"  # sensor_msgs/PointCloud2 input (read-only)
    odometry_topic: "/carla/ego_vehicle/odometry"  # nav_msgs/Odometry input (read-only)
    objects_topic: "/carla/ego_vehicle/objects"  # object list input (read-only)
    route_topic: "/carla/ego_vehicle/waypoints"  # nav_msgs/Path route; '' = none (read-only)
    # object message family (read-only): derived_object_msgs (CARLA), vision_msgs, or
    # autoware_perception_msgs (TrackedObjects; the real package or our re-declaration)
    detections_type: "derived_object_msgs"
    ego_frame: ""  # ego frame id; '' = the odometry's child_frame_id
    lidar:
      frame_id: "ego_vehicle/lidar"  # frame id of the LiDAR clouds
      mount_xyz: [0.0, 0.0, 2.4]  # [m] LiDAR position in the ego frame
      mount_rpy: [0.0, 0.0, 0.0]  # [rad] LiDAR roll, pitch, yaw in the ego frame
      use_intensity: true  # pass the intensity field on to the estimator
      rate: 10.0  # [Hz] expected sweep rate: stale after 1/rate + sync.tolerance, gaps counted
    sync:
      tolerance: 0.05  # [s] max |stamp difference| of odometry/objects to a sweep
      max_wait: 0.2  # [s] how long a sweep waits for later odometry/objects
      queue: 3  # sweeps kept for their tick; beyond, the oldest is dropped (1 = newest only)
      time_jump_reset: 2.0  # [s] a stamp step back, or forward beyond this, resets buffers once confirmed
    stale_timeout: 1.0  # [s] an input silent this long is reported stale
    require_objects: true  # skip a sweep that has no objects message in tolerance
    publish_markers: true  # publish ~/markers
    diagnostics_period: 1.0  # [s] period of /diagnostics
    hold_heap: true  # keep freed C heap memory mapped for the next tick (read-only)
    # estimator preset over the defaults and the calibration (read-only):
    # '' = the shipped estimator, 'paper' = the paper's method
    preset: ""
    # calibration whose estimator.* values are the defaults (read-only):
    # '' = the installed config/calibration.yaml, 'none' = uncalibrated, or a path
    calibration_file: ""
    estimator:
      device: "cpu"  # torch device (cpu, cuda, cuda:0)
      torch_threads: 1  # torch intra-op threads set by the estimator; 0 = leave torch's
      # threshold: 0.5  # [0..1] importance at or above which an object is important (calibrated)
      planner:
        kind: "idm"  # idm | torchscript
        model_path: ""  # TorchScript planner file (kind torchscript); fixed at start; a model is code
        model_sha256: ""  # SHA-256 the model file must have, checked before loading; '' = no pin
        steps: 20  # [waypoints] plan length
        dt: 0.25  # [s] waypoint spacing
        target_speed: 8.0  # [m/s]
        keep_current_speed: true  # start from the ego's speed
        max_speed: 30.0  # [m/s]
        max_accel: 1.5  # [m/s^2]
        comfort_decel: 3.0  # [m/s^2]
        max_decel: 8.0  # [m/s^2]
        min_gap: 1.0  # [m] IDM standstill gap
        headway: 1.5  # [s] IDM time headway
        exponent: 4.0  # [-] IDM acceleration exponent
        substeps: 5  # [-] integration substeps per waypoint
        ego_length: 4.9  # [m]
        ego_width: 2.1  # [m]
        corridor_margin: 0.3  # [m] lateral margin of the LiDAR corridor
        range: 60.0  # [m] corridor length
        ground_clearance: 0.3  # [m] points below are ground
        max_obstacle_height: 2.5  # [m] points above are ignored
        path_step: 1.0  # [m] reference path resolution
        route_max_offset: 10.0  # [m] route farther away is ignored
        route_join_distance: 3.0  # [m]
        yield_to_crossing: false  # also stop for objects whose forecast crosses the path ahead (beyond paper; off: it cost AP on the version-3 development sets)
        yield_margin: 1.0  # [m] stop this far before the crossing footprint
        yield_time: 1.0  # [s] yield when the object reaches the crossing this much after the ego, or earlier
      removal:
        enabled: true  # removal counterfactual on/off
        margin: 1.0  # [m] box growth for point removal
        min_points: 1  # [points] needed for a removal score
        ground_points: false  # count ground returns in the grown box
        norm: "frobenius"  # frobenius | squared
        grid_cell: 2.0  # [m] point grid cell
      perturbation:
        enabled: true  # perturbation counterfactuals on/off
        perturb_objects: true
        perturb_ego: true
        hard_stop: true
        speed_up: true
        lane_change: true
        index_weighting: true
        speed_up_factor: 1.25  # [-]
        hard_stop_index: 1  # [waypoint index]
        lane_width: 3.0  # [m]
        lane_change_angle_deg: 45.0  # [deg]
        lane_change_delay: 0.2  # [s]
        static_distance: 1.0  # [m]
        moving_distance: 2.5  # [m]
        static_speed: 0.8  # [m/s]
        min_heading_speed: 0.5  # [m/s]
        conflict_geometry: "footprint"  # centre (paper) | footprint (oriented-box gap)
        static_gap: 0.3  # [m] footprint gap that is a conflict with a static object
        moving_gap: 0.5  # [m] footprint gap that is a conflict with a moving object
        speed_up_delta: 1.5  # [m/s] added by the speed-up (0: paper, stopped stays stopped)
        turn_forecast: false  # forecast turning objects on an arc (yaw rate from history) (beyond paper; off: no gain on the development sets)
        max_yaw_rate: 0.6  # [rad/s] clamp of that yaw rate
      pedestrian:
        method: "max"  # proximity (paper) | counterfactual | max
        classes: ["pedestrian", "cyclist"]  # classes scored like pedestrians
        proximity_range: 10.0  # [m] proximity score 1 - d / range reaches 0 here
      interaction:
        enabled: true  # continuous footprint/time closeness score in the max (beyond paper)
        weight: 1.0  # [-] its weight in the max
        gap_scale: 2.0  # [m]
        time_scale: 3.0  # [s]
        tie_break: 0.001  # [-] weight of exp(-distance / tie_break_distance)
        tie_break_distance: 30.0  # [m]
        attention_range: 25.0  # [m] perturbation score x exp(-(d / range)^2); 0 = off (paper)
        queue: true  # importance passes along a queue in the ego's lane (beyond paper)
        queue_decay: 0.8  # [-] share passed to the next queued object
        queue_lateral: 1.75  # [m] centre offset from the path that counts as in the lane
      # normalization:  (calibrated: left to calibration_file; defaults without one below)
      #   removal_max: 30.0  # [-] raw removal score mapped to 1
      #   perturbation_min: -20.0  # [-] raw perturbation score mapped to 0
      #   perturbation_max: 0.0  # [-] raw perturbation score mapped to 1
      history:
        length: 5  # [ticks] kept per object id
        max_age: 1.0  # [s] older entries are dropped
      tracking:
        coast_s: 0.7  # [s] an object missing from the object list is kept, predicted at its last velocity, this long (0: off)
      input:
        max_range: 150.0  # [m] objects farther are skipped
        max_box_size: 40.0  # [m]
        max_speed: 80.0  # [m/s]
      road:
        enabled: false  # road relation score for vehicles (beyond paper)
        on_route_lateral: 5.0  # [m] centre distance from the route line counted as on it
        oncoming_lateral: 9.0  # [m] centre distance from the route line of oncoming traffic
        min_speed: 1.0  # [m/s] slower objects count as standing
        ahead_range: 80.0  # [m] route length ahead the relation looks at
        behind_range: 30.0  # [m] route length behind the ego
        max_route_offset: 10.0  # [m] the route is ignored when the ego is farther from it
        entering_horizon: 5.0  # [s] forecast horizon of an object entering the route
        range: 30.0  # [m] route distance scale of the relation score
        time_scale: 3.0  # [s] time scale of an entering object's score
        ahead_weight: 0.5  # [-] score of a vehicle on the route at the ego
        oncoming_weight: 0.5  # [-] score of an oncoming vehicle at the ego
        entering_weight: 0.6  # [-] score of a vehicle entering now
        unrelated_scale: 1.0  # [-] factor on the interaction score of unrelated vehicles
        route_attention: 1.0  # [-] lifts the attention on a related vehicle's perturbation score to 1
        queue_range: 40.0  # [m] route distance scale of what the queue passes on (0: not faded)
      combiner:
        kind: "rule"  # rule (hand-set max, shipped) | learned (the model of file; docs/combiner.md)
        file: ""  # learned combiner's parameter file; '' = the installed config/combiner.yaml
