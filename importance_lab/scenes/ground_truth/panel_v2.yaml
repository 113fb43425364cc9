label_version: 2
provenance: initial guess (not fitted yet)
annotators:
- {kind: counterfactual, name: cf_cautious, horizon_s: 3.5, path_tol_m: 1.0, speed_tol_mps: 1.0, top_k: 3, radius_m: 40.0}
- {kind: counterfactual, name: cf_typical, horizon_s: 3.0, path_tol_m: 1.5, speed_tol_mps: 1.5, top_k: 2, radius_m: 35.0}
- {kind: counterfactual, name: cf_relaxed, horizon_s: 2.5, path_tol_m: 2.0, speed_tol_mps: 2.0, top_k: 2, radius_m: 30.0}
- {kind: situational, name: sit_cautious, leader_headway_s: 3.0, leader_min_gap_m: 15.0, merging_m: 25.0, junction_s: 5.0, junction_window_s: 3.0, crossing_m: 35.0, follower_brake_mps2: 1.0, follower_gap_m: 10.0, follower_close_m: 5.0, close_m: 1.5, top_k: 3}
- {kind: situational, name: sit_typical, leader_headway_s: 2.0, leader_min_gap_m: 10.0, merging_m: 15.0, junction_s: 4.0, junction_window_s: 2.0, crossing_m: 25.0, follower_brake_mps2: 2.0, follower_gap_m: 6.0, follower_close_m: 4.0, close_m: 1.0, top_k: 2}
- {kind: situational, name: sit_relaxed, leader_headway_s: 1.5, leader_min_gap_m: 8.0, merging_m: 10.0, junction_s: 3.0, junction_window_s: 1.5, crossing_m: 15.0, follower_brake_mps2: 3.0, follower_gap_m: 4.0, follower_close_m: 3.0, close_m: 0.5, top_k: 2}
- {kind: risk, name: risk_cautious, look_s: 3.0, buffer_m: 1.0, ttc_s: 2.5, gap_m: 1.5, what_if_gap_m: 1.0, top_k: 3}
- {kind: risk, name: risk_typical, look_s: 2.5, buffer_m: 0.5, ttc_s: 2.0, gap_m: 1.0, what_if_gap_m: 0.5, what_if_gap_m: 0.3, top_k: 2}
- {kind: risk, name: risk_relaxed, look_s: 2.0, buffer_m: 0.0, ttc_s: 1.5, gap_m: 0.5, what_if_gap_m: 0.3, top_k: 2}
