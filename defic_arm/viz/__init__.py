"""Viewers of a run: matplotlib figures (:mod:`~defic_arm.viz.plots`) and the 3-D meshcat replay.

The replay, as a live viewer or as one self-contained HTML page, is built from:

=====================================  ==========================================================
:mod:`~defic_arm.viz.scene`            the drawing: meshes, surface, paths, arrows, camera
:mod:`~defic_arm.viz.framing`          the arrows' scale and where the camera stands
:mod:`~defic_arm.viz.animation`        the frames and their keyframes (:func:`build_animation`)
:mod:`~defic_arm.viz.recorder`         a meshcat window that records the scene instead of serving it
:mod:`~defic_arm.viz.overlay`          the page's legend, force readout and playback controls
:mod:`~defic_arm.viz.export`           the HTML page (:func:`export_html`, :func:`page_html`)
:mod:`~defic_arm.viz.notebook`         the page inline in a notebook, self-contained (:func:`inline`)
:mod:`~defic_arm.viz.live`             the live viewer (:func:`show`), on one server per process
:mod:`~defic_arm.viz.server`           that server: bound to one address, ending with its parent
=====================================  ==========================================================

Importing this package starts nothing: a meshcat server is started only by :func:`show`.
"""

from defic_arm.viz.animation import build_animation
from defic_arm.viz.export import export_html, page_html
from defic_arm.viz.live import show
from defic_arm.viz.notebook import inline

__all__ = [
    # the 3-D replay
    "build_animation",
    "export_html",
    "inline",
    "page_html",
    "show",
]
