"""``vsdemo serve --print-nginx-config``: nginx in front of several ``vsdemo serve`` processes, for a large class.

One Python process draws on about one core (the GIL), so a class that one
process cannot carry is served by one ``vsdemo serve --port P`` per core and
nginx in front of them, on the port the students open. nginx needs no
stickiness here, and the printed configuration has none (what a tab does, as
read in viser 1.1.1's server and client):

- over plain HTTP, a tab asks for the page only: ``GET /``, viser's client
  build (one ``index.html`` with its scripts, styles and worker inlined),
  the same bytes on every process (``viser/infra/_infra.py``,
  ``viser_http_server``);
- everything else goes over the tab's one websocket, opened at the page's
  address (``client/src/App.tsx``): the lesson, every button and slider, the
  frames, the images, and the "Keep and share" files (``share.py``: viser's
  ``send_file_download`` sends them as ``FileTransferStartDownload`` /
  ``FileTransferPart`` messages, which the browser turns into a file itself).

A tab's session is its websocket: it lives in the process the socket reached
and ends with it, so each new socket may go anywhere, and ``least_conn`` sends
it to the process holding the fewest. A socket that drops (a laptop asleep)
reconnects as a new tab, on one process or several alike.

``nginx_config`` makes the text; ``config_from_options`` reads the command's
options and refuses a bad one with ``NginxOptionError``, one line naming the
option, the value and what is allowed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

#: the default --listen: the port the students open
LISTEN_PORT = 8080
#: an IPv4 address or a host name (nothing that could end an nginx directive), or an IPv6 address in brackets
_HOST = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*|\[[0-9A-Fa-f:.]+\]")
#: a bound-to-everything host of `vsdemo serve --host`, and the address nginx reaches it at
_WILDCARDS = {"0.0.0.0": "127.0.0.1", "::": "[::1]", "[::]": "[::1]"}


class NginxOptionError(ValueError):
    """An option of ``vsdemo serve --print-nginx-config`` that cannot be used: ``str(error)`` is the message."""


@dataclass(frozen=True)
class Address:
    """A backend's or nginx's address; ``host`` None: every interface (nginx's ``listen PORT``)."""

    host: str | None
    port: int

    def __str__(self) -> str:
        return str(self.port) if self.host is None else f"{self.host}:{self.port}"


def _shown(value: str) -> str:
    return value if value and not re.search(r"\s", value) else repr(value)


def _port(text: str, option: str, value: str) -> int:
    if not re.fullmatch(r"[0-9]{1,6}", text):
        raise NginxOptionError(f"{option} {_shown(value)}: {text!r} is not a port: give a number from 1 to 65535"
                               + (", or HOST:PORT, separated by commas" if option == "--backends" else
                                  ", or HOST:PORT"))
    port = int(text)
    if not 1 <= port <= 65535:
        raise NginxOptionError(f"{option} {_shown(value)}: port {port} is out of range: ports are from 1 to 65535")
    return port


def _host(text: str, option: str, value: str) -> str:
    """An nginx-ready host: IPv6 in brackets, a wildcard bind as the loopback address that reaches it."""
    if ":" in text and not text.startswith("["):
        text = f"[{text}]"
    if not _HOST.fullmatch(text):
        raise NginxOptionError(f"{option} {_shown(value)}: {text!r} is not a host: give an IPv4 address, a name, "
                               "or an IPv6 address in brackets ([::1]:8081)")
    return _WILDCARDS.get(text, text) if option != "--listen" else text


def _address(text: str, option: str, value: str, host: str | None) -> Address:
    """PORT, HOST:PORT or [IPv6]:PORT; a bare PORT takes ``host``."""
    head, colon, tail = text.rpartition(":")
    if not colon or (text.startswith("[") and not head.endswith("]")):  # a port, or an IPv6 address without one
        return Address(host, _port(text, option, value))
    return Address(_host(head, option, value), _port(tail, option, value))


def parse_backends(value: str, host: str = "127.0.0.1") -> list[Address]:
    """The addresses of ``--backends PORT[,PORT...]`` (or ``HOST:PORT``): ports on ``host`` unless they say.

    >>> [str(a) for a in parse_backends("8081, 8082,10.0.0.2:8081")]
    ['127.0.0.1:8081', '127.0.0.1:8082', '10.0.0.2:8081']
    >>> parse_backends("8081,x")
    Traceback (most recent call last):
    ...
    vsdemo.app.nginx.NginxOptionError: --backends 8081,x: 'x' is not a port: give a number from 1 to 65535, \
or HOST:PORT, separated by commas
    """
    option = "--backends"
    if not value.strip():
        raise NginxOptionError(f"{option} {_shown(value)}: no backend: give the ports of the vsdemo serve "
                               "processes, separated by commas (--backends 8081,8082)")
    default = _host(host, "--host", host)
    backends: list[Address] = []
    for item in value.split(","):
        item = item.strip()
        if not item:
            raise NginxOptionError(f"{option} {_shown(value)}: an empty item: give ports separated by single "
                                   "commas (--backends 8081,8082)")
        backend = _address(item, option, value, default)
        if backend in backends:
            raise NginxOptionError(f"{option} {_shown(value)}: {backend} is given twice: each backend is one "
                                   "vsdemo serve process on a port of its own")
        backends.append(backend)
    return backends


def parse_listen(value: str) -> Address:
    """The address of ``--listen PORT`` (every interface) or ``--listen HOST:PORT``."""
    return _address(value.strip(), "--listen", value, None)


_LOOPBACK = re.compile(r"127\.[0-9.]+|localhost|\[::1\]")


def _same_socket(listen: Address, backend: Address) -> bool:
    """Would nginx listen where the backend does: the same port on the same host, or on two names of this
    machine (every interface, or loopback, against a loopback backend)?"""
    if listen.port != backend.port:
        return False
    if listen.host == backend.host:
        return True
    here = listen.host is None or listen.host in ("0.0.0.0", "[::]") or _LOOPBACK.fullmatch(listen.host)
    return bool(here and _LOOPBACK.fullmatch(backend.host or ""))


def config_from_options(backends: str | None, listen: str | None, host: str = "127.0.0.1",
                        lesson: str | None = None, printing: bool = True) -> str:
    """The configuration that ``vsdemo serve --print-nginx-config --backends B [--listen L] [--host H]`` prints
    (``printing`` False: ``--backends`` or ``--listen`` without ``--print-nginx-config``, refused).

    >>> config_from_options("8081,8082", "8081")
    Traceback (most recent call last):
    ...
    vsdemo.app.nginx.NginxOptionError: --listen 8081: 127.0.0.1:8081 is a backend too (--backends 8081,8082): \
nginx listens on a port of its own
    """
    if not printing:
        given = f"--backends {_shown(backends)}" if backends is not None else f"--listen {_shown(listen or '')}"
        raise NginxOptionError(f"{given}: only with --print-nginx-config, which prints nginx's configuration for "
                               "the vsdemo serve processes (each started with --port P)")
    if lesson is not None:
        raise NginxOptionError(f"--print-nginx-config: takes no lesson ({lesson}): give it to each backend, "
                               "vsdemo serve LESSON --port P")
    if backends is None:
        raise NginxOptionError("--print-nginx-config: needs --backends PORT,PORT,... (the ports of the vsdemo "
                               "serve processes, one a core)")
    addresses = parse_backends(backends, host)
    where = parse_listen(listen) if listen is not None else Address(None, LISTEN_PORT)
    for backend in addresses:
        if _same_socket(where, backend):
            raise NginxOptionError(f"--listen {_shown(listen or str(LISTEN_PORT))}: {backend} is a backend too "
                                   f"(--backends {_shown(backends)}): nginx listens on a port of its own")
    return nginx_config(addresses, where)


def nginx_config(backends: Sequence[int | str | Address], listen: int | str | Address = LISTEN_PORT,
                 host: str = "127.0.0.1") -> str:
    """A complete nginx.conf (events and http blocks) for the ``vsdemo serve`` processes at ``backends``.

    ``backends``: ports on ``host`` (or ``"HOST:PORT"`` strings, or Addresses); ``listen``: nginx's port (every
    interface) or ``"HOST:PORT"``. It writes nothing outside nginx's prefix (``-p PREFIX``) and logs errors to
    stderr, so that it runs as root or as any user (the comments at its top say how).

    >>> text = nginx_config([8081, 8082], 8080)
    >>> [line.strip() for line in text.splitlines() if line.strip().startswith(("server 1", "least_conn", "listen"))]
    ['least_conn;', 'server 127.0.0.1:8081;', 'server 127.0.0.1:8082;', 'listen 8080;']
    >>> text.count("proxy_set_header Upgrade $http_upgrade;"), text.count("map $http_upgrade $connection_upgrade")
    (1, 1)
    """
    option = "nginx_config"
    peers = [b if isinstance(b, Address) else _address(str(b), option, str(b), _host(host, option, host))
             for b in backends]
    if not peers:
        raise ValueError("nginx_config: no backend")
    where = listen if isinstance(listen, Address) else _address(str(listen), "--listen", str(listen), None)
    servers = "\n".join(f"        server {peer};" for peer in peers)
    shown = ",".join(str(p.port) if p.host == "127.0.0.1" else str(p) for p in peers)
    starts = "\n".join(f"#   vsdemo serve{'' if p.host == '127.0.0.1' else ' --host ' + str(p.host).strip('[]')} "
                       f"--port {p.port} &" for p in peers)
    if where.host is None:
        url = (f"http://THIS-MACHINE:{where.port} (`listen PORT` is every interface; --listen "
               f"127.0.0.1:{where.port} keeps\n# nginx to this machine)")
    else:
        url = f"http://{where}"
    return TEMPLATE.format(command=f"vsdemo serve --print-nginx-config --backends {shown} --listen {where}",
                           starts=starts, servers=servers, listen=where, count=len(peers), url=url)


TEMPLATE = """\
# nginx in front of {count} vsdemo serve processes, printed by
#   {command}
#
# Start the backends, one a core (a Python process draws on about one core: the GIL), each with the lesson
# to open, then nginx on this file (FILE, an absolute path) with a directory of yours for its temporary
# files (PREFIX: the relative paths below are under it):
{starts}
#   mkdir -p PREFIX && nginx -p PREFIX -c FILE -g 'daemon off; pid PREFIX/nginx.pid;'
# The class opens {url}. The same command runs as root (nginx's workers then run as its
# default user) and as any user; `nginx -c FILE` alone uses the system's prefix and pid file. Without
# 'daemon off;' nginx goes to the background: stop it with the same options and `-s quit` (in the
# foreground, Ctrl-C). An nginx built with a file as its error log says, run by a user, that it cannot open
# that file before it reads this one: harmless (`-e stderr`, nginx 1.19.5 and later, avoids it).
#
# No stickiness is needed: over plain HTTP a tab only loads the page (GET /: viser's client, one
# index.html, the same on every process); everything else (the lesson, the buttons, the frames and images,
# the "Keep and share" downloads, which viser sends as file-transfer messages) goes over the tab's one
# websocket, which stays on the process it reached, and a tab's session lives and ends with that socket.
# A socket that drops reconnects as a new tab, wherever least_conn sends it.

worker_processes 1;  # one worker relays thousands of sockets; the cores are for the backends

events {{
    worker_connections 4096;  # two a tab (the browser's and the backend's)
}}

http {{
    # nothing written outside PREFIX: temporary files under it, errors on stderr, no access log
    client_body_temp_path client_body_temp;
    proxy_temp_path proxy_temp;
    fastcgi_temp_path fastcgi_temp;
    uwsgi_temp_path uwsgi_temp;
    scgi_temp_path scgi_temp;
    error_log stderr;
    access_log off;

    # a websocket's request is passed on as an upgrade; the page's, as a plain request
    map $http_upgrade $connection_upgrade {{
        default upgrade;
        ''      close;
    }}

    upstream vsdemo {{
        # each new socket (a tab) to the process with the fewest open ones: a tab's session is its websocket,
        # held by the process it reached until the tab closes
        least_conn;
        zone vsdemo 64k;  # the counts shared by nginx's workers, should there be more than one
{servers}
    }}

    server {{
        listen {listen};

        location / {{
            proxy_pass http://vsdemo;
            proxy_http_version 1.1;
            proxy_set_header Upgrade $http_upgrade;
            proxy_set_header Connection $connection_upgrade;
            proxy_set_header Host $host;
            proxy_set_header X-Forwarded-For $proxy_add_x_forwarded_for;
            # a socket lasts as long as its tab: a lesson, a day of classes (nginx's default is 60 s)
            proxy_read_timeout 12h;
            proxy_send_timeout 12h;
            proxy_connect_timeout 5s;  # a backend that is down: the next one, at once
            proxy_buffering off;  # each frame to the tab as it comes
        }}
    }}
}}
"""
