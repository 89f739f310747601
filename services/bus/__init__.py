"""The bus layer every process shares: session config, key registry, message types, wire format, node loop."""

from . import messages, wire
from .keys import KEYS, Keys, robot_names
from .node import Node, RequestError
from .queues import BoundedQueue
from .session import BusConfig, add_bus_arguments, free_tcp_endpoint, open_session

__all__ = ["KEYS", "BoundedQueue", "BusConfig", "Keys", "Node", "RequestError", "add_bus_arguments",
           "free_tcp_endpoint", "messages", "open_session", "robot_names", "wire"]
