"""The links study's self-checks: each link's internal loads arrive at its far pin's reaction.

Integrating ``N``, ``V`` and ``M`` from a link's first end must give, at its second end, the
reaction there and no moment (the pins carry none). The study already computes the worst
mismatch over the samples (:meth:`exo_pin.links.loads.LinkLoads.end_mismatch`); here it is set
against a limit relative to the link's largest pin reaction, since the integration is exact and
the mismatch is rounding only.
"""

from __future__ import annotations

import numpy as np

from ..selfcheck import Check, at_most
from .loads import LINK_NAMES
from .profiles import LinkProfiles

__all__ = ["END_MISMATCH_REL", "links_checks"]

END_MISMATCH_REL = 1e-9
"""Largest admissible end mismatch, as a fraction of the link's largest pin reaction [N] (and
of that reaction times the link's length for the moment [N·m]); at least 1 N (1 N·m) of scale."""


def links_checks(study: LinkProfiles) -> list[Check]:
    """Per link: the end force and end moment mismatch against their limits."""
    hint = "the link loads do not balance: report this with the inputs"
    out: list[Check] = []
    for name in LINK_NAMES:
        ld = study.loads[name]
        force, moment = ld.end_mismatch()
        peak = float(np.max(np.linalg.norm(ld.point_force_N, axis=-1)))
        n = ld.point_force_N.shape[0]
        out.append(
            at_most(
                f"{name} end forces vs pin reaction",
                force,
                END_MISMATCH_REL * max(1.0, peak),
                "N",
                detail=f"worst of {n} samples; largest reaction {peak:.4g} N",
                hint=hint,
            )
        )
        out.append(
            at_most(
                f"{name} end moment (pinned: 0)",
                moment,
                END_MISMATCH_REL * max(1.0, peak * ld.length_m),
                "N·m",
                detail=f"worst of {n} samples",
                hint=hint,
            )
        )
    return out
