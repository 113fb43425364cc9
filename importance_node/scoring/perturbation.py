"""Trajectory perturbations of objects and ego, and the earliest-conflict search.

Every trajectory is sampled on the ego plan's time base: sample k at ``(k + 1) * dt``
(the authors' code pairs 0.25 s plan waypoints with 0.21 s forecasts by index; this
module does not). Variant codes: 0 the forecast / plan, 1 hard stop, 2 speed-up,
3 lane change left, 4 lane change right. Pairs are searched ego variant first, object
variant second (on equal indices the unperturbed ego plan, then the lower code wins).
"""

from __future__ import annotations

import math

import torch

from importance_node.core.config import PerturbationConfig
from importance_node.core.types import Cause
from importance_node.planner.idm import along_path

FORECAST, HARD_STOP, SPEED_UP, LANE_LEFT, LANE_RIGHT = range(5)
OBJECT_CAUSES = (
    Cause.OBJECT_FORECAST,
    Cause.OBJECT_HARD_STOP,
    Cause.OBJECT_SPEED_UP,
    Cause.OBJECT_LANE_CHANGE_LEFT,
    Cause.OBJECT_LANE_CHANGE_RIGHT,
)
EGO_CAUSES = (
    Cause.NONE,
    Cause.EGO_HARD_STOP,
    Cause.EGO_SPEED_UP,
    Cause.EGO_LANE_CHANGE_LEFT,
    Cause.EGO_LANE_CHANGE_RIGHT,
)


def variant_codes(cfg: PerturbationConfig, perturbed: bool) -> list[int]:
    """The variant codes in use: always the unperturbed one, then the enabled ones."""
    codes = [FORECAST]
    if perturbed:
        codes += [HARD_STOP] if cfg.hard_stop else []
        codes += [SPEED_UP] if cfg.speed_up else []
        codes += [LANE_LEFT, LANE_RIGHT] if cfg.lane_change else []
    return codes


def pair_cause(object_code: int, ego_code: int) -> Cause:
    """The cause named for a pair: its ego perturbation if any, else its object variant.

    :func:`earliest_conflicts` names single-perturbation pairs where it can, so both
    members are perturbed only when no single perturbation conflicts at all.
    """
    return EGO_CAUSES[ego_code] if ego_code != FORECAST else OBJECT_CAUSES[object_code]


