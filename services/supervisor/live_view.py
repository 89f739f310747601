"""Watching a run live: the native Rerun viewer (``--view``) or Rerun's web viewer for a browser
(``--serve-web [PORT]``), fed by the recorder's live stream with the same blueprint as the file.

``--view`` spawns the native viewer (it needs a display) and has the recorder stream to its gRPC server.
``--serve-web`` has the recorder host a gRPC server, and serves the web viewer's files from this process (the
supervisor's, which lives as long as the run), pointed at that server; the URL to open is printed. The file
recording (``run.rrd``) is written as always.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
from dataclasses import dataclass
from urllib.parse import quote

from ..recording.live import LiveStream

__all__ = ["DEFAULT_WEB_PORT", "LiveView", "add_live_arguments", "live_view"]

DEFAULT_WEB_PORT = 9090
DEFAULT_GRPC_PORT = 9876


class LiveViewError(ValueError):
    """A live-view option that cannot be honoured; the message says why and what to do."""


@dataclass(frozen=True)
class LiveView:
    """What the recorder streams to (``stream``), and, for the web, the page to open."""

    stream: LiveStream
    page_url: str = ""

    @property
    def recorder_arg(self) -> str:
        """The recorder's ``--live`` value."""
        if self.stream.kind == "connect":
            return f"connect={self.stream.url}"
        return f"serve={self.stream.host}:{self.stream.port}"


def add_live_arguments(p: argparse.ArgumentParser) -> None:
    """``--view``, ``--serve-web [PORT]``, ``--web-host HOST`` (for up and explore)."""
    g = p.add_argument_group("watching it live")
    g.add_argument("--view", action="store_true",
                   help="open the native Rerun viewer on the live run (needs a display)")
    g.add_argument("--serve-web", nargs="?", type=int, const=DEFAULT_WEB_PORT, default=None, metavar="PORT",
                   help=f"serve Rerun's web viewer of the live run on PORT (default {DEFAULT_WEB_PORT}) and print the "
                        "URL a browser opens")
    g.add_argument("--web-host", default="0.0.0.0", metavar="HOST",
                   help="the interface the web viewer and its stream listen on (default 0.0.0.0: other machines "
                        "can watch; 127.0.0.1 keeps it to this one)")


def _free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def _a_free_port(host: str, first: int) -> int:
    for port in range(first, first + 100):
        if _free(host, port):
            return port
    raise LiveViewError(f"no free port for the live stream on {host} between {first} and {first + 99}")


def _shown_host(host: str) -> str:
    """The host a browser should use: this machine's name when listening on every interface."""
    return socket.gethostname() if host in ("0.0.0.0", "") else host


def live_view(args: argparse.Namespace) -> LiveView | None:
    """Set up what ``--view`` / ``--serve-web`` ask for (before the run starts); None when neither."""
    view, web = getattr(args, "view", False), getattr(args, "serve_web", None)
    if view and web is not None:
        raise LiveViewError("--view and --serve-web are two ways to watch: choose one")
    if view:
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise LiveViewError("--view needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); use "
                                "--serve-web to watch in a browser instead")
        import rerun as rr

        from ..recording.rerun_writer import make_blueprint

        port = _a_free_port("127.0.0.1", DEFAULT_GRPC_PORT)
        try:
            rr.spawn(port=port, connect=False, default_blueprint=make_blueprint())
        except Exception as exc:  # the viewer binary is missing or cannot start: say which
            raise LiveViewError(f"--view: the Rerun viewer did not start: {exc}") from None
        return LiveView(LiveStream("connect", url=f"rerun+http://127.0.0.1:{port}/proxy"))
    if web is None:
        return None
    host = args.web_host
    if not 0 < web < 65536:
        raise LiveViewError(f"--serve-web {web}: a port is 1-65535")
    if not _free(host, web):
        raise LiveViewError(f"--serve-web {web}: the port is in use on {host} (pass another port)")
    grpc = _a_free_port(host, DEFAULT_GRPC_PORT if web != DEFAULT_GRPC_PORT else web + 1)
    stream = LiveStream("serve", host=host, port=grpc)
    shown = _shown_host(host)
    viewer = f"rerun+http://{shown}:{grpc}/proxy"
    import rerun as rr

    rr.serve_web_viewer(web_port=web, open_browser=False, connect_to=viewer)
    page = f"http://{shown}:{web}/?url={quote(viewer, safe='')}"
    if host in ("0.0.0.0", ""):
        print(f"[sapling] the live view listens on every interface (ports {web} and {grpc}): anyone who reaches "
              "this machine can watch (but not control) the run; --web-host 127.0.0.1 keeps it local",
              file=sys.stderr)
    return LiveView(stream, page)
