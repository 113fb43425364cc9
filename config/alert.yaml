# Parameters of the alert node (ros2 run importance_node alert), keyed by its node name so
# this file can be passed beside config/estimator.yaml. Mirrors every declared parameter
# and its default (checked by a test). Units in brackets; logic: importance_node/consumers/
# alert_logic.py. Read-only parameters are fixed at start, the rest change at run time
# (an invalid set is refused with the reason).
importance_alert:
  ros__parameters:
    objects_topic: "/importance_estimator/objects"  # ObjectImportanceArray input (read-only)
    on_threshold: 0.5  # importance that raises an object (after raise_ticks)
    off_threshold: 0.35  # importance below which it clears (after clear_ticks)
    raise_ticks: 2  # consecutive ticks above on_threshold
    clear_ticks: 5  # consecutive ticks below off_threshold (or asking a lower level)
    caution_ttc: 4.0  # [s] time to conflict for CAUTION
    warning_ttc: 2.0  # [s] time to conflict for WARNING
    expected_period: 0.1  # [s] estimator tick period (the LiDAR period / playback rate)
    stale_margin: 0.2  # [s] silence beyond expected_period that makes the alert STALE
    diagnostics_period: 1.0  # [s] period of /diagnostics and of a repeated STALE
