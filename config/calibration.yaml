# Live normalization constants and importance threshold fitted by 'importance calibrate'
# on 192 labelled objects; OT-F1 on that set 0.578;
# removal_max = the 0.1 quantile of the positive removal scores.
# Evaluate on other scenes: 'importance eval' warns about any scene listed here.
# calibrated on scenes: scene_300_000 scene_300_001 scene_300_002 scene_300_003 scene_300_004 scene_300_005 scene_300_006 scene_300_007 scene_300_008 scene_300_009 scene_300_010 scene_300_011
/**:
  ros__parameters:
    estimator:
      normalization:
        perturbation_max: 0.0
        perturbation_min: -20.0
        removal_max: 2.644987526852947
      threshold: 0.2453843206167221
