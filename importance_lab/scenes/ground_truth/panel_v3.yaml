label_version: 3
provenance: 'fitted to HOIST''s per-clip statistics only (never to an estimator score)
  by: importance scenes fit-panel /work/sets2/fit/grid --seed 0 --trials 500 --refine
  500 --label-version 3'
annotators:
- name: cf_cautious
  horizon_s: 2.382
  path_tol_m: 1.808
  speed_tol_mps: 2.016
  top_k: 3
  radius_m: 55.635
  watch_one_m: 37.438
  kind: counterfactual
- name: cf_typical
  horizon_s: 1.905
  path_tol_m: 2.26
  speed_tol_mps: 2.52
  top_k: 2
  radius_m: 44.508
  watch_one_m: 29.95
  kind: counterfactual
- name: cf_relaxed
  horizon_s: 1.524
  path_tol_m: 2.825
  speed_tol_mps: 3.15
  top_k: 2
  radius_m: 35.607
  watch_one_m: 23.96
  kind: counterfactual
- name: sit_cautious
  leader_headway_s: 4.081
  leader_min_gap_m: 20.285
  merging_m: 6.825
  junction_s: 3.775
  junction_window_s: 4.366
  crossing_m: 38.533
  follower_brake_mps2: 3.064
  follower_gap_m: 16.17
  follower_close_m: 6.52
  close_m: 4.0
  ahead_headway_s: 1.097
  ahead_min_gap_m: 15.68
  path_look_s: 4.857
  path_m: 0.59
  top_k: 5
  watch_one_m: 48.215
  kind: situational
- name: sit_typical
  leader_headway_s: 3.265
  leader_min_gap_m: 16.228
  merging_m: 5.46
  junction_s: 3.02
  junction_window_s: 3.493
  crossing_m: 30.827
  follower_brake_mps2: 3.831
  follower_gap_m: 12.936
  follower_close_m: 5.216
  close_m: 3.2
  ahead_headway_s: 0.877
  ahead_min_gap_m: 12.544
  path_look_s: 3.886
  path_m: 0.472
  top_k: 4
  watch_one_m: 38.572
  kind: situational
- name: sit_relaxed
  leader_headway_s: 2.612
  leader_min_gap_m: 12.982
  merging_m: 4.368
  junction_s: 2.416
  junction_window_s: 2.794
  crossing_m: 24.661
  follower_brake_mps2: 4.788
  follower_gap_m: 10.349
  follower_close_m: 4.173
  close_m: 2.56
  ahead_headway_s: 0.702
  ahead_min_gap_m: 10.035
  path_look_s: 3.109
  path_m: 0.377
  top_k: 4
  watch_one_m: 30.857
  kind: situational
- name: risk_cautious
  look_s: 1.602
  buffer_m: 0.5
  ttc_s: 1.139
  gap_m: 1.752
  what_if_gap_m: 0.574
  top_k: 5
  watch_one_m: 17.755
  kind: risk
- name: risk_typical
  look_s: 1.281
  buffer_m: 0.0
  ttc_s: 0.911
  gap_m: 1.402
  what_if_gap_m: 0.459
  top_k: 4
  watch_one_m: 14.204
  kind: risk
- name: risk_relaxed
  look_s: 1.025
  buffer_m: 0.0
  ttc_s: 0.729
  gap_m: 1.122
  what_if_gap_m: 0.368
  top_k: 4
  watch_one_m: 11.363
  kind: risk
