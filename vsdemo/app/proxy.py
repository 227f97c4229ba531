"""Several ``vsdemo serve`` processes behind nginx, started as ``README: Serving a class`` says, and measured.

A class larger than one process carries (a Python process draws on about
one core, the GIL) is served by one ``vsdemo serve --port P`` per core and
nginx in front of them, with the configuration ``vsdemo serve
--print-nginx-config`` prints (``nginx.py``). ``behind_nginx`` starts that:
the backends on free ports, each awaited until it says "vsdemo: serving",
then nginx, unprivileged or not, in a prefix of its own under the temporary
directory (its pid file, temporary files; errors on its stderr), awaited
until its port answers; everything is stopped when the block ends, however
it ends. ``proxy_classroom_figures`` plays ``load.classroom`` through
nginx's port and adds what each process did meanwhile: the tabs it held
(its established connections, read in ``/proc/net/tcp``), the cores it used
and how long it waited for one (the kernel's schedstat: on a shared machine
the figures say so). ``tests/test_nginx.py`` uses the first, ``vsdemo
bench`` the second.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from .load import classroom
from .nginx import nginx_config
from .server import stopping_with_me

#: where nginx is when it is not on the PATH (a user's PATH often lacks the sbin directories)
NGINX_PLACES = ("/usr/sbin/nginx", "/usr/local/sbin/nginx", "/usr/local/nginx/sbin/nginx")
#: the longest wait for a backend's "vsdemo: serving" line, and for nginx's port (s)
START_TIMEOUT = 60.0
#: how often the processes' CPU time and connections are read while the tabs play (s)
SAMPLE_EVERY = 0.25


def nginx_binary() -> str | None:
    """The nginx program, or None when this machine has none."""
    found = shutil.which("nginx")
    if found:
        return found
    return next((place for place in NGINX_PLACES if os.access(place, os.X_OK)), None)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Server:
    """``python -m vsdemo serve --port PORT`` in a process of its own, its output read (and kept) by a thread."""

    def __init__(self, port: int, lesson: str | None = None):
        self.port = port
        command = [sys.executable, "-m", "vsdemo", "serve", *([lesson] if lesson else []), "--port", str(port)]
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                        env=stopping_with_me())
        self.lines: list[str] = []
        self.serving = threading.Event()
        threading.Thread(target=self._read, daemon=True, name="vsdemo-serve-output").start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:  # never block the server on its output
            self.lines.append(line.rstrip("\n"))
            if line.startswith("vsdemo: serving"):
                self.serving.set()

    def wait_serving(self, timeout: float = START_TIMEOUT) -> None:
        deadline = time.monotonic() + timeout
        while not self.serving.wait(0.05):
            if self.process.poll() is not None or time.monotonic() > deadline:
                said = "; ".join(line for line in self.lines[-3:] if line.strip()) or "nothing"
                raise RuntimeError(f"vsdemo serve --port {self.port} did not start (it said: {said})")

    def stop(self) -> None:
        _stop(self.process)


class Nginx:
    """nginx on ``config`` in the prefix ``prefix`` (a directory of its own), in the foreground: its master is
    ``process``, its errors on ``process.stderr``."""

    def __init__(self, config: str, prefix: Path, port: int):
        binary = nginx_binary()
        if binary is None:
            raise FileNotFoundError("nginx is not installed (apt-get install -y nginx)")
        self.prefix, self.port = Path(prefix), port
        conf = self.prefix / "nginx.conf"
        conf.write_text(config, encoding="utf-8")
        self.process = subprocess.Popen(
            [binary, "-p", f"{self.prefix}/", "-c", str(conf), "-g", f"daemon off; pid {self.prefix}/nginx.pid;"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.workers: list[int] = []
        self.lines: list[str] = []  # what nginx said on stderr, read by a thread (a full pipe would stop it)
        self._reader = threading.Thread(target=self._read, daemon=True, name="vsdemo-nginx-output")
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stderr is not None
        for line in self.process.stderr:
            self.lines.append(line.rstrip("\n"))

    def wait_listening(self, timeout: float = START_TIMEOUT) -> None:
        deadline = time.monotonic() + timeout
        while True:
            if self.process.poll() is not None:
                self._reader.join(timeout=5.0)
                said = "; ".join(self.lines[-5:]) or "nothing"
                raise RuntimeError(f"nginx stopped at its start (exit {self.process.returncode}): {said}")
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1.0).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"nginx does not answer on port {self.port} after {timeout:g} s") from None
                time.sleep(0.05)
        self.workers = children(self.process.pid)

    def stop(self) -> None:
        _stop(self.process)
        for pid in self.workers:  # a worker whose master was killed would go on serving
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        self._reader.join(timeout=5.0)


def _stop(process: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGTERM (a clean stop for vsdemo serve and for nginx), then SIGKILL after ``timeout``."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (nginx's workers)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    if int(stat.read().rsplit(")", 1)[1].split()[1]) == pid:
                        found.append(int(entry))
            except (OSError, IndexError, ValueError):
                continue  # gone meanwhile
    return found


def cpu_seconds(pid: int) -> float | None:
    """User and system CPU time of ``pid`` so far (s), None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def waited_seconds(pid: int) -> float | None:
    """How long the threads of ``pid`` have waited for a core while ready to run (s; the kernel's schedstat,
    its live threads only), None once it is gone: a process that waits as long as it runs shares its cores."""
    total = 0.0
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    for task in tasks:
        try:
            with open(f"/proc/{pid}/task/{task}/schedstat") as stat:
                total += int(stat.read().split()[1]) / 1e9
        except (OSError, IndexError, ValueError):
            continue  # a thread that ended meanwhile
    return total


