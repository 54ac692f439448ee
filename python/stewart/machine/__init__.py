"""A real machine: its file, the bring-up over CANopen, the ``stewart machine`` commands.

:mod:`stewart.machine.file` reads machine files, :mod:`stewart.machine.session` brings the
drives up and runs the supervised loop, :mod:`stewart.machine.cli` holds the commands.
docs/machine.md is the guide.
"""

from stewart.machine.file import Bus, Machine, MachineFileError, load_machine, read_machine

__all__ = ["Bus", "Machine", "MachineFileError", "load_machine", "read_machine"]
