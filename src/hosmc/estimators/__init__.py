"""State estimators for output feedback: Levant's robust exact differentiator."""

from .levant import DISCRETIZATIONS, LAMBDA, MAX_ORDER, differentiate, levant_step

__all__ = ["DISCRETIZATIONS", "LAMBDA", "MAX_ORDER", "differentiate", "levant_step"]
