"""``importance watch-only``: object importance judged by SUMO's own driver alone.

For each scene the SUMO state saved at its annotation frame
(:mod:`importance_lab.scenes.sumo_state`) is rolled forward keeping only a method's top-k
objects; how far the SUMO ego's future departs from the factual one says how much the
left-out objects mattered to it. Neither the annotator panel nor the estimator's planner
takes part in the judgement (:mod:`.world`: the rollouts and deviations, :mod:`.rankings`:
the methods, :mod:`.measure`: scenes and sets, :mod:`.report`: table and curve).
"""
