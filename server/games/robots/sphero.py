"""Real Sphero balls over Bluetooth LE, through the `spherov2` library and its `bleak` adapter.

`spherov2` is imported only when a driver is built (it is an optional extra: `pip install
'taiso[robots]'`), so the server runs without it. Each ball gets one worker thread: spherov2 blocks
for up to 10 s waiting for an acknowledgement, while a game must notice a silent ball within a
fraction of a second, so a command that is not acknowledged within `command_timeout` counts as
unanswered (and the ball is skipped until the pending command completes). The `adapter_class`
(spherov2's BLE boundary: `write`, `set_callback`, `close`) is replaceable, which is how the command
encoding is tested without radio hardware.

Encoding: speed m/s -> byte 0..255 of `max_speed`; heading radians (clockwise from above) ->
integer degrees 0..359; roll uses RollModes.GO, stop RollModes.STOP with the last heading; the
link probe (`ping`) asks for the power state.
"""

from __future__ import annotations

import contextlib
import math
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, NamedTuple

from server.games.robots.driver import RobotDriver


class _ToyInfo(NamedTuple):
    """What spherov2's toy classes read from a scan result."""

    address: str
    name: str


def speed_byte(speed: float, max_speed: float) -> int:
    return round(min(max(speed / max_speed, 0.0), 1.0) * 255)


def heading_degrees(heading: float) -> int:
    return round(math.degrees(heading)) % 360


class SpheroDriver(RobotDriver):
    """Connects to each address (name -> BLE address) on construction; `close()` releases them."""

    def __init__(
        self, addresses: dict[str, str], toy_class: Any = None, adapter_class: Any = None, command_timeout: float = 0.5
    ) -> None:
        super().__init__(list(addresses))
        from spherov2.commands.sphero import ReverseFlags, RollModes

        if toy_class is None:
            from spherov2.toy.sprk2 import Sprk2

            toy_class = Sprk2
        if adapter_class is None:
            from spherov2.adapter.bleak_adapter import BleakAdapter

            adapter_class = BleakAdapter
        self._modes, self._reverse = RollModes, ReverseFlags
        self.command_timeout = command_timeout
        self._toys: dict[str, Any] = {}
        self._workers: dict[str, ThreadPoolExecutor] = {}
        self._pending: dict[str, Future] = {}
        try:
            for name, address in addresses.items():
                toy = toy_class(_ToyInfo(address, name), adapter_class)
                toy.__enter__()
                self._toys[name] = toy
                self._workers[name] = ThreadPoolExecutor(1, thread_name_prefix=f"sphero-{name}")
        except Exception:
            self.close()
            raise

    def _send(self, robot: str, op: str, speed: float, heading: float) -> bool:
        pending = self._pending.get(robot)
        if pending is not None and not pending.done():
            return False  # still waiting for the last command: the link is stalled
        toy = self._toys[robot]
        if op == "roll":
            args = (speed_byte(speed, self.max_speed), heading_degrees(heading), self._modes.GO, self._reverse.OFF)
            future = self._workers[robot].submit(toy.roll, *args)
        elif op == "stop":
            future = self._workers[robot].submit(
                toy.roll, 0, heading_degrees(heading), self._modes.STOP, self._reverse.OFF
            )
        else:  # spherov2's ping only builds its packet; the power state is a real round trip
            future = self._workers[robot].submit(toy.get_power_state)
        self._pending[robot] = future
        try:
            future.result(timeout=self.command_timeout)
        except FutureTimeout:
            return False
        except Exception:  # any library or radio error means "not acknowledged"
            return False
        return True

    def close(self) -> None:
        """Stop the balls that still answer, then disconnect all (a dead link must not raise)."""
        for name, toy in self._toys.items():
            pending = self._pending.get(name)
            if pending is None or pending.done():
                with contextlib.suppress(Exception):
                    self._workers[name].submit(toy.roll, 0, 0, self._modes.STOP, self._reverse.OFF).result(
                        self.command_timeout
                    )
            self._workers[name].shutdown(wait=False, cancel_futures=True)
            with contextlib.suppress(Exception):
                toy.__exit__(None, None, None)
        self._toys.clear()
