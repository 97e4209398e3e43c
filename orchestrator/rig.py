"""The rig protocol's other side: a process that serves a plant FMU behind it, standing in for the hardware.

Protocol (UDP, one datagram each way per communication step, little-endian, models/rig_bridge/readme.md):

    command  (bridge -> rig, 36 bytes): uint32 magic 0x53485452 ("RTHS"), uint32 sequence, uint32 kind
             (0: y_gc in m, 1: adjusted command u in m/s^2, 2: end of the run), float64 t (s, start of the
             step), float64 h (s), float64 command (held over the step)
    reply    (rig -> bridge, 40 bytes): uint32 magic, uint32 sequence (of the command it answers),
             float64 x_m (m), float64 F_m (N), float64 x (m, true or = x_m), float64 f_a (N), all at t + h

Sequence 0 starts a run: the emulator (re)initialises its plant. A command with another sequence than the
expected one is not answered (the bridge then reports the lost packet when its timeout expires). Kind 2
(``END``, not answered) ends the run: the bridge sends it when the master frees it.

Heartbeat: the commands are the heartbeat. When none has come for ``heartbeat`` seconds during a run (the rths
side died or hangs), the rig side ramps its command linearly from the last one to zero over ``ramp_time`` by
itself and says so (a line on stdout, and ``ramps``); after an END it does the same, quietly (the master's own
safe stop has normally brought the command to zero by then).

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
IDLE = 0.5  # s without a command between runs: prepare the next one
END = 2     # the command kind that ends a run


class Emulator:
    def __init__(self, plant_path: Path, parameters: dict, port: int, host: str = "127.0.0.1",
                 heartbeat: float = 0.5, ramp_time: float = 1.0):
        self.plant_path, self.parameters = Path(plant_path), dict(parameters)
        self.heartbeat, self.ramp_time = heartbeat, ramp_time
        self.ramps: list[dict] = []  # every ramp-down: why, from which step, the commands applied, x_m
        self.active = False          # a run is going: a missing command is a lost heartbeat
        self.last = (0.0, 0.0, 0.0)  # the last command answered: (t + h, h, command)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError:
            self.sock.close()  # an address that cannot be bound: the caller says so, nothing left open
            raise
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
        print(f"rig emulator: run {self.runs} started (command {['y_gc', 'u'][kind]})", flush=True)

    def serve(self, steps: int | None = None) -> None:
        """Answer commands (forever, or for ``steps`` of them)."""
        served = 0
        while steps is None or served < steps:
            self.sock.settimeout(self.heartbeat if self.active else IDLE)
            try:
                data, peer = self.sock.recvfrom(64)
            except socket.timeout:
                if self.active:  # the computer stopped answering: come to rest alone
                    self.ramp_down(f"no command for {self.heartbeat:g} s after step {self.expected - 1}")
                elif self.ready is None:  # between runs: the next run's plant, ready before its first command
                    self.ready = self._instance(self.kind, 0.0)
                continue
            if len(data) != COMMAND.size:
                continue
            magic, sequence, kind, t, h, command = COMMAND.unpack(data)
            if magic != MAGIC:
                continue
            if kind == END:
                if self.active:
                    self.ramp_down(f"the run ended after {self.expected} steps", quiet=True)
                    print(f"rig emulator: run {self.runs} ended by the bridge after {self.expected} steps", flush=True)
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
            self.active, self.last = True, (t + h, h, command)
            served += 1

    def ramp_down(self, why: str, quiet: bool = False) -> dict:
        """Step the plant alone with its command ramped linearly from the last one to zero over ramp_time:
        command(t_end + i h) = c0 (1 - i / n), i = 0 .. n, n = ramp_time / h (the master's law, safe_stop.py)."""
        import numpy as np
        t, h, c0 = self.last
        n = max(1, round(self.ramp_time / h)) if h > 0 else 1
        commands = c0 * (1.0 - np.arange(n + 1) / n) + 0.0
        x_m = np.zeros(n + 1)
        slave = self.fmu.slave
        for i, command in enumerate(commands):
            slave.setReal([self.command_vr], [float(command)])
            x_m[i] = slave.getReal(self.out_vr[:1])[0]
            if i < n:
                slave.doStep(t + i * h, h)
        from .fmu import free
        free(self.fmu)  # the run is over: later commands of it are not answered (the bridge reports that)
        self.fmu, self.active = None, False
        ramp = {"why": why, "t": t, "steps": n, "commands": commands, "x_m": x_m}
        self.ramps.append(ramp)
        if not quiet:
            print(f"rig emulator: {why} (t = {t:.6f} s): ramped the command from {c0:.6g} to 0 over "
                  f"{n * h:g} s ({n} steps); x_m = {x_m[-1]:.6g} m", flush=True)
        return ramp

    def close(self) -> None:
        from .fmu import free
        for fmu in (self.fmu, self.ready[2] if self.ready else None):
            if fmu is not None:
                free(fmu)
        self.sock.close()
