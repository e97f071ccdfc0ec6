"""A TCP relay on loopback between the browser and the server, so that a test can cut every
connection at once, as a dropped Wi-Fi does (both ends see the socket die), while new
connections still go through; or hold what the server sends for `delay_s` (a slow network, or a
server that answers late), changeable while it runs."""

from __future__ import annotations

import contextlib
import queue
import socket
import struct
import threading
import time


class TcpRelay:
    def __init__(self, target_port: int):
        self.target = ("127.0.0.1", target_port)
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.lock = threading.Lock()
        self.open: list[socket.socket] = []
        self.closed = False
        self.delay_s = 0.0  # how long the server's bytes are held before the browser gets them
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while not self.closed:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            if self.closed:
                client.close()
                return
            server = socket.create_connection(self.target)
            with self.lock:
                self.open += [client, server]
            threading.Thread(target=self._pipe, args=(client, server), daemon=True).start()
            threading.Thread(target=self._delayed_pipe, args=(server, client), daemon=True).start()

    @staticmethod
    def _pipe(src: socket.socket, dst: socket.socket) -> None:
        with contextlib.suppress(OSError):
            while data := src.recv(65536):
                dst.sendall(data)
        for s in (src, dst):
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)

    def _delayed_pipe(self, src: socket.socket, dst: socket.socket) -> None:
        """As _pipe, each chunk sent `delay_s` after it came (in order; a shorter delay applies at once)."""
        held: queue.Queue[tuple[float, bytes] | None] = queue.Queue()

        def release() -> None:
            with contextlib.suppress(OSError):
                while (item := held.get()) is not None:
                    came, data = item
                    while (wait := came + self.delay_s - time.monotonic()) > 0:
                        time.sleep(min(wait, 0.05))
                    dst.sendall(data)
            for s in (src, dst):
                with contextlib.suppress(OSError):
                    s.shutdown(socket.SHUT_RDWR)

        threading.Thread(target=release, daemon=True).start()
        with contextlib.suppress(OSError):
            while data := src.recv(65536):
                held.put((time.monotonic(), data))
        held.put(None)

    def drop_all(self) -> int:
        """Reset every connection now (RST, no WebSocket close); returns how many were cut."""
        with self.lock:
            cut, self.open = self.open, []
        for s in cut:
            with contextlib.suppress(OSError):
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                s.close()
        return len(cut) // 2

    def close(self) -> None:
        self.closed = True
        with contextlib.suppress(OSError):
            self.listener.shutdown(socket.SHUT_RDWR)  # wakes the blocked accept()
        self.listener.close()
        self.drop_all()
