"""The meshcat server as a child process that listens where it is told and dies with its parent.

meshcat 0.3's own server (``meshcat.servers.zmqserver``) serves its web page on every interface
(``0.0.0.0`` and ``[::]``), so that any host that can reach the machine watches the scene, and it outlives a
parent that is killed. This entry point runs the same bridge with its web server bound to ``--host`` only
(the loopback interface by default), sends a browser that connects the animations after the nodes they move,
and polls its parent: when the parent is gone, however it ended
(SIGKILL, a closed terminal), the server exits and frees its ports. Started by
:func:`defic_arm.viz.live.start_server`; it prints ``zmq_url=...`` and ``web_url=...`` as meshcat's does.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import tornado.ioloop
from meshcat.servers.tree import walk
from meshcat.servers.zmqserver import ZMQWebSocketBridge

#: How often the server checks that its parent is alive [ms].
PARENT_POLL_MS = 500


class BoundBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its web server bound to ``host`` alone, and the animations sent last.

    A browser that connects is sent the scene node by node, as meshcat does, but the animations after every
    node (see :meth:`defic_arm.viz.recorder.SceneRecorder.commands` for why).
    """

    def send_scene(self, websocket: Any) -> None:
        """Send the whole scene to a browser that has just connected, the animations last."""
        animations = []
        for node in walk(self.tree):
            if node.object is not None:
                websocket.write_message(node.object, binary=True)
            for p in node.properties:
                websocket.write_message(p, binary=True)
            if node.transform is not None:
                websocket.write_message(node.transform, binary=True)
            if node.animation is not None:
                animations.append(node.animation)
        for animation in animations:
            websocket.write_message(animation, binary=True)

    def make_app(self) -> Any:
        """Meshcat's tornado application, whose ``listen`` binds to ``self.host``."""
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kwargs: listen(port, address=self.host, **kwargs)
        return app


def main(argv: list[str] | None = None) -> None:
    """Run the server until the parent ``--parent`` is gone."""
    parser = argparse.ArgumentParser(description="defic_arm's meshcat server (bound to one address)")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--parent", type=int, required=True)
    args = parser.parse_args(argv)
    bridge = BoundBridge(host=args.host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def check_parent() -> None:
        if os.getppid() != args.parent:
            os._exit(0)

    tornado.ioloop.PeriodicCallback(check_parent, PARENT_POLL_MS).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":  # pragma: no cover - run as a child process
    main()
