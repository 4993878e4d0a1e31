"""NAO V6 backend over LoLA: the public names in one place.

``naogait.backends.lola`` needs only numpy, scipy and msgpack (it runs on the robot). The
parts:

- :mod:`~naogait.backends.lola_config`: :class:`LolaConfig` (every setting, with its unit and
  reason) and :class:`LedScheme`;
- :mod:`~naogait.backends.lola_protocol`: the wire format (896-byte sensor packet, actuator
  map, LEDs), encode and decode;
- :mod:`~naogait.backends.lola_safety`: :class:`SafetySupervisor`, the per-frame state
  machine (ramps, stale-frame fallback, safe crouch);
- :mod:`~naogait.backends.lola_client`: :class:`LolaClient`, connect and run, walk requests
  from any thread;
- :mod:`~naogait.backends.lola_session`: the packet loop of one run with the deadline
  watchdog; :mod:`~naogait.backends.lola_stream` frames the byte stream
  (:class:`PacketReader`), :mod:`~naogait.backends.lola_worker` runs the engine on its own
  thread (:class:`EngineWorker`), :mod:`~naogait.backends.lola_log` keeps the per-frame log
  (:class:`LolaLog`) and the :class:`LolaRunResult`.

Example::

    import naogait
    from naogait.backends.lola import LolaClient

    model = naogait.NaoModel.default()
    engine = naogait.WalkEngine(model, naogait.WalkConfig.nao_v6())   # 12 ms cycle
    client = LolaClient(engine)                 # socket /tmp/robocup
    client.command(0.1, 0.0, 0.0)               # walks once the ramp-up is over
    result = client.run(duration=20.0)          # then stands, crouches, releases
    result.log.save("run.npz")

The same client runs against the simulation: ``naogait sim-lola --socket PATH`` in one shell,
``naogait robot --socket PATH --vx 0.1 --duration 20`` in another.
"""

from naogait.backends.lola_client import LolaClient, LolaConnectionError
from naogait.backends.lola_config import FSR_UNIT_TO_NEWTON, LedScheme, LolaConfig
from naogait.backends.lola_log import END_REASONS, LED_STATES, LolaLog, LolaRunResult
from naogait.backends.lola_protocol import (
    ACTUATOR_KEY_LENGTHS,
    SENSOR_KEY_LENGTHS,
    SENSOR_PACKET_SIZE,
    LedFrame,
    LolaActuatorPacket,
    LolaSensorPacket,
    MalformedPacket,
    decode_actuator_packet,
    decode_sensor_packet,
    encode_actuator_packet,
    pack_sensor_map,
    sensor_map,
)
from naogait.backends.lola_safety import Phase, SafetySupervisor, crouch_pose
from naogait.backends.lola_stream import PacketReader
from naogait.backends.lola_worker import EngineWorker

__all__ = [
    "ACTUATOR_KEY_LENGTHS",
    "END_REASONS",
    "FSR_UNIT_TO_NEWTON",
    "LED_STATES",
    "SENSOR_KEY_LENGTHS",
    "SENSOR_PACKET_SIZE",
    "EngineWorker",
    "LedFrame",
    "LedScheme",
    "LolaActuatorPacket",
    "LolaClient",
    "LolaConfig",
    "LolaConnectionError",
    "LolaLog",
    "LolaRunResult",
    "LolaSensorPacket",
    "MalformedPacket",
    "PacketReader",
    "Phase",
    "SafetySupervisor",
    "crouch_pose",
    "decode_actuator_packet",
    "decode_sensor_packet",
    "encode_actuator_packet",
    "pack_sensor_map",
    "sensor_map",
]
