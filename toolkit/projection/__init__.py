"""Perspective models and perspective maps (picture <-> unit view directions)."""
