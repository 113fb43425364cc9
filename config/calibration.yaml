# Live normalization constants and importance threshold fitted by 'importance calibrate'
# on 696 labelled objects; OT-F1 on that set 0.622;
# removal_max = the 0.3 quantile of the positive removal scores.
# Evaluate on other scenes: 'importance eval' warns about any scene listed here.
# calibrated on scenes: scene_101_000 scene_101_001 scene_101_002 scene_101_003 scene_101_004 scene_101_005 scene_101_006 scene_101_007 scene_101_008 scene_101_009 scene_101_010 scene_101_011 scene_101_012 scene_101_013 scene_101_014 scene_101_015 scene_101_016 scene_101_017 scene_101_018 scene_101_019 scene_102_000 scene_102_001 scene_102_002 scene_102_003 scene_102_004 scene_102_005 scene_102_006 scene_102_007 scene_103_000 scene_103_001 scene_103_002 scene_103_003 scene_103_004 scene_103_005 scene_301_000 scene_301_001 scene_301_002 scene_301_003 scene_301_004 scene_301_005 scene_301_006 scene_301_007
/**:
  ros__parameters:
    estimator:
      normalization:
        perturbation_max: 0.0
        perturbation_min: -20.0
        removal_max: 2.9100240845702996
      threshold: 0.6749999821186066
