"""naogait: an omnidirectional walking engine for the NAO humanoid.

The engine (``naogait.WalkEngine``) and the NAO V6 backend need only numpy, scipy and msgpack;
the simulation (``naogait.sim``), figures and the command line need the ``sim`` extra.
"""

from naogait.errors import (
    InvalidCommand,
    InvalidInput,
    InvalidTarget,
    ModelDataError,
    NaogaitError,
    ProtocolError,
)
from naogait.model import JOINT_NAMES, LOLA_JOINT_NAMES, NaoModel
from naogait.signals import JointCommand, SensorFrame

__version__ = "0.1.0"

__all__ = [
    "JOINT_NAMES",
    "LOLA_JOINT_NAMES",
    "InvalidCommand",
    "InvalidInput",
    "InvalidTarget",
    "JointCommand",
    "ModelDataError",
    "NaoModel",
    "NaogaitError",
    "ProtocolError",
    "SensorFrame",
    "__version__",
]


def __getattr__(name: str) -> object:
    """Lazy access to the engine, so that ``import naogait`` stays light."""
    if name in ("WalkEngine", "WalkConfig"):
        from naogait import engine

        return getattr(engine, name)
    raise AttributeError(f"module 'naogait' has no attribute {name!r}")
