"""Multi-view estimation (SPEC §6): F, ESSAC, correction, two-view 3D.

Entry point: `estimate_multiview` (see server/estimation/multiview/estimate.py).
"""

from .estimate import MultiviewConfig, MultiviewIssue, MultiviewRecord, estimate_multiview

__all__ = ["MultiviewConfig", "MultiviewIssue", "MultiviewRecord", "estimate_multiview"]
