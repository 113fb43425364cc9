label_version: 2
provenance: 'fitted to HOIST''s per-clip statistics only (never to an estimator score)
  by: importance scenes fit-panel /tmp/h11/fit/grid101 /tmp/h11/fit/spider102 /tmp/h11/fit/city103
  --seed 0 --trials 2000 --refine 3000'
annotators:
- name: cf_cautious
  horizon_s: 4.728
  path_tol_m: 0.649
  speed_tol_mps: 1.513
  top_k: 3
  radius_m: 36.019
  kind: counterfactual
- name: cf_typical
  horizon_s: 3.782
  path_tol_m: 0.811
  speed_tol_mps: 1.892
  top_k: 2
  radius_m: 28.815
  kind: counterfactual
- name: cf_relaxed
  horizon_s: 3.026
  path_tol_m: 1.014
  speed_tol_mps: 2.364
  top_k: 2
  radius_m: 23.052
  kind: counterfactual
- name: sit_cautious
  leader_headway_s: 4.999
  leader_min_gap_m: 4.871
  merging_m: 16.591
  junction_s: 2.273
  junction_window_s: 3.892
  crossing_m: 30.934
  follower_brake_mps2: 0.571
  follower_gap_m: 8.606
  follower_close_m: 1.358
  close_m: 2.512
  top_k: 5
  kind: situational
- name: sit_typical
  leader_headway_s: 3.999
  leader_min_gap_m: 3.897
  merging_m: 13.273
  junction_s: 1.818
  junction_window_s: 3.113
  crossing_m: 24.747
  follower_brake_mps2: 0.714
  follower_gap_m: 6.885
  follower_close_m: 1.086
  close_m: 2.01
  top_k: 4
  kind: situational
- name: sit_relaxed
  leader_headway_s: 3.2
  leader_min_gap_m: 3.118
  merging_m: 10.618
  junction_s: 1.455
  junction_window_s: 2.491
  crossing_m: 19.798
  follower_brake_mps2: 0.893
  follower_gap_m: 5.508
  follower_close_m: 0.869
  close_m: 1.608
  top_k: 4
  kind: situational
- name: risk_cautious
  look_s: 3.35
  buffer_m: 1.0
  ttc_s: 2.955
  gap_m: 3.99
  what_if_gap_m: 1.397
  top_k: 5
  kind: risk
- name: risk_typical
  look_s: 2.68
  buffer_m: 0.5
  ttc_s: 2.364
  gap_m: 3.192
  what_if_gap_m: 1.117
  top_k: 4
  kind: risk
- name: risk_relaxed
  look_s: 2.144
  buffer_m: 0.0
  ttc_s: 1.891
  gap_m: 2.553
  what_if_gap_m: 0.894
  top_k: 4
  kind: risk
