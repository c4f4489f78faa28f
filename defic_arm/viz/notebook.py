"""The run's 3-D view inline in a notebook, self-contained: it needs no server and no live kernel.

:func:`inline` embeds the page of :func:`~defic_arm.viz.export.page_html` in an ``<iframe srcdoc>``: the
notebook's saved output holds the whole scene, so the view still plays once the kernel has stopped, on
GitHub's or nbviewer's rendering, or on a remote kernel. :func:`defic_arm.viz.show` is the live option.
"""

from __future__ import annotations

import html
from typing import Any

from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory
from defic_arm.viz.export import page_html


def inline(robot: Robot, trajectory: Trajectory, *, height: int = 480, fps: float = 15, **kwargs: Any) -> Any:
    """An ``IPython.display.HTML`` object showing the run's animation in an iframe (end a cell with it)."""
    import warnings

    from IPython.display import HTML

    page = page_html(robot, trajectory, fps=fps, **kwargs)
    frame = (
        f'<iframe srcdoc="{html.escape(page, quote=True)}" style="width: 100%; height: {int(height)}px; '
        'border: 1px solid #ddd;" sandbox="allow-scripts"></iframe>'
    )
    with warnings.catch_warnings():  # IPython suggests IFrame, which takes a URL: srcdoc is the point here
        warnings.filterwarnings("ignore", message="Consider using IPython.display.IFrame")
        return HTML(frame)


__all__ = ["inline"]
