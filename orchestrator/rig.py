"""The rig protocol's other side: a process that serves a plant FMU behind it, standing in for the hardware.

Protocol (UDP, one datagram each way per communication step, little-endian, models/rig_bridge/readme.md):

    command  (bridge -> rig, 36 bytes): uint32 magic 0x53485452 ("RTHS"), uint32 sequence, uint32 kind
             (0: y_gc in m, 1: adjusted command u in m/s^2), float64 t (s, start of the step), float64 h (s),
             float64 command (held over the step)
    reply    (rig -> bridge, 40 bytes): uint32 magic, uint32 sequence (of the command it answers),
             float64 x_m (m), float64 F_m (N), float64 x (m, true or = x_m), float64 f_a (N), all at t + h

Sequence 0 starts a run: the emulator (re)initialises its plant. A command with another sequence than the
expected one is not answered (the bridge then reports the lost packet when its timeout expires).

The plant of the next run is instantiated ahead, while no run is going (at start, and whenever commands have
stopped for IDLE seconds), so that the first steps of a real-time run are answered as fast as the others.
"""

from __future__ import annotations

import socket
import struct
from pathlib import Path

MAGIC = 0x53485452
COMMAND = struct.Struct("<IIIddd")
REPLY = struct.Struct("<IIdddd")
IDLE = 0.5  # s without a command: the run is over, prepare the next one


class Emulator:
    def __init__(self, plant_path: Path, parameters: dict, port: int, host: str = "127.0.0.1"):
        self.plant_path, self.parameters = Path(plant_path), dict(parameters)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.port = self.sock.getsockname()[1]
        self.fmu = None
        self.expected = 0
        self.runs = 0
        self.kind = 1  # the command the last run sent (the adjusted command u, the bridge's default)
        self.ready = self._instance(self.kind, 0.0)

    def _instance(self, kind: int, t: float):
        """(kind, t, a plant instantiated for a run of that command kind starting at t)."""
        from .fmu import instantiate, read_fmu
        fmu = read_fmu("rig", self.plant_path)
        instantiate(fmu, dict(self.parameters, command_input=kind), t, None)
        return kind, t, fmu

    def _start(self, kind: int, t: float) -> None:
        from .fmu import free
        if self.fmu is not None:
            free(self.fmu)
        ready, self.ready = self.ready, None
        if ready is not None and ready[:2] != (kind, t):
            free(ready[2])
            ready = None
        self.fmu = (ready or self._instance(kind, t))[2]
        self.kind = kind
        variables = self.fmu.variables
        self.command_vr = [variables["y_gc"].valueReference, variables["u"].valueReference][kind]
        self.out_vr = [variables[n].valueReference for n in ("x_m", "F_m", "x", "f_a")]
        self.expected = 0
        self.runs += 1

    def serve(self, steps: int | None = None) -> None:
        """Answer commands (forever, or for ``steps`` of them)."""
        served = 0
        self.sock.settimeout(IDLE)
        while steps is None or served < steps:
            try:
                data, peer = self.sock.recvfrom(64)
            except socket.timeout:  # between runs: the next run's plant, ready before its first command
                if self.ready is None:
                    self.ready = self._instance(self.kind, 0.0)
                continue
            if len(data) != COMMAND.size:
                continue
            magic, sequence, kind, t, h, command = COMMAND.unpack(data)
            if magic != MAGIC:
                continue
            if sequence == 0:
                self._start(kind, t)
            if self.fmu is None or sequence != self.expected:
                continue
            slave = self.fmu.slave
            slave.setReal([self.command_vr], [command])
            slave.doStep(t, h)
            x_m, F_m, x, f_a = slave.getReal(self.out_vr)
            self.sock.sendto(REPLY.pack(MAGIC, sequence, x_m, F_m, x, f_a), peer)
            self.expected += 1
            served += 1

    def close(self) -> None:
        from .fmu import free
        for fmu in (self.fmu, self.ready[2] if self.ready else None):
            if fmu is not None:
                free(fmu)
        self.sock.close()
