"""Drive backends: the core's CiA 402 drive layer (``stewart._core.Cia402Master``) on a bus.

- :mod:`stewart.drives.canopen`: six CiA 402 drives over CANopen (python-canopen and
  python-can; ``pip install 'stewart[canopen]'``);
- :mod:`stewart.drives.sim`: six simulated CiA 402 drives as CANopen nodes on the same bus, to
  run the backend without hardware.

See ``docs/machine.md``.
"""
