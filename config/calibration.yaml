# Live normalization constants and importance threshold fitted by 'importance calibrate'
# on 1847 labelled objects; OT-F1 on that set 0.772;
# removal_max = the 0.2 quantile of the positive removal scores;
# threshold: the highest reaching recall 0.85 one on that set.
# Estimator keys it was fitted with (non-default): interaction.attention_range, interaction.enabled, interaction.queue, interaction.weight, pedestrian.method, pedestrian.proximity_range, perturbation.conflict_geometry, perturbation.speed_up_delta.
# Evaluate on other scenes: 'importance eval' warns about any scene listed here.
# calibrated on scenes: scene_601_000 scene_601_001 scene_601_002 scene_601_003 scene_601_004 scene_601_005 scene_601_006 scene_601_007 scene_601_008 scene_601_009 scene_601_010 scene_601_011 scene_601_012 scene_601_013 scene_601_014 scene_601_015 scene_601_016 scene_601_017 scene_601_018 scene_601_019 scene_601_020 scene_601_021 scene_601_022 scene_601_023 scene_601_024 scene_601_025 scene_601_026 scene_601_027 scene_601_028 scene_601_029 scene_601_030 scene_601_031 scene_601_032 scene_601_033 scene_601_034 scene_601_035 scene_601_036 scene_601_037 scene_601_038 scene_601_039 scene_602_000 scene_602_001 scene_602_002 scene_602_003 scene_602_004 scene_602_005 scene_602_006 scene_602_007 scene_602_008 scene_602_009 scene_602_010 scene_602_011 scene_602_012 scene_602_013 scene_602_014 scene_602_015 scene_602_016 scene_602_017 scene_602_018 scene_602_019 scene_602_020 scene_602_021 scene_602_022 scene_602_023 scene_602_024 scene_602_025 scene_602_026 scene_602_027 scene_602_028 scene_602_029 scene_602_030 scene_602_031 scene_602_032 scene_602_033 scene_602_034 scene_602_035 scene_602_036 scene_602_037 scene_602_038 scene_602_039 scene_603_000 scene_603_001 scene_603_002 scene_603_003 scene_603_004 scene_603_005 scene_603_006 scene_603_007 scene_603_008 scene_603_009 scene_603_010 scene_603_011 scene_603_012 scene_603_013 scene_603_014 scene_603_015 scene_603_016 scene_603_017 scene_603_018 scene_603_019 scene_603_020 scene_603_021 scene_603_022 scene_603_023 scene_603_024 scene_603_025 scene_603_026 scene_603_027 scene_603_028 scene_603_029 scene_603_030 scene_603_031 scene_603_032 scene_603_033 scene_603_034 scene_603_035 scene_603_036 scene_603_037 scene_603_038 scene_603_039
/**:
  ros__parameters:
    estimator:
      interaction:
        attention_range: 25.0
        enabled: true
        queue: true
        weight: 1.0
      normalization:
        perturbation_max: 0.0
        perturbation_min: -20.0
        removal_max: 4.845481222389858
      pedestrian:
        method: max
        proximity_range: 10.0
      perturbation:
        conflict_geometry: footprint
        speed_up_delta: 1.5
      threshold: 0.5585918724536896
