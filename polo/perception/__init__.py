"""Perception: detector models producing per-pixel goal / receptacle scores."""

from polo.perception.detector import DeticLikeDetector, GroundTruthDetector

__all__ = ["DeticLikeDetector", "GroundTruthDetector"]
