# The estimator with the additions beyond the paper that the development sets kept
# (importance_node.core.config module docstring; docs/evaluation.md). Load after
# config/estimator.yaml and before config/calibration.yaml. Each key has an ablation row in
# importance_lab/evaluation/variants.py; yielding to crossing objects and the queue are
# built but left off (they cost AP on the development sets: rows with_yield, with_queue),
# and so are turning forecasts (no gain there: row with_turn_forecast).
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
        queue: false
      pedestrian:
        method: "max"
        proximity_range: 10.0
