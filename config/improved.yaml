# The estimator with the additions beyond the paper that the development sets kept
# (importance_node.core.config module docstring; docs/evaluation.md). Load after
# config/estimator.yaml and before config/calibration.yaml. Each key has an ablation row in
# importance_lab/evaluation/variants.py. Yielding to crossing objects is off and the queue
# is on: decided on the label-version-3 development sets (seeds 701-703 and 711-713, 78
# scenes, rule fixed beforehand: flip for >= 0.01 pooled live AP): yielding off +0.039,
# queue on +0.018, both together +0.056 (docs/evaluation.md; rows with_yield, no_queue). Turning forecasts stay off
# (row with_turn_forecast).
/**:
  ros__parameters:
    estimator:
      planner:
        yield_to_crossing: false
      perturbation:
        conflict_geometry: "footprint"
        speed_up_delta: 1.5
        turn_forecast: false
      interaction:
        enabled: true
        weight: 1.0
        attention_range: 25.0
        queue: true
      pedestrian:
        method: "max"
        proximity_range: 10.0
