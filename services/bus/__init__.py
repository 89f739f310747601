"""The bus layer every process shares: session config, key registry, message types and codec, node loop."""

from . import messages
from .keys import KEYS, Keys
from .node import Node, RequestError
from .session import BusConfig, add_bus_arguments, free_tcp_endpoint, open_session

__all__ = ["KEYS", "BusConfig", "Keys", "Node", "RequestError", "add_bus_arguments", "free_tcp_endpoint",
           "messages", "open_session"]
