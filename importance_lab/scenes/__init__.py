"""HOIST-like driving scenes from SUMO: simulated LiDAR, bags and counterfactual labels."""