def lane_change_offsets(
    s: torch.Tensor, s0: torch.Tensor, cfg: PerturbationConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """Longitudinal and lateral (>= 0) offsets after travelling ``s`` metres.

    The agent keeps straight for ``s0`` metres (its speed x ``lane_change_delay``), then
    moves at ``lane_change_angle_deg`` until it is ``lane_width`` to the side, then
    straight again. Travel is along the manoeuvre, so a stopped agent does not move.
    """
    theta = math.radians(cfg.lane_change_angle_deg)
    ramp = cfg.lane_width / math.sin(theta)
    u = (s - s0).clamp(0.0, ramp)
    return s - u * (1.0 - math.cos(theta)), u * math.sin(theta)


def object_variants(
    pos: torch.Tensor,
    vel: torch.Tensor,
    heading: torch.Tensor,
    times: torch.Tensor,
    codes: list[int],
    cfg: PerturbationConfig,
    yaw_rate: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Object trajectories per variant and whether each variant is static.

    :param pos: (M, 2) current centres [m]; ``vel``: (M, 2) [m/s]; ``heading``: (M, 2)
        unit vectors the lane change is measured from; ``times``: (K,) [s].
    :param yaw_rate: (M,) [rad/s]: forecast and speed-up follow a circle arc (constant
        speed and turn rate) instead of a straight line; None: straight (the paper).
    :returns: (M, V, K, 2) trajectories and (M, V) bool static flags.
    """
    speed = torch.linalg.vector_norm(vel, dim=1)
    # speed_up_delta (0 in the paper) makes a stopped agent move along its heading
    fast = cfg.speed_up_factor * vel + cfg.speed_up_delta * heading
    if yaw_rate is None:
        forecast = pos[:, None] + vel[:, None] * times[None, :, None]
        sped_up = pos[:, None] + fast[:, None] * times[None, :, None]
    else:  # both arcs in one call: half the tensor ops
        n = pos.shape[0]
        both = arc(pos.repeat(2, 1), torch.cat([vel, fast]), yaw_rate.repeat(2), times)
        forecast, sped_up = both[:n], both[n:]
    k_stop = min(cfg.hard_stop_index, times.shape[0] - 1)
    normal = torch.stack([-heading[:, 1], heading[:, 0]], dim=1)
    trajs, static = [], []
    slow = speed < cfg.static_speed
    ahead = None  # both lane changes share the travel along the heading
    for code in codes:
        if code == FORECAST:
            trajs.append(forecast)
            static.append(slow)
        elif code == HARD_STOP:
            trajs.append(forecast[:, k_stop : k_stop + 1].expand_as(forecast))
            static.append(torch.ones_like(speed, dtype=torch.bool))
        elif code == SPEED_UP:
            trajs.append(sped_up)
            static.append(speed * cfg.speed_up_factor + cfg.speed_up_delta < cfg.static_speed)
        else:
            side = 1.0 if code == LANE_LEFT else -1.0
            if ahead is None:
                s = speed[:, None] * times[None]
                lon, lat = lane_change_offsets(s, (speed * cfg.lane_change_delay)[:, None], cfg)
                ahead = pos[:, None] + lon[..., None] * heading[:, None]
                aside = lat[..., None] * normal[:, None]
            trajs.append(ahead + side * aside)
            static.append(slow)
    return torch.stack(trajs, dim=1), torch.stack(static, dim=1)


def arc(
    pos: torch.Tensor, vel: torch.Tensor, omega: torch.Tensor, times: torch.Tensor
) -> torch.Tensor:
    """(M, K, 2) positions at constant speed and turn rate ``omega`` (M,) from ``vel``."""
    speed = torch.linalg.vector_norm(vel, dim=1)
    theta = torch.atan2(vel[:, 1], vel[:, 0])[:, None]
    w = omega[:, None]
    straight = w.abs() < 1e-4
    w_safe = torch.where(straight, torch.ones_like(w), w)
    turned = theta + w * times[None]
    r = speed[:, None] / w_safe
    dx = torch.where(straight, speed[:, None] * times[None] * torch.cos(theta),
                     r * (torch.sin(turned) - torch.sin(theta)))  # fmt: skip
    dy = torch.where(straight, speed[:, None] * times[None] * torch.sin(theta),
                     r * (torch.cos(theta) - torch.cos(turned)))  # fmt: skip
    return pos[:, None] + torch.stack([dx, dy], dim=-1)


def _segment_directions(seg: torch.Tensor, seg_len: torch.Tensor) -> torch.Tensor:
    """Unit directions of polyline segments; zero-length ones take the last valid one."""
    valid = seg_len > 1e-9
    ar = torch.arange(seg.shape[0], device=seg.device)
    last = torch.cummax(torch.where(valid, ar, -1), dim=0).values
    unit = seg / seg_len.clamp(min=1e-9)[:, None]
    x_axis = torch.eye(2, dtype=seg.dtype, device=seg.device)[0]  # made on the device
    return torch.where((last >= 0)[:, None], unit.index_select(0, last.clamp(min=0)), x_axis)


Polyline = tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]


def plan_polyline(plan: torch.Tensor) -> Polyline:
    """The (K, 2) plan as a polyline from the ego origin: (K + 1, 2) vertices, (K, 2)
    segments, (K,) their lengths and (K + 1,) the arclength at each vertex."""
    poly = torch.cat([torch.zeros_like(plan[:1]), plan], dim=0)
    seg = poly[1:] - poly[:-1]
    seg_len = torch.linalg.vector_norm(seg, dim=1)
    cum = torch.cat([torch.zeros_like(seg_len[:1]), torch.cumsum(seg_len, 0)])
    return poly, seg, seg_len, cum


def ego_lane_changes(
    line: Polyline, speed: float, sides: list[float], cfg: PerturbationConfig
) -> list[torch.Tensor]:
    """The plan (:func:`plan_polyline`) with a lane change to each side (+1 left, -1
    right) laid along it: offsets follow the plan's own shape."""
    poly, seg, seg_len, cum = line
    s0 = torch.full_like(cum[1:], speed * cfg.lane_change_delay)
    lon, lat = lane_change_offsets(cum[1:], s0, cfg)
    i = (torch.searchsorted(cum, lon, right=True) - 1).clamp(0, seg.shape[0] - 1)
    direction = _segment_directions(seg, seg_len).index_select(0, i)
    normal = torch.stack([-direction[:, 1], direction[:, 0]], dim=1)
    ahead = poly.index_select(0, i) + (lon - cum.index_select(0, i))[:, None] * direction
    # side * (lat * normal) is (side * lat) * normal exactly: side is +-1
    aside = lat[:, None] * normal
    return [ahead + side * aside for side in sides]


def ego_speed_up(
    line: Polyline,
    path: torch.Tensor,
    path_step: float,
    times: torch.Tensor,
    cfg: PerturbationConfig,
) -> torch.Tensor:
    """The plan (:func:`plan_polyline`) sped up along the reference path: arclength
    ``factor * s + delta * t``.

    The plan follows ``path`` (the IDM planner drives along it), so its arclength is the
    polyline length from the ego origin; ``times`` (K,) are the waypoint times [s].
    """
    s = line[3][1:]
    return along_path(path, path_step, cfg.speed_up_factor * s + cfg.speed_up_delta * times)


def ego_variants(
    plan: torch.Tensor,
    speed: float,
    codes: list[int],
    cfg: PerturbationConfig,
    path: torch.Tensor | None = None,
    path_step: float = 1.0,
    times: torch.Tensor | None = None,
) -> torch.Tensor:
    """(V, K, 2) ego trajectories per variant code from the (K, 2) plan.

    With ``speed_up_delta > 0``, a ``path`` and ``times``, the speed-up follows the path
    (:func:`ego_speed_up`); otherwise it scales the plan (the authors' way).
    """
    k_stop = min(cfg.hard_stop_index, plan.shape[0] - 1)
    sides = {LANE_LEFT: 1.0, LANE_RIGHT: -1.0}
    lane = [code for code in codes if code in sides]
    along = cfg.speed_up_delta > 0 and path is not None and times is not None
    # one polyline for the speed-up along the path and both lane changes
    line = plan_polyline(plan) if lane or (along and SPEED_UP in codes) else None
    made = {FORECAST: plan, HARD_STOP: plan[k_stop : k_stop + 1].expand_as(plan)}
    if SPEED_UP in codes:
        if along and line is not None and path is not None and times is not None:
            made[SPEED_UP] = ego_speed_up(line, path, path_step, times, cfg)
        else:
            made[SPEED_UP] = cfg.speed_up_factor * plan
    if lane and line is not None:
        changed = ego_lane_changes(line, speed, [sides[c] for c in lane], cfg)
        made.update(zip(lane, changed, strict=True))
    return torch.stack([made[code] for code in codes], dim=0)


def earliest_conflicts(
    objects: torch.Tensor,
    static: torch.Tensor,
    usable: torch.Tensor,
    ego: torch.Tensor,
    cfg: PerturbationConfig,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Earliest closest-approach conflict of every object over all variant pairs.

    A pair conflicts when its closest approach (same-time centre distance) is under the
    safety distance of the object variant (static or moving); its index is the argmin.
    The score uses the earliest index over all pairs. The cause is named after the
    earliest single perturbation (object variants against the plan, or ego variants
    against the forecast; object first on ties), falling back to the best pair when only
    double perturbations conflict.

    :param objects: (M, Vo, K, 2); ``static``: (M, Vo) bool; ``usable``: (M,) bool.
    :param ego: (Ve, K, 2).
    :returns: (M,) int64 conflict index (K when none); (M,) object and (M,) ego
        variant positions of the best pair; (M,) object and (M,) ego variant positions
        of the pair the cause is named after.
    """
    n_k = objects.shape[2]
    # Waypoint-major (K, M, Vo, Ve) with x and y apart: torch reduces a leading dim of a
    # contiguous tensor many times faster than a short trailing one (argmin over the last
    # dim cost 0.5 ms per tick). Same arithmetic (a sum of two squares is x*x + y*y), and
    # torch.min along a dim returns the first minimal index, as argmin does.
    o = objects.permute(2, 3, 0, 1).contiguous()  # (K, 2, M, Vo)
    e = ego.permute(1, 2, 0).contiguous()  # (K, 2, Ve)
    dx = o[:, 0, :, :, None] - e[:, 0, None, None, :]
    dy = o[:, 1, :, :, None] - e[:, 1, None, None, :]
    d_min, k_min = torch.min(torch.sqrt(dx * dx + dy * dy), dim=0)
    tau = torch.where(static, cfg.static_distance, cfg.moving_distance)[:, :, None]
    return pick_earliest(torch.where(d_min < tau, k_min, n_k), usable, n_k)


def pick_earliest(
    index: torch.Tensor, usable: torch.Tensor, n_k: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The earliest pair and the pair the cause is named after (see
    :func:`earliest_conflicts`) from (M, Vo, Ve) conflict indices (K when none)."""
    n_obj, n_ov, n_ev = index.shape
    # (M, Ve, Vo), ego-major: object variants against the actual plan come first.
    index = torch.where(usable[:, None, None], index, n_k).transpose(1, 2)
    best = torch.argmin(index.reshape(n_obj, n_ev * n_ov), dim=1)
    first = index.reshape(n_obj, -1).gather(1, best[:, None]).squeeze(1)
    ov, ev = best % n_ov, best // n_ov
    o_obj, e_ego = torch.argmin(index[:, 0, :], dim=1), torch.argmin(index[:, :, 0], dim=1)
    i_obj = index[:, 0, :].gather(1, o_obj[:, None]).squeeze(1)
    i_ego = index[:, :, 0].gather(1, e_ego[:, None]).squeeze(1)
    zero = torch.zeros_like(ov)
    by_obj = (i_obj <= i_ego) & (i_obj < n_k)
    by_ego = ~by_obj & (i_ego < n_k)
    name_o = torch.where(by_obj, o_obj, torch.where(by_ego, zero, ov))
    name_e = torch.where(by_obj, zero, torch.where(by_ego, e_ego, ev))
    return first, ov, ev, name_o, name_e
