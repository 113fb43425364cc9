# Live normalization constants and importance threshold fitted by 'importance calibrate'
# on 238 labelled objects; OT-F1 on that set 0.775;
# removal_max = the 0.4 quantile of the positive removal scores;
# threshold: the highest reaching recall 0.8 one on that set.
# Estimator keys it was fitted with (non-default): interaction.enabled, interaction.queue, pedestrian.method, perturbation.conflict_geometry, perturbation.speed_up_delta, perturbation.turn_forecast, planner.yield_to_crossing.
# Evaluate on other scenes: 'importance eval' warns about any scene listed here.
# calibrated on scenes: scene_502_000 scene_502_001 scene_502_002 scene_502_003 scene_502_004 scene_502_005 scene_502_006 scene_502_007 scene_502_008 scene_502_009 scene_502_010 scene_502_011 scene_502_012 scene_502_013 scene_502_014 scene_502_015 scene_502_016 scene_502_017 scene_502_018 scene_502_019
/**:
  ros__parameters:
    estimator:
      interaction:
        enabled: true
        queue: true
      normalization:
        perturbation_max: 0.0
        perturbation_min: -20.0
        removal_max: 4.376057941419609
      pedestrian:
        method: counterfactual
      perturbation:
        conflict_geometry: footprint
        speed_up_delta: 1.5
        turn_forecast: true
      planner:
        yield_to_crossing: true
      threshold: 0.05350572429597378
