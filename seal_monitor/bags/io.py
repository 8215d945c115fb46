"""Transitional (issue 12): the bag I/O moved into the modules of :mod:`seal_monitor.bags`
(errors, types, qos, topics, storage*, bag, info, read, write). Import from the package or
those modules; this shim goes once no committed file imports ``.io``."""

from . import *  # noqa: F403
from . import __all__  # noqa: F401
