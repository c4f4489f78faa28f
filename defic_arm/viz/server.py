"""The meshcat server as a child process that listens where it is told and dies with its parent.

meshcat 0.3's own server (``meshcat.servers.zmqserver``) serves its web page on every interface
(``0.0.0.0`` and ``[::]``), so that any host that can reach the machine watches the scene, and it outlives a
parent that is killed. This entry point runs the same bridge with its web server bound to ``--host`` only
(the loopback interface by default) and polls its parent: when the parent is gone, however it ended
(SIGKILL, a closed terminal), the server exits and frees its ports. Started by
:func:`defic_arm.viz.live.start_server`; it prints ``zmq_url=...`` and ``web_url=...`` as meshcat's does.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import tornado.ioloop
from meshcat.servers.zmqserver import ZMQWebSocketBridge

#: How often the server checks that its parent is alive [ms].
PARENT_POLL_MS = 500


class BoundBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its web server bound to ``host`` alone."""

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
