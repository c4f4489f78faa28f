"""Viewers of a run: the 3-D meshcat replay (:mod:`defic_arm.viz.meshcat_view`).

Importing this package starts nothing: a meshcat server is started only by :func:`show`.
"""

from defic_arm.viz.meshcat_view import build_animation, export_html, show

__all__ = [
    # meshcat_view: the 3-D replay
    "build_animation",
    "export_html",
    "show",
]
