"""Viewer-dependent maps: perspective map (eq. 34), brightness mask, multi-projector blend."""
