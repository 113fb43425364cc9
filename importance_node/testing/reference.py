"""Plain per-object reference of the scoring stage (no batching, no torch).

:class:`ReferenceEstimator` is :class:`ImportanceEstimator` with stage 4 replaced by
loops: for every object the grown-box test runs over all points, the planner is re-run
on the reduced cloud (its own corridor search; the IDM step itself is the planner's,
:func:`importance_node.planner.idm.idm_step`), and every (object variant, ego variant)
pair is checked on its own. It exists to test the batched code (they agree to 1e-6)
and to measure the speed-up.
"""

from __future__ import annotations

import math

import numpy as np

from importance_node.core.batch import RawScores, ScoringInput
from importance_node.core.config import EstimatorConfig, PerturbationConfig, PlannerConfig
from importance_node.core.geometry import in_box
from importance_node.core.types import FloatArray
from importance_node.estimator import ImportanceEstimator
from importance_node.planner.idm import desired_speed, rollout_floats

VARIANTS = ("forecast", "hard_stop", "speed_up", "left", "right")


def _leader(
    points: FloatArray, scene: ScoringInput, cfg: PlannerConfig, margin: float
) -> tuple[float, float]:
    """Gap [m] to the nearest corridor point (inf if none) and its owner's speed."""
    front, half = 0.5 * cfg.ego_length, 0.5 * cfg.ego_width + cfg.corridor_margin
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    body = (np.abs(x) < front) & (np.abs(y) < 0.5 * cfg.ego_width)
    pts = points[(z > cfg.ground_clearance) & (z < cfg.max_obstacle_height) & ~body]
    n_seg = min(math.ceil((front + cfg.range) / scene.path_step) + 1, len(scene.path) - 1)
    a, b = scene.path[:n_seg], scene.path[1 : n_seg + 1]
    ab = b - a
    seg_len = np.hypot(ab[:, 0], ab[:, 1])
    best_s, best_p, best_dir = math.inf, None, None
    for chunk in range(0, len(pts), 4096):  # points in chunks, segments vectorised
        p = pts[chunk : chunk + 4096, :2]
        ap = p[:, None, :] - a[None]
        t = np.clip((ap * ab[None]).sum(-1) / (seg_len * seg_len)[None], 0.0, 1.0)
        foot = a[None] + t[..., None] * ab[None]
        dist = np.sqrt(((p[:, None, :] - foot) ** 2).sum(-1))
        seg = np.argmin(dist, axis=1)
        rows = np.arange(len(p))
        s = seg * scene.path_step + t[rows, seg] * seg_len[seg]
        ok = (dist[rows, seg] <= half) & (s > front) & (s <= front + cfg.range)
        if ok.any():
            i = int(np.argmin(np.where(ok, s, np.inf)))
            if s[i] < best_s:
                best_s, best_p, best_dir = (
                    float(s[i]),
                    pts[chunk + i],
                    ab[seg[i]] / seg_len[seg[i]],
                )
    if best_p is None or best_dir is None:
        return math.inf, 0.0
    for j, box in enumerate(scene.boxes):
        owns = scene.own_points is None or bool(scene.own_points[j])
        if owns and in_box(best_p[None], box, margin)[0]:
            return best_s - front, max(float(scene.velocities[j] @ best_dir), 0.0)
    return best_s - front, 0.0


def reference_plan(points: FloatArray, scene: ScoringInput, config: EstimatorConfig) -> FloatArray:
    """(K, 2) plan of one observation (the given points)."""
    gap, v_lead = _leader(points, scene, config.planner, config.removal.margin)
    cfg = config.planner
    dist = rollout_floats(gap, v_lead, scene.speed, desired_speed(cfg, scene.speed), cfg)
    cum = np.arange(len(scene.path)) * scene.path_step
    return np.array([[np.interp(d, cum, scene.path[:, 0]), np.interp(d, cum, scene.path[:, 1])]
                     for d in dist])  # fmt: skip


def _lane_offset(s: float, s0: float, cfg: PerturbationConfig) -> tuple[float, float]:
    theta = math.radians(cfg.lane_change_angle_deg)
    u = min(max(s - s0, 0.0), cfg.lane_width / math.sin(theta))
    return s - u * (1.0 - math.cos(theta)), u * math.sin(theta)


def object_trajectory(
    scene: ScoringInput, j: int, variant: str, cfg: PerturbationConfig, times: FloatArray
) -> tuple[FloatArray, bool]:
    """One object variant on the plan's time base and whether it counts as static."""
    p, v, h = scene.boxes[j, :2], scene.velocities[j], scene.headings[j]
    speed = math.hypot(v[0], v[1])
    if variant == "hard_stop":
        k = min(cfg.hard_stop_index, len(times) - 1)
        return np.repeat((p + v * times[k])[None], len(times), axis=0), True
    if variant == "speed_up":
        traj = np.array([p + cfg.speed_up_factor * v * t for t in times])
        return traj, speed * cfg.speed_up_factor < cfg.static_speed
    if variant == "forecast":
        return np.array([p + v * t for t in times]), speed < cfg.static_speed
    side = 1.0 if variant == "left" else -1.0
    normal = np.array([-h[1], h[0]])
    rows = []
    for t in times:
        lon, lat = _lane_offset(speed * t, speed * cfg.lane_change_delay, cfg)
        rows.append(p + lon * h + side * lat * normal)
    return np.array(rows), speed < cfg.static_speed


