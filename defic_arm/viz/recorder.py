"""A meshcat window that needs no server: the scene is recorded, then written as one self-contained page.

:func:`defic_arm.viz.export_html` needs no server: the scene is recorded by :class:`SceneRecorder`, which stands
in for meshcat's server-backed window, and written with meshcat's viewer script inlined.
"""

from __future__ import annotations

import base64
import html
import importlib.resources
import json
from typing import Any

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

from defic_arm.errors import DeficArmError


class SceneRecorder:
    """A stand-in for meshcat's ``ViewerWindow`` that keeps the scene instead of sending it to a server.

    ``meshcat.Visualizer(window=SceneRecorder())`` takes every drawing command as usual. The recorder files
    the commands in a tree of paths the way meshcat's server does (a new ``set_object`` on a path replaces the
    old object and its properties, ``delete`` drops a subtree), and :meth:`get_scene` writes the page that
    ``Visualizer.static_html()`` returns: the viewer script inlined and the commands embedded, replayed in the
    server's order when the page loads. Nothing is started and no port is opened.
    """

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.title = "MeshCat"
        #: HTML put after the viewer, with the page's ``viewer`` in scope (:mod:`defic_arm.viz.overlay`).
        self.overlay = ""

    def send(self, command: Any) -> None:
        """File one meshcat command (``SetObject``, ``SetTransform``, ..., or Pinocchio's mesh objects)."""
        data = command.lower()
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise DeficArmError(f"meshcat command {kind!r} cannot be saved in a static page")

    def commands(self) -> list[bytes]:
        """Return the msgpack-packed commands that rebuild the scene, in the order the page replays them.

        Node by node, parents first, as meshcat's server replays its tree; the animations come last, once every
        node they move exists with its properties. (meshcat's server sends an animation where it sits in the
        tree, before the nodes below it: three.js's mixer then takes the properties set after it for values of
        its own, and skips them when the animation comes back to those values, such as the end of a run.)
        """
        packed: list[bytes] = []
        animations: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                packed.append(node.object)
            packed.extend(node.properties)
            if node.transform is not None:
                packed.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return packed + animations

    def get_scene(self) -> str:
        """Return the scene as one self-contained HTML page (what ``Visualizer.static_html()`` returns)."""
        viewer_js = importlib.resources.files("meshcat").joinpath("viewer/dist/main.min.js").read_text("utf-8")
        encoded = [base64.b64encode(c).decode("ascii") for c in self.commands()]
        return _PAGE.format(
            title=html.escape(self.title), viewer_js=viewer_js, commands=json.dumps(encoded), overlay=self.overlay
        )

    def __repr__(self) -> str:
        return "<SceneRecorder (no server)>"


#: The static page. The commands sit in a JSON block and are replayed synchronously, in order.
_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<meta name="generator" content="defic_arm.viz.recorder">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
body {{ overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script type="application/json" id="meshcat-commands">{commands}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = JSON.parse(document.getElementById("meshcat-commands").textContent);
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>
{overlay}
</body>
</html>
"""


def _offline_visualizer() -> meshcat.Visualizer:
    """Make a ``meshcat.Visualizer`` backed by a :class:`SceneRecorder`: no server, ``static_html()`` works."""
    return meshcat.Visualizer(window=SceneRecorder())
