"""mrrtool — analyses for mobile modular and reconfigurable robots from their joint logs.

Public API::

    from mrrtool import read_log, write_log, load_robot, JointLog
    log = read_log("run.mcap", robot=load_robot("mrr-2link"))
"""

__version__ = "0.1.0"

from .errors import BadInput, InvalidParameter, MissingSignal, MrrError, NotConverged, UsageError
from .io import read_log, write_log
from .log import JointLog
from .robot import RobotModel, load_robot

__all__ = [
    "__version__",
    "JointLog",
    "RobotModel",
    "load_robot",
    "read_log",
    "write_log",
    "MrrError",
    "BadInput",
    "InvalidParameter",
    "MissingSignal",
    "NotConverged",
    "UsageError",
]
