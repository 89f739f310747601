"""The supervisor: launch files, child processes, the watch-and-restart loop, and its commands."""

from .launch import LaunchError, LaunchFile, ServiceSpec, load_launch, parse_launch, shipped_launch
from .supervisor import Supervisor

__all__ = ["LaunchError", "LaunchFile", "ServiceSpec", "Supervisor", "load_launch", "parse_launch", "shipped_launch"]
