# The estimator with the additions beyond the paper that the development sets kept
# (importance_node.core.config module docstring; docs/evaluation.md). Load after
# config/estimator.yaml and before config/calibration.yaml. Each key has an ablation row in
# importance_lab/evaluation/variants.py. The queue is built but left off (it cost AP on the
# label-version-2 development sets and gained < 0.01 on the version-3 ones: row
# with_queue), and so are turning forecasts (no gain on either: row with_turn_forecast).
# Yielding to crossing objects, off on version 2, is on: +0.022 AP on version 3.
/**:
  ros__parameters:
    estimator:
      planner:
        yield_to_crossing: true
      perturbation:
        conflict_geometry: "footprint"
        speed_up_delta: 1.5
        turn_forecast: false
      interaction:
        enabled: true
        weight: 1.0
        attention_range: 25.0
        queue: false
      pedestrian:
        method: "max"
        proximity_range: 10.0
