"""The status of a gait library's point: solved or failed (missing points have none)."""

SOLVED, FAILED = "solved", "failed"

__all__ = ["FAILED", "SOLVED"]
