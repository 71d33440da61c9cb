"""The meshcat server of :mod:`exo_pin.view.animation`, bound to the loopback address only.

meshcat 0.3.2's own server binds its ZeroMQ socket to 127.0.0.1 but its web port to every
interface; :func:`serve_main` runs meshcat's ``ZMQWebSocketBridge`` in a child process with the
web app's ``listen`` forced to ``127.0.0.1``. :class:`LiveViewer` starts that process, connects
a ``meshcat.Visualizer`` to it and ends it on close. meshcat is imported only inside functions.
"""

from __future__ import annotations

import contextlib
import io
import os
import queue
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..errors import ViewerError

LOOPBACK = "127.0.0.1"
"""The only address the viewer's server listens on."""
_SERVER_START_TIMEOUT_S = 30.0
_ZMQ_TIMEOUT_MS = 30_000


@contextlib.contextmanager
def answers_in_time() -> Iterator[None]:
    """A meshcat server that does not answer within the ZMQ timeout is a :class:`ViewerError`."""
    import zmq

    try:
        yield
    except zmq.error.Again:
        raise ViewerError(
            f"the meshcat server did not answer within {_ZMQ_TIMEOUT_MS / 1000:g} s"
        ) from None


@contextlib.contextmanager
def interrupt_on_termination() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into KeyboardInterrupt meanwhile, so the server is ended too.

    Only in the main thread (where Python delivers signals); elsewhere a no-op.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    names = [n for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n)]
    previous = {n: signal.signal(getattr(signal, n), interrupt) for n in names}
    try:
        yield
    finally:
        for n, handler in previous.items():
            signal.signal(getattr(signal, n), handler)


class LiveViewer:
    """A meshcat server on the loopback address and a ``meshcat.Visualizer`` connected to it.

    Use as a context manager (or call :meth:`close`): the server process ends with it.

    Attributes:
        url: the page to open (``http://127.0.0.1:<port>/static/``).
        zmq_url: the server's ZeroMQ address.
        vis: the connected ``meshcat.Visualizer``.
    """

    def __init__(self, proc: subprocess.Popen[bytes], zmq_url: str, url: str) -> None:
        self._proc = proc
        self.zmq_url = zmq_url
        self.url = url
        import zmq

        with warnings.catch_warnings():  # its server module uses a deprecated pyzmq API
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        sock = self.vis.window.zmq_socket
        sock.setsockopt(zmq.RCVTIMEO, _ZMQ_TIMEOUT_MS)
        sock.setsockopt(zmq.SNDTIMEO, _ZMQ_TIMEOUT_MS)

    @classmethod
    def start(cls, port: int | None = None) -> LiveViewer:
        """Start the server (see :func:`serve_main`) and connect to it.

        Raises:
            ViewerError: the server did not report its URLs within 30 s or exited.
        """
        package_root = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (package_root, env.get("PYTHONPATH", "")) if p
        )
        args = [
            sys.executable,
            "-u",
            "-c",
            "import sys; from exo_pin.view.server import serve_main; serve_main(sys.argv[1:])",
        ]
        args += ["--parent", str(os.getpid())]
        if port is not None:
            args += ["--port", str(int(port))]
        proc = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            start_new_session=True,  # Ctrl-C goes to us; we end the server ourselves
        )
        lines: queue.Queue[str | None] = queue.Queue()
        errors: list[str] = []
        _drain(proc.stdout, lines)
        _drain(proc.stderr, None, errors)
        found: dict[str, str] = {}
        deadline = time.monotonic() + _SERVER_START_TIMEOUT_S
        try:
            while len(found) < 2:
                try:
                    line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
                except queue.Empty:
                    raise ViewerError(
                        f"the meshcat server did not start within {_SERVER_START_TIMEOUT_S:g} s"
                    ) from None
                if line is None:
                    proc.wait(timeout=5)
                    raise ViewerError(
                        f"the meshcat server exited with code {proc.returncode}: "
                        + " | ".join(errors[-5:])
                    )
                key, _, value = line.partition("=")
                if key in ("zmq_url", "web_url"):
                    found[key] = value
            return cls(proc, found["zmq_url"], found["web_url"])
        except BaseException:
            _stop(proc)
            raise

    def alive(self) -> bool:
        """Whether the server process is still running."""
        return self._proc.poll() is None

    @property
    def pid(self) -> int:
        """The server's process id."""
        return self._proc.pid

    def close(self) -> None:
        """Disconnect and end the server (terminate, then kill after 5 s)."""
        with contextlib.suppress(Exception):
            self.vis.window.zmq_socket.close(linger=0)
        _stop(self._proc)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _drain(stream: Any, lines: queue.Queue[str | None] | None, keep: list[str] | None = None):
    """Read a child's pipe to its end in a daemon thread (so it can never fill up)."""

    def run() -> None:
        for raw in iter(stream.readline, b""):
            text = raw.decode("utf-8", "replace").strip()
            if lines is not None:
                lines.put(text)
            if keep is not None:
                keep.append(text)
                del keep[:-50]
        if lines is not None:
            lines.put(None)

    threading.Thread(target=run, daemon=True).start()


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


def serve_main(argv: Sequence[str]) -> None:
    """The server process: meshcat's ZMQ/WebSocket bridge, web port bound to 127.0.0.1 only.

    Prints ``zmq_url=…`` and ``web_url=…`` (as ``meshcat.servers.zmqserver`` does), then serves
    until terminated.
    """
    import argparse

    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    parser = argparse.ArgumentParser(prog="exo_pin.view.animation server")
    parser.add_argument("--port", type=int, default=None)
    parser.add_argument("--parent", type=int, default=None, help="exit when this process ends")
    args = parser.parse_args(list(argv))

    bound: list[int] = []

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen

            def listen_loopback(port: int, **kwargs: Any) -> Any:
                server = listen(port, address=LOOPBACK, **kwargs)
                for sock in getattr(server, "_sockets", {}).values():
                    bound.append(int(sock.getsockname()[1]))  # the port really listened on
                return server

            app.listen = listen_loopback
            return app

    try:
        bridge = LoopbackBridge(host=LOOPBACK, port=args.port)
    except OSError as exc:
        print(f"cannot listen on {LOOPBACK}:{args.port}: {exc.strerror or exc}", file=sys.stderr)
        raise SystemExit(1) from None
    if args.parent is not None:
        # Started in its own session (so that Ctrl-C reaches the parent only): if the parent
        # dies without ending us (SIGKILL), notice it and exit rather than linger.
        from tornado.ioloop import PeriodicCallback

        def orphaned() -> None:
            if os.getppid() != args.parent:
                bridge.ioloop.stop()

        PeriodicCallback(orphaned, 1000).start()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    web_url = str(bridge.web_url)
    if bound:
        import re

        web_url = re.sub(r":\d+/", f":{bound[0]}/", web_url, count=1)
    print(f"web_url={web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