def ego_trajectory(
    plan: FloatArray, speed: float, variant: str, cfg: PerturbationConfig
) -> FloatArray:
    """One ego variant of the (K, 2) plan."""
    if variant == "forecast":
        return plan
    if variant == "hard_stop":
        return np.repeat(plan[min(cfg.hard_stop_index, len(plan) - 1)][None], len(plan), axis=0)
    if variant == "speed_up":
        return cfg.speed_up_factor * plan
    side = 1.0 if variant == "left" else -1.0
    poly = np.vstack([np.zeros(2), plan])
    seg_len = [math.hypot(*(poly[i + 1] - poly[i])) for i in range(len(plan))]
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    rows = []
    for k in range(len(plan)):
        lon, lat = _lane_offset(cum[k + 1], speed * cfg.lane_change_delay, cfg)
        i = min(max(int(np.searchsorted(cum, lon, side="right")) - 1, 0), len(plan) - 1)
        direction = np.array([1.0, 0.0])
        for m in range(i, -1, -1):  # last non-degenerate segment at or before i
            if seg_len[m] > 1e-9:
                direction = (poly[m + 1] - poly[m]) / seg_len[m]
                break
        normal = np.array([-direction[1], direction[0]])
        rows.append(poly[i] + (lon - cum[i]) * direction + side * lat * normal)
    return np.array(rows)


def _codes(cfg: PerturbationConfig, perturbed: bool) -> list[int]:
    codes = [0]
    if perturbed:
        codes += [1] if cfg.hard_stop else []
        codes += [2] if cfg.speed_up else []
        codes += [3, 4] if cfg.lane_change else []
    return codes


def _pair_indices(
    scene: ScoringInput, j: int, plan: FloatArray, config: EstimatorConfig
) -> dict[tuple[int, int], tuple[int, FloatArray, FloatArray]]:
    """(ego code, object code) -> (conflict index or K, object and ego trajectories)."""
    pc, n_k = config.perturbation, len(plan)
    times = config.planner.dt * np.arange(1, n_k + 1, dtype=np.float64)
    out = {}
    for e in _codes(pc, pc.perturb_ego):
        ego = ego_trajectory(plan, scene.speed, VARIANTS[e], pc)
        for o in _codes(pc, pc.perturb_objects):
            traj, static = object_trajectory(scene, j, VARIANTS[o], pc, times)
            dist = [math.hypot(*(traj[k] - ego[k])) for k in range(n_k)]
            k_min = int(np.argmin(dist))
            tau = pc.static_distance if static else pc.moving_distance
            out[(e, o)] = (k_min if dist[k_min] < tau else n_k, traj, ego)
    return out


def _conflict(
    scene: ScoringInput, j: int, plan: FloatArray, config: EstimatorConfig
) -> tuple[int, int, int, int, int, FloatArray, FloatArray]:
    """Earliest conflict of object j: index (K if none), best pair codes (object, ego),
    the codes of the pair the cause is named after, and the best pair's trajectories."""
    pairs = _pair_indices(scene, j, plan, config)
    n_k = len(plan)
    (e, o), (index, traj, ego) = min(pairs.items(), key=lambda kv: kv[1][0])  # first wins
    obj_only = min((v[0], k[1]) for k, v in pairs.items() if k[0] == 0)
    ego_only = min((v[0], k[0]) for k, v in pairs.items() if k[1] == 0)
    if obj_only[0] <= ego_only[0] and obj_only[0] < n_k:
        name = (obj_only[1], 0)
    elif ego_only[0] < n_k:
        name = (0, ego_only[1])
    else:
        name = (o, e)
    return index, o, e, name[0], name[1], traj, ego


class ReferenceEstimator(ImportanceEstimator):
    """The estimator with a per-object, loop-based scoring stage."""

    def score(self, scene: ScoringInput) -> RawScores:
        cfg = self.config
        plan = reference_plan(scene.points, scene, cfg)
        n_obj, n_k = len(scene.boxes), len(plan)
        raw = np.full(n_obj, np.nan)
        cf_plans = np.full((n_obj, n_k, 2), np.nan)
        index = np.full(n_obj, -1, dtype=np.int64)
        o_code, e_code = np.zeros(n_obj, dtype=np.int64), np.zeros(n_obj, dtype=np.int64)
        c_o, c_e = np.zeros(n_obj, dtype=np.int64), np.zeros(n_obj, dtype=np.int64)
        o_traj, e_traj = np.full((n_obj, n_k, 2), np.nan), np.full((n_obj, n_k, 2), np.nan)
        for j in range(n_obj):
            inside = in_box(scene.points, scene.boxes[j], cfg.removal.margin)
            if not cfg.removal.ground_points:
                inside &= scene.points[:, 2] > cfg.planner.ground_clearance
            owns = scene.own_points is None or bool(scene.own_points[j])
            if cfg.removal.enabled and owns and inside.sum() >= cfg.removal.min_points:
                cf_plans[j] = reference_plan(scene.points[~inside], scene, cfg)
                sq = float(((plan - cf_plans[j]) ** 2).sum())
                raw[j] = sq if cfg.removal.norm == "squared" else math.sqrt(sq)
            if cfg.perturbation.enabled and scene.has_velocity[j]:
                found = _conflict(scene, j, plan, cfg)
                index[j], o_code[j], e_code[j], c_o[j], c_e[j], ot, et = found
                if index[j] < n_k:
                    o_traj[j], e_traj[j] = ot, et
        return RawScores(plan, raw, cf_plans, index, o_code, e_code, c_o, c_e, o_traj, e_traj)