def established(ports: Sequence[int]) -> dict[int, int]:
    """How many established TCP connections each of ``ports`` of this machine has accepted (its end of them,
    read in /proc/net/tcp and tcp6): behind nginx, the tabs each backend holds."""
    counts = {port: 0 for port in ports}
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(table) as rows:
                next(rows)
                for row in rows:
                    local, state = row.split()[1], row.split()[3]
                    port = int(local.rsplit(":", 1)[1], 16)
                    if state == "01" and port in counts:  # 01: TCP_ESTABLISHED
                        counts[port] += 1
        except FileNotFoundError:  # no IPv6 here
            continue
    return counts


@dataclass
class Proxied:
    """What ``behind_nginx`` started: nginx's ``port`` (the class's), the backends and nginx."""

    port: int
    servers: list[Server]
    nginx: Nginx
    config: str
    backend_ports: list[int] = field(init=False)

    def __post_init__(self) -> None:
        self.backend_ports = [server.port for server in self.servers]


def _default_config(backend_ports: list[int], port: int) -> str:
    return nginx_config(backend_ports, f"127.0.0.1:{port}")


@contextmanager
def behind_nginx(backends: int = 2, config: Callable[[list[int], int], str] = _default_config,
                 lesson: str | None = None) -> Iterator[Proxied]:
    """``backends`` vsdemo serve processes on free ports and nginx on another, on ``config(backend_ports,
    port)`` (by default ``nginx_config``, listening on 127.0.0.1 only), until the block ends; then every
    process is stopped and nginx's prefix removed."""
    servers: list[Server] = []
    nginx: Nginx | None = None
    prefix = Path(tempfile.mkdtemp(prefix="vsdemo-nginx-"))
    prefix.chmod(0o755)  # a root nginx's workers run as another user: they reach their temporary files
    try:
        servers = [Server(free_port(), lesson) for _ in range(backends)]
        for server in servers:  # started together, awaited in turn
            server.wait_serving()
        port = free_port()
        text = config([server.port for server in servers], port)
        nginx = Nginx(text, prefix, port)
        nginx.wait_listening()
        yield Proxied(port, servers, nginx, text)
    finally:
        if nginx is not None:
            nginx.stop()
        for server in servers:
            server.stop()
        shutil.rmtree(prefix, ignore_errors=True)


class _Sampler:
    """Reads each process's CPU time and each backend's connections every ``SAMPLE_EVERY`` s, in a thread."""

    def __init__(self, pids: dict[str, list[int]], ports: list[int]):
        self.pids, self.ports = pids, ports
        self.samples: list[tuple[float, dict[str, float], dict[int, int]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="vsdemo-proxy-sampler")
        self._thread.start()

    def _run(self) -> None:
        while True:
            now = time.monotonic()
            cpu = {name: sum(cpu_seconds(pid) or 0.0 for pid in pids) for name, pids in self.pids.items()}
            cpu.update({f"{name} waited": sum(waited_seconds(pid) or 0.0 for pid in pids)
                        for name, pids in self.pids.items()})
            cpu["clients"] = time.process_time()  # this process: the tabs' websocket clients
            self.samples.append((now, cpu, established(self.ports)))
            if self._stop.wait(SAMPLE_EVERY):
                return

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def between(self, t0: float, t1: float) -> tuple[dict[str, float], dict[int, int]]:
        """Cores used by each process from ``t0`` to ``t1`` (from the samples nearest inside), and the most
        connections each backend held meanwhile."""
        inside = [s for s in self.samples if t0 <= s[0] <= t1] or self.samples[-2:]
        (a, cpu0, _), (b, cpu1, _) = inside[0], inside[-1]
        span = max(b - a, 1e-9)
        cores = {name: round((cpu1[name] - cpu0[name]) / span, 2) for name in cpu1}
        held = {port: max(s[2][port] for s in inside) for port in self.ports}
        return cores, held


def proxy_classroom_figures(backends: int = 2, tabs: int = 60, seconds: float = 8.0) -> dict[str, Any]:
    """``tabs`` tabs play at once through nginx in front of ``backends`` vsdemo serve processes (the default
    lesson), clients in this process (``load.classroom``): the timeline updates per second that reached each tab
    (median, minimum), the median delay from Play to a tab's first update, the errors, and for each backend the
    tabs it held, the cores it used while they played and the cores' worth of time it waited for one
    (``waited_cores``: near ``cpu_cores`` or above, the machine was shared); nginx's cores and this process's
    (the clients decoding what the tabs receive, on the same machine) too."""
    with behind_nginx(backends) as proxied:
        names = {f"backend {server.port}": [server.process.pid] for server in proxied.servers}
        names["nginx"] = [proxied.nginx.process.pid, *proxied.nginx.workers]
        sampler = _Sampler(names, proxied.backend_ports)
        try:
            figures = classroom(proxied.port, tabs, seconds)
            end = time.monotonic()
        finally:
            sampler.stop()
        cores, held = sampler.between(end - figures["seconds"], end - 0.5)  # not the tabs closing
    reached = figures.pop("reached_iteration")
    return {"backends": backends, **figures,
            "reached_iteration_min": min((v for v in reached if v is not None), default=None),
            "per_backend": [{"port": port, "tabs": held[port], "cpu_cores": cores[f"backend {port}"],
                             "waited_cores": cores[f"backend {port} waited"]} for port in proxied.backend_ports],
            "nginx_cpu_cores": cores["nginx"], "clients_cpu_cores": cores["clients"]}
