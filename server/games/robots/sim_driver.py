"""The simulated robot driver, and the simulated court that couples it to the camera simulator.

`SimulatedDriver` delivers commands into a `CourtWorld` the way the Bluetooth link would: a cut
link (`cut_link`) drops them unacknowledged, and the ball then keeps its last command until its
motion timeout runs out, as a Sphero does. `SimulatedCourt` steps world, camera and clock together
so a closed loop (camera -> tracker -> controller -> driver) runs exactly as it would on hardware.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from server.games.robots.camera import Frame, SimulatedIRCamera
from server.games.robots.driver import RobotDriver
from server.games.robots.world import CourtWorld


class SimulatedDriver(RobotDriver):
    """Robot i of the world is named `names[i]` (default "ball0", "ball1", ...)."""

    def __init__(self, world: CourtWorld, names: list[str] | None = None, motion_timeout: float = 2.0) -> None:
        super().__init__(names or [f"ball{i}" for i in range(world.n_balls)])
        if len(self.robots) != world.n_balls:
            raise ValueError("one name per ball of the world")
        self.world = world
        self.motion_timeout = motion_timeout
        self._index = {name: i for i, name in enumerate(self.robots)}
        self._cut: set[str] = set()
        self._last_command = dict.fromkeys(self.robots, 0.0)
        self.max_speed = world.physics.max_speed

    def index(self, robot: str) -> int:
        return self._index[robot]

    def cut_link(self, robot: str, battery_dead: bool = False) -> None:
        """Fault injection: the ball stops answering (radio range, interference); with a dead
        battery its motors also stop and it rolls out freely."""
        self._cut.add(robot)
        if battery_dead:
            self.world.powered[self._index[robot]] = False

    def restore_link(self, robot: str) -> None:
        self._cut.discard(robot)

    def enforce_motion_timeout(self) -> None:
        """Balls whose last command is older than the timeout stop by themselves."""
        for robot, i in self._index.items():
            if self.world.time - self._last_command[robot] > self.motion_timeout:
                self.world.command(i, 0.0, self.world.cmd_heading[i])

    def _send(self, robot: str, op: str, speed: float, heading: float) -> bool:
        if robot in self._cut:
            return False
        i = self._index[robot]
        self._last_command[robot] = self.world.time
        if op == "roll":
            self.world.command(i, speed, heading)
        elif op == "stop":
            self.world.command(i, 0.0, heading)
        return True


@dataclass
class SimulatedCourt:
    """World + simulated IR camera + simulated driver, advanced one camera frame at a time."""

    world: CourtWorld
    fps: float = 30.0
    camera: SimulatedIRCamera = field(init=False)
    driver: SimulatedDriver = field(init=False)

    def __post_init__(self) -> None:
        self.camera = SimulatedIRCamera(self.world, seed=self.world.seed + 7)
        self.driver = SimulatedDriver(self.world)

    def step(self) -> Frame:
        """Advance one frame period and return what the camera sees then."""
        self.world.step(1.0 / self.fps)
        self.driver.enforce_motion_timeout()
        return self.camera.read()
