"""Backends that connect the walking engine to a robot.

- :mod:`naogait.backends.lola`: the NAO V6 over LoLA, the low-level socket interface of
  NAOqi 2.8 (``shared/nao/lola.md``). It needs only numpy, scipy and msgpack, so it runs on
  the robot.
- :mod:`naogait.backends.lola_peer`: the MuJoCo simulation served behind a LoLA-compatible
  socket, so any LoLA client (naogait's own first) can be tested without a robot.

Nothing is imported here, so ``import naogait.backends`` stays light.
"""
