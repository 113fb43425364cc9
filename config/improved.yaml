# The estimator with the additions beyond the paper switched on (importance_node.core.config
# module docstring; docs/evaluation.md). Load after config/estimator.yaml and before
# config/calibration.yaml. Each key has an ablation row in importance_lab/evaluation/variants.py.
/**:
  ros__parameters:
    estimator:
      planner:
        yield_to_crossing: true
      perturbation:
        conflict_geometry: "footprint"
        speed_up_delta: 1.5
        turn_forecast: true
      interaction:
        enabled: true
        queue: true
      pedestrian:
        method: "counterfactual"
