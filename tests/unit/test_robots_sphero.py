"""The real Sphero driver's command encoding, through spherov2, with a test BLE adapter.

The adapter stands where spherov2's BleakAdapter would (write / set_callback / close): it decodes
each Sphero API v1 packet that spherov2 writes and answers with an acknowledgement, or stays
silent to play a ball that stopped answering.
"""

import math
import threading

import pytest

pytest.importorskip("spherov2")

from spherov2.helper import packet_chk

from server.games.robots.driver import LinkState
from server.games.robots.sphero import SpheroDriver, heading_degrees, speed_byte

COMMAND_UUID = "22bb746f-2ba1-7554-2d6f-726568705327"
POWER_STATE = bytes([1, 2, 0x01, 0xA4, 0, 12, 0, 40])  # v1, charging, 4.20 V, 12 charges, 40 s


class FakeBleLink:
    instances: list["FakeBleLink"] = []

    def __init__(self, address: str) -> None:
        self.address = address
        self.packets: list[bytes] = []
        self.silent = False
        self._callback = None
        FakeBleLink.instances.append(self)

    def set_callback(self, uuid, callback) -> None:
        self._callback = callback

    def write(self, uuid: str, data: bytearray) -> None:
        if uuid != COMMAND_UUID:
            return  # the wake-up handshake
        packet = bytes(data)
        self.packets.append(packet)
        assert packet[:2] == b"\xff\xff" and packet[-1] == packet_chk(packet[2:-1])
        if not self.silent:  # acknowledge: [FF FF MRSP SEQ DLEN data CHK], as the robot would
            data = POWER_STATE if packet[2:4] == b"\x00\x20" else b""
            reply = bytearray([0xFF, 0xFF, 0x00, packet[4], len(data) + 1, *data])
            reply.append(packet_chk(reply[2:]))
            threading.Timer(0.005, self._callback, (uuid, reply)).start()

    def close(self) -> None:
        pass


def decoded(packet: bytes) -> tuple[int, int, list[int]]:
    """(device id, command id, data) of a v1 request [FF FF DID CID SEQ DLEN data CHK]."""
    assert packet[5] == len(packet) - 6
    return packet[2], packet[3], list(packet[6:-1])


@pytest.fixture
def driver():
    FakeBleLink.instances.clear()
    drv = SpheroDriver({"red": "AA:BB:CC:DD:EE:01"}, adapter_class=FakeBleLink, command_timeout=0.3)
    yield drv
    drv.close()


def test_speed_and_heading_encoding():
    assert speed_byte(1.0, 2.0) == 128 and speed_byte(5.0, 2.0) == 255 and speed_byte(-1, 2.0) == 0
    assert heading_degrees(math.pi / 2) == 90 and heading_degrees(-math.pi / 2) == 270
    assert heading_degrees(2 * math.pi) == 0


def test_roll_and_stop_become_sphero_roll_packets(driver):
    link = FakeBleLink.instances[0]
    assert link.address == "AA:BB:CC:DD:EE:01"
    assert driver.roll("red", 1.0, math.pi / 2)
    assert driver.stop("red")
    assert driver.ping("red")
    roll, stop, ping = (decoded(p) for p in link.packets)
    assert roll == (0x02, 0x30, [128, 0, 90, 1, 0])  # speed, heading MSB/LSB, GO, no reverse
    assert stop == (0x02, 0x30, [0, 0, 90, 0, 0])  # STOP keeps the last heading
    assert ping == (0x00, 0x20, [])  # get power state: the link probe
    assert link.packets[0][4] != link.packets[1][4]  # sequence numbers advance
    assert driver.link("red") == LinkState.CONNECTED


def test_a_silent_ball_is_noticed_within_the_timeout(driver):
    link = FakeBleLink.instances[0]
    link.silent = True
    assert not driver.roll("red", 0.5, 0.0)
    assert driver.link("red") == LinkState.UNRESPONSIVE
    assert not driver.roll("red", 0.5, 0.0)  # the stalled command blocks the queue: still down
    assert len(link.packets) == 1
    assert [e.code for e in driver.drain_events()] == ["robot_unresponsive"]


def test_close_stops_the_ball_and_disconnects():
    FakeBleLink.instances.clear()
    drv = SpheroDriver({"blue": "AA:BB:CC:DD:EE:02"}, adapter_class=FakeBleLink, command_timeout=0.3)
    drv.roll("blue", 0.4, 0.0)
    drv.close()
    assert decoded(FakeBleLink.instances[0].packets[-1]) == (0x02, 0x30, [0, 0, 0, 0, 0])
