"""Nearest path segment of many points, searched chunk by chunk (torch, one device)."""

from __future__ import annotations

import math

import torch

# Segments per chunk of the corridor search: points are tested against a chunk's AABB
# first, then against its segments only.
CHUNK = 8


def nearest_segment(
    p: torch.Tensor, a: torch.Tensor, ab: torch.Tensor, seg_len: torch.Tensor, half: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For (P, 2) points: nearest segment (lowest index on ties), its distance and t.

    Exact for every point within ``half`` of the path: its nearest segment lies in a
    chunk whose AABB grown by ``half`` holds the point.
    """
    n_seg, dev = a.shape[0], p.device
    n_chunk = -(-n_seg // CHUNK)
    pad = torch.arange(n_chunk * CHUNK, device=dev).clamp(max=n_seg - 1)
    ca = a.index_select(0, pad).view(n_chunk, CHUNK, 2)
    cb = (a + ab).index_select(0, pad).view(n_chunk, CHUNK, 2)
    lo = torch.minimum(ca, cb).amin(1) - half
    hi = torch.maximum(ca, cb).amax(1) + half
    x, y = p[:, 0:1], p[:, 1:2]
    cand = (x >= lo[None, :, 0]) & (x <= hi[None, :, 0]) & (y >= lo[None, :, 1])
    pi, ci = torch.nonzero(cand & (y <= hi[None, :, 1]), as_tuple=True)
    # Gathers by index_select / gather: tensor indexing costs several times as much.
    seg_ids = pad.view(n_chunk, CHUNK).index_select(0, ci)
    flat = seg_ids.view(-1)
    sa = a.index_select(0, flat).view(-1, CHUNK, 2)
    sab = ab.index_select(0, flat).view(-1, CHUNK, 2)
    sl = seg_len.index_select(0, flat).view(-1, CHUNK)
    ap = p.index_select(0, pi)[:, None, :] - sa
    # The dot product as x*x' + y*y' (what a sum over a trailing dim of two gives, without
    # torch's slow short-dim reduction); the norm stays torch's (its rounding differs).
    t = ((ap[..., 0] * sab[..., 0] + ap[..., 1] * sab[..., 1]) / (sl * sl)).clamp(0.0, 1.0)
    d = torch.linalg.vector_norm(ap - t[..., None] * sab, dim=-1)
    # Per pair: best segment of its chunk; per point: best pair (ties: lowest segment).
    d_pair, local = torch.min(d, dim=1)  # first minimal index, as argmin
    seg_pair = seg_ids.gather(1, local[:, None]).squeeze(1)
    t_pair = t.gather(1, local[:, None]).squeeze(1)
    n_pts = p.shape[0]
    inf = torch.full((n_pts,), math.inf, dtype=p.dtype, device=dev)
    d_min = inf.scatter_reduce(0, pi, d_pair, reduce="amin")
    is_min = d_pair == d_min.index_select(0, pi)
    seg = torch.full((n_pts,), n_seg, dtype=torch.int64, device=dev)
    seg = seg.scatter_reduce(0, pi, torch.where(is_min, seg_pair, n_seg), reduce="amin")
    # One chosen pair per point at most: a segment lies in one chunk only.
    chosen = torch.nonzero(is_min & (seg_pair == seg.index_select(0, pi))).flatten()
    t_pt = torch.zeros_like(inf).index_copy_(
        0, pi.index_select(0, chosen), t_pair.index_select(0, chosen)
    )
    return seg.clamp(max=n_seg - 1), d_min, t_pt
