"""What the run's page shows over the 3-D view: a legend, a live readout of the force, and the playback controls.

meshcat's own animation controls sit at the bottom of its control tree (Open Controls, Animations, default),
closed when the page opens, and its scene has no key to its colours. The page of
:func:`defic_arm.viz.export_html` (and of the notebook view) adds, in plain HTML over the view:

- **a legend** (a band along the top, ``#defic-legend``, folded by a click on its title): what the robot
  and the law are, what each colour means (measured force, desired force, travelled path, desired path, the
  surface), the arrows' scale in words, and how to move the camera;
- **the playback controls** (a bar at the bottom, ``#defic-controls``): play / pause (also the space bar),
  a time scrubber, the time, a readout of the normal contact force against the desired one at the frame
  shown (``#defic-readout``), and the playback speed.

The camera of :mod:`defic_arm.viz.framing` leaves room for both bands.

The controls drive meshcat's animator (``viewer.animator``: ``play``, ``pause``, ``seek``); a script on the
page, or a test, can do the same through ``window.deficView`` (``play()``, ``pause()``, ``seek(t)``,
``end()``, ``duration``). Nothing is loaded from elsewhere.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from dataclasses import dataclass, field

#: Playback speeds offered, as multiples of real time.
SPEEDS = (0.1, 0.25, 0.5, 1.0, 2.0)


@dataclass(frozen=True)
class LegendEntry:
    """One line of the legend.

    Attributes:
        kind: How its swatch is drawn: ``"arrow"``, ``"wide-arrow"``, ``"line"`` or ``"patch"``.
        color: Its colour, as ``0xRRGGBB``.
        text: What it is.
    """

    kind: str
    color: int
    text: str


@dataclass(frozen=True)
class Overlay:
    """Everything the legend, the readout and the controls show.

    Attributes:
        title: The first line (robot, law).
        subtitle: The second (the scenario or the run), may be empty.
        entries: The legend's lines.
        notes: Lines in small print under them (the arrows' scale, how to move the camera).
        fps: Frames per second of the animation.
        duration: Its length [s].
        readout: ``(label, unit, values)`` shown for the frame on screen: one value per frame.
    """

    title: str
    subtitle: str
    entries: Sequence[LegendEntry]
    notes: Sequence[str]
    fps: float
    duration: float
    readout: Sequence[tuple[str, str, Sequence[float]]] = field(default_factory=tuple)


def _swatch(entry: LegendEntry) -> str:
    color = f"#{entry.color:06x}"
    return f'<span class="defic-swatch defic-{html.escape(entry.kind)}" style="--c: {color}"></span>'


def overlay_html(overlay: Overlay) -> str:
    """The HTML (style, elements and script) that the page puts after meshcat's viewer (``viewer`` in scope)."""
    items = "".join(f"<li>{_swatch(e)}<span>{html.escape(e.text)}</span></li>" for e in overlay.entries)
    notes = f"<p class='defic-note'>{' · '.join(html.escape(n) for n in overlay.notes)}</p>" if overlay.notes else ""
    speeds = "".join(f'<option value="{s:g}"{" selected" if s == 1.0 else ""}>{s:g}&times;</option>' for s in SPEEDS)
    data = {
        "fps": overlay.fps,
        "duration": overlay.duration,
        "readout": [
            {"label": lab, "unit": unit, "values": [round(float(v), 4) for v in values]}
            for lab, unit, values in overlay.readout
        ],
    }
    subtitle = f'<span class="defic-subtitle"> · {html.escape(overlay.subtitle)}</span>' if overlay.subtitle else ""
    controls_hidden = " hidden" if overlay.duration <= 0 else ""
    step = 1.0 / overlay.fps
    return _TEMPLATE.format(
        title=html.escape(overlay.title),
        subtitle=subtitle,
        items=items,
        notes=notes,
        duration=f"{overlay.duration:g}",
        step=f"{step:g}",
        speeds=speeds,
        hidden=controls_hidden,
        data=json.dumps(data).replace("</", "<\\/"),
    )


_TEMPLATE = """
<style>
.defic-panel {{ position: absolute; z-index: 10; font: 12px/1.35 system-ui, -apple-system, "Segoe UI", sans-serif;
  color: #1a1a1a; background: rgba(255, 255, 255, 0.86); border-radius: 6px; box-shadow: 0 1px 4px rgba(0,0,0,.3);
  box-sizing: border-box; }}
#defic-legend {{ top: 6px; left: 6px; right: 256px; padding: 4px 9px; font-size: 11.5px; }}
#defic-legend summary {{ cursor: pointer; white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }}
#defic-legend .defic-title {{ font-weight: 600; }}
#defic-legend .defic-subtitle {{ color: #444; }}
#defic-legend:not([open]) {{ right: auto; opacity: 0.85; }}
#defic-legend ul {{ list-style: none; margin: 2px 0 0; padding: 0; display: flex; flex-wrap: wrap; gap: 1px 16px; }}
#defic-legend li {{ display: flex; align-items: center; gap: 7px; white-space: nowrap; }}
.defic-swatch {{ flex: none; display: inline-block; width: 24px; height: 10px; position: relative; }}
.defic-arrow {{ height: 4px; background: var(--c); margin: 3px 6px 3px 0; width: 18px; }}
.defic-arrow::after, .defic-wide-arrow::after {{ content: ""; position: absolute; right: -6px; top: 50%;
  transform: translateY(-50%); border-left: 8px solid var(--c); border-top: 6px solid transparent;
  border-bottom: 6px solid transparent; }}
.defic-wide-arrow {{ height: 8px; background: var(--c); margin: 1px 6px 1px 0; width: 18px; }}
.defic-line {{ height: 2px; background: var(--c); margin: 4px 0; }}
.defic-patch {{ height: 12px; background: var(--c); opacity: 0.8; border: 1px solid rgba(0,0,0,.25); }}
.defic-note {{ margin: 1px 0 0; color: #555; font-size: 10.5px; }}
#defic-controls {{ bottom: 8px; left: 50%; transform: translateX(-50%); padding: 4px 10px; display: flex;
  align-items: center; gap: 8px; width: min(760px, calc(100% - 24px)); }}
#defic-controls[hidden] {{ display: none; }}
#defic-play {{ flex: none; width: 34px; height: 26px; font-size: 14px; cursor: pointer; }}
#defic-time {{ flex: 1; min-width: 60px; }}
#defic-clock, #defic-readout {{ font-variant-numeric: tabular-nums; white-space: nowrap; }}
#defic-readout {{ color: #333; overflow: hidden; text-overflow: ellipsis; max-width: 45%; }}
</style>
<details id="defic-legend" class="defic-panel" role="note" aria-label="legend" open>
<summary title="show / hide the legend"><span class="defic-title">{title}</span>{subtitle}</summary>
<ul>{items}</ul>
{notes}
</details>
<div id="defic-controls" class="defic-panel" role="group" aria-label="playback"{hidden}>
<button id="defic-play" type="button" title="play / pause (space bar)" aria-label="play">&#9654;</button>
<input id="defic-time" type="range" min="0" max="{duration}" step="{step}" value="0" aria-label="time [s]">
<span id="defic-clock">0.00 s</span>
<span id="defic-readout" aria-live="off"></span>
<select id="defic-speed" title="playback speed" aria-label="playback speed">{speeds}</select>
</div>
<script type="application/json" id="defic-data">{data}</script>
<script>
(function () {{
  var data = JSON.parse(document.getElementById("defic-data").textContent);
  var animator = viewer.animator;
  var button = document.getElementById("defic-play"), scrub = document.getElementById("defic-time");
  var clock = document.getElementById("defic-clock"), speed = document.getElementById("defic-speed");
  var readout = document.getElementById("defic-readout");
  var shown = -1, wasPlaying = null;
  function now() {{ return Math.min(Math.max(animator.time || 0, 0), data.duration); }}
  function render(t) {{
    var frame = Math.max(0, Math.round(t * data.fps));
    if (!animator.playing || document.activeElement !== scrub) scrub.value = t;
    clock.textContent = t.toFixed(2) + " / " + data.duration.toFixed(2) + " s";
    if (frame !== shown) {{
      shown = frame;
      var parts = [];
      data.readout.forEach(function (r) {{
        var v = r.values[Math.min(frame, r.values.length - 1)];
        if (v !== undefined) parts.push(r.label + " " + v.toFixed(2) + " " + r.unit);
      }});
      readout.textContent = parts.join(" · ");
    }}
    if (animator.playing !== wasPlaying) {{
      wasPlaying = animator.playing;
      button.innerHTML = animator.playing ? "&#10074;&#10074;" : "&#9654;";
      button.setAttribute("aria-label", animator.playing ? "pause" : "play");
    }}
  }}
  function seek(t) {{
    t = Math.min(Math.max(+t, 0), data.duration);
    animator.pause();
    animator.seek(t);
    animator.display_progress(t);
    render(t);
  }}
  function play() {{
    if (now() >= data.duration - 1e-9) seek(0);
    animator.play();
  }}
  button.addEventListener("click", function () {{ if (animator.playing) animator.pause(); else play(); }});
  scrub.addEventListener("input", function () {{ seek(scrub.value); }});
  speed.addEventListener("change", function () {{ animator.mixer.timeScale = +speed.value; }});
  document.addEventListener("keydown", function (event) {{
    var tag = (event.target && event.target.tagName) || "";
    if (event.code === "Space" && tag !== "INPUT" && tag !== "SELECT" && tag !== "BUTTON") {{
      event.preventDefault();
      button.click();
    }}
  }});
  (function tick() {{ render(now()); requestAnimationFrame(tick); }})();
  window.deficView = {{
    duration: data.duration, play: play, seek: seek,
    pause: function () {{ animator.pause(); }}, end: function () {{ seek(data.duration); }}
  }};
}})();
</script>
"""
