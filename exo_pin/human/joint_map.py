"""Where a human model's joints sit in a larger model that holds them by name (the wearer's
combined model): the index map of their coordinates, built once per pair of models."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ParameterError

__all__ = ["joint_index_map"]

IndexMap = tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]

_CACHE: OrderedDict[tuple[int, int], tuple[pin.Model, pin.Model, IndexMap]] = OrderedDict()
_CACHE_SIZE = 16


def joint_index_map(src: pin.Model, dst: pin.Model, source: str) -> IndexMap:
    """``(dst_q, src_q, dst_v, src_v)``: ``q_dst[dst_q] = q_src[src_q]`` (and the same for v)
    for every joint of ``src`` found by name in ``dst``.

    Raises:
        ParameterError: ``dst`` lacks a joint of ``src`` (``source`` names where ``src`` came
            from), or holds it with another number of coordinates.
    """
    key = (id(src), id(dst))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is src and hit[1] is dst:
        _CACHE.move_to_end(key)
        return hit[2]
    dq: list[int] = []
    sq: list[int] = []
    dv: list[int] = []
    sv: list[int] = []
    for jid in range(1, src.njoints):
        name = src.names[jid]
        if not dst.existJointName(name):
            raise ParameterError(f"the model '{dst.name}' has no joint '{name}' of {source}")
        s, d = src.joints[jid], dst.joints[dst.getJointId(name)]
        if (s.nq, s.nv) != (d.nq, d.nv):
            raise ParameterError(
                f"joint '{name}' of '{dst.name}' has nq, nv = {d.nq}, {d.nv}; "
                f"expected {s.nq}, {s.nv}"
            )
        dq += range(d.idx_q, d.idx_q + d.nq)
        sq += range(s.idx_q, s.idx_q + s.nq)
        dv += range(d.idx_v, d.idx_v + d.nv)
        sv += range(s.idx_v, s.idx_v + s.nv)
    out: IndexMap = tuple(np.asarray(x, dtype=np.intp) for x in (dq, sq, dv, sv))  # type: ignore[assignment]
    _CACHE[key] = (src, dst, out)
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return out
