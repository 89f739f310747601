"""Where a Rerun recording also streams while it is written (a live viewer). Importing it costs nothing: the
Rerun SDK is imported only when a sink is made."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["LiveStream"]


@dataclass(frozen=True)
class LiveStream:
    """Where the recording also streams while it is written: ``connect`` to a viewer's gRPC server at ``url``
    (``sapling up --view`` spawns the native viewer), or ``serve`` a gRPC server on ``host``:``port`` that
    viewers connect to (``sapling up --serve-web``, whose web viewer connects to it). The text form is what the
    recorder's ``--live`` option takes: ``connect=rerun+http://127.0.0.1:9876/proxy`` or
    ``serve=0.0.0.0:9876``."""

    kind: str
    url: str = ""
    host: str = "127.0.0.1"
    port: int = 9876

    @classmethod
    def parse(cls, text: str) -> LiveStream | None:
        """``""`` (none), ``connect=URL`` or ``serve=HOST:PORT``; raises ValueError naming what is wrong."""
        if not text:
            return None
        kind, sep, rest = text.partition("=")
        if kind == "connect" and sep and rest.startswith(("rerun://", "rerun+http://", "rerun+https://")):
            return cls("connect", url=rest)
        if kind == "serve" and sep:
            host, _, port = rest.rpartition(":")
            if host and port.isdigit() and 0 < int(port) < 65536:
                return cls("serve", host=host, port=int(port))
        raise ValueError(f"--live {text!r}: expected connect=rerun+http://HOST:PORT/proxy or serve=HOST:PORT")

    def sink(self) -> Any:
        """The Rerun sink that streams there."""
        import rerun as rr

        if self.kind == "connect":
            return rr.GrpcSink(self.url)
        return rr.GrpcServerSink(bind_ip=self.host, port=self.port, server_memory_limit="1GiB")

    @property
    def viewer_url(self) -> str:
        """The gRPC address a viewer connects to."""
        return self.url if self.kind == "connect" else f"rerun+http://{self.host}:{self.port}/proxy"
