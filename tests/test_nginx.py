"""A class through nginx: ``vsdemo serve --print-nginx-config``, its refusals, and two servers behind a real nginx.

The configuration is read as nginx reads it (blocks and directives, comments
left out) and, where nginx is installed, checked by ``nginx -t``. Then two
``vsdemo serve --port P`` processes and nginx on the printed text
(``vsdemo.app.proxy.behind_nginx``, unprivileged or not, in a prefix of its
own): the page comes through nginx, the tabs opened on nginx's port are held
by both processes (their established connections, read in /proc/net/tcp) and
each tab plays. Without nginx the tests that need it skip, and fail under CI
(``.ci/run`` installs it).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import urllib.request
from pathlib import Path

import pytest

from vsdemo import cli
from vsdemo.app.load import LoadTab, wait_until
from vsdemo.app.nginx import nginx_config
from vsdemo.app.proxy import behind_nginx, established, nginx_binary

ROOT = Path(__file__).resolve().parent.parent
# a tab that closes while a frame is on its way: viser warns, and nothing is wrong
pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
TABS = 6


def _require_nginx() -> str:
    binary = nginx_binary()
    if binary is not None:
        return binary
    message = "nginx is not installed (apt-get install -y nginx)"
    if os.environ.get("CI"):
        pytest.fail(message + ": .ci/run installs it, and the proxy test must run in CI")
    pytest.skip(message)


def parse(text: str) -> list[tuple[list[str], list | None]]:
    """nginx's syntax as a tree: each directive's words and its block (None for a simple directive)."""
    tokens = re.findall(r"'[^']*'|\"[^\"]*\"|[{};]|[^\s{};]+", re.sub(r"#[^\n]*", "", text))
    stack: list[list] = [[]]
    words: list[str] = []
    for token in tokens:
        if token == ";":
            stack[-1].append((words, None))
            words = []
        elif token == "{":
            block: list = []
            stack[-1].append((words, block))
            stack.append(block)
            words = []
        elif token == "}":
            assert not words, f"a directive without its ';' before '}}': {words}"
            stack.pop()
        else:
            words.append(token)
    assert len(stack) == 1 and not words, "unbalanced braces or a missing ';'"
    return stack[0]


def block(tree: list, *names: str) -> list:
    """The block reached by the directives named ``names`` (each one's words, as a prefix), one level a name."""
    for name in names:
        matches = [b for words, b in tree if b is not None and " ".join(words).startswith(name)]
        assert len(matches) == 1, f"{len(matches)} blocks {name!r}"
        tree = matches[0]
    return tree


def directives(tree: list) -> list[str]:
    return [" ".join(words) for words, b in tree if b is None]


def test_the_printed_config_is_a_whole_nginx_conf_with_the_upstream_and_the_upgrade():
    tree = parse(nginx_config([8081, 8082], 8080))
    assert sorted(" ".join(words) for words, b in tree if b is not None) == ["events", "http"]
    assert not any(d.split()[0] in ("pid", "daemon", "user") for d in directives(tree))  # given by -g, or none
    http = block(tree, "http")
    upstream = block(http, "upstream vsdemo")
    assert "least_conn" in directives(upstream)
    assert [d for d in directives(upstream) if d.startswith("server ")] == ["server 127.0.0.1:8081",
                                                                           "server 127.0.0.1:8082"]
    assert set(directives(block(http, "map $http_upgrade $connection_upgrade"))) == {"default upgrade", "'' close"}
    assert all(directives(http).count(f"{kind}_temp_path {kind}_temp") == 1
               for kind in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"))  # under the prefix
    assert "error_log stderr" in directives(http)
    server = block(http, "server")
    assert directives(server) == ["listen 8080"]
    location = set(directives(block(server, "location /")))
    assert {"proxy_pass http://vsdemo", "proxy_http_version 1.1", "proxy_set_header Upgrade $http_upgrade",
            "proxy_set_header Connection $connection_upgrade", "proxy_buffering off"} <= location
    hours = {d.split()[0]: d.split()[1] for d in location if d.split()[0] in ("proxy_read_timeout",
                                                                              "proxy_send_timeout")}
    assert set(hours) == {"proxy_read_timeout", "proxy_send_timeout"}
    assert all(value.endswith("h") and int(value[:-1]) >= 1 for value in hours.values()), hours


def test_the_config_says_why_no_stickiness_is_needed_and_how_to_run_it():
    text = nginx_config([8081, 8082], 8080)
    comments = " ".join(line.lstrip("# ") for line in text.splitlines() if line.startswith("#"))
    assert "No stickiness is needed" in comments and "websocket" in comments and "GET /" in comments
    assert "nginx -p PREFIX -c FILE -g 'daemon off; pid PREFIX/nginx.pid;'" in comments
    assert "vsdemo serve --port 8081 &" in comments and "vsdemo serve --port 8082 &" in comments


def test_backends_on_other_hosts_and_an_address_to_listen_on():
    text = nginx_config(["10.0.0.2:8081", 8082, "[::1]:8083"], "127.0.0.1:9000", host="localhost")
    http = block(parse(text), "http")
    assert [d for d in directives(block(http, "upstream vsdemo")) if d.startswith("server ")] == [
        "server 10.0.0.2:8081", "server localhost:8082", "server [::1]:8083"]
    assert directives(block(http, "server")) == ["listen 127.0.0.1:9000"]


def test_serve_prints_the_config_and_starts_no_server(capsys):
    assert cli.main(["serve", "--print-nginx-config", "--backends", "8081,8082", "--listen", "8080"]) == 0
    out, err = capsys.readouterr()
    assert out == nginx_config([8081, 8082], 8080) and err == ""
    assert cli.main(["serve", "--print-nginx-config", "--backends", "8081,10.0.0.2:8082", "--host", "0.0.0.0"]) == 0
    upstream = block(parse(capsys.readouterr().out), "http", "upstream vsdemo")
    # a backend bound to every interface is reached on the loopback; the listen port defaults to 8080
    assert [d for d in directives(upstream) if d.startswith("server ")] == ["server 127.0.0.1:8081",
                                                                           "server 10.0.0.2:8082"]


@pytest.mark.parametrize("args, words", [
    (["--backends", "8081,x"], "--backends 8081,x: 'x' is not a port: give a number from 1 to 65535"),
    (["--backends", "8081,70000"], "--backends 8081,70000: port 70000 is out of range: ports are from 1 to 65535"),
    (["--backends", "0"], "--backends 0: port 0 is out of range"),
    (["--backends", ""], "--backends '': no backend: give the ports of the vsdemo serve processes"),
    (["--backends", "8081,,8082"], "--backends 8081,,8082: an empty item"),
    (["--backends", "8081,8081"], "--backends 8081,8081: 127.0.0.1:8081 is given twice"),
    (["--backends", "8081,8082", "--listen", "8082"],
     "--listen 8082: 127.0.0.1:8082 is a backend too (--backends 8081,8082): nginx listens on a port of its own"),
    (["--backends", "8081", "--listen", "http"], "--listen http: 'http' is not a port"),
    (["--backends", "8081", "--listen", "99999"], "--listen 99999: port 99999 is out of range"),
    (["--backends", "bad;host:8081"], "--backends bad;host:8081: 'bad;host' is not a host"),
    ([], "--print-nginx-config: needs --backends PORT,PORT,..."),
    (["rotation-180", "--backends", "8081"], "--print-nginx-config: takes no lesson (rotation-180)"),
])
def test_print_nginx_config_refuses_a_bad_option_in_one_line_naming_it(capsys, args, words):
    code = cli.main(["serve", "--print-nginx-config", *args])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith(f"vsdemo serve: {words}"), err


@pytest.mark.parametrize("args, option", [(["--backends", "8081"], "--backends 8081"),
                                          (["--listen", "8080"], "--listen 8080")])
def test_the_nginx_options_need_print_nginx_config(capsys, args, option):
    assert cli.main(["serve", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vsdemo serve: {option}: only with --print-nginx-config") and err.count("\n") == 1


def test_ci_installs_nginx():
    """The tests below fail under CI without nginx: .ci/run installs it when it is missing."""
    run = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "command -v nginx" in run and "missing+=(nginx)" in run


def test_nginx_accepts_the_printed_config():
    binary = _require_nginx()
    with tempfile.TemporaryDirectory(prefix="vsdemo-nginx-t-") as prefix:
        conf = Path(prefix) / "nginx.conf"
        conf.write_text(nginx_config([8081, 8082], "127.0.0.1:8080"), encoding="utf-8")
        checked = subprocess.run([binary, "-t", "-p", f"{prefix}/", "-c", str(conf), "-g",
                                  f"pid {prefix}/nginx.pid;"], capture_output=True, text=True, timeout=30)
    assert checked.returncode == 0 and "syntax is ok" in checked.stderr, checked.stderr


def _printed(backend_ports: list[int], port: int) -> str:
    """The configuration as the command prints it."""
    printed = subprocess.run([sys.executable, "-m", "vsdemo", "serve", "--print-nginx-config", "--backends",
                              ",".join(map(str, backend_ports)), "--listen", f"127.0.0.1:{port}"],
                             capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert printed.returncode == 0, printed.stderr
    return printed.stdout


def _said(proxied) -> str:
    """The last lines of each process's output, for a failure's message."""
    lines = [f"{server.port}: {line}" for server in proxied.servers for line in server.lines[-5:]]
    return "\n".join(lines + [f"nginx: {line}" for line in proxied.nginx.lines[-5:]])


def test_a_class_through_nginx_is_served_by_both_processes_and_every_tab_plays():
    _require_nginx()
    with behind_nginx(2, config=_printed) as proxied:
        through = f"http://127.0.0.1:{proxied.port}/"
        with urllib.request.urlopen(through, timeout=30) as response:
            page = response.read()
        assert response.status == 200 and b"<html" in page.lower()
        with urllib.request.urlopen(f"http://127.0.0.1:{proxied.backend_ports[0]}/", timeout=30) as direct:
            assert page == direct.read()  # the same bytes: nothing of a tab's is in the page

        tabs = [LoadTab(proxied.port) for _ in range(TABS)]
        try:
            _class_plays(proxied, tabs)
        except TimeoutError as error:
            pytest.fail(f"{error}; the processes said:\n{_said(proxied)}")
        finally:
            for tab in tabs:
                tab.close()
        assert proxied.nginx.process.poll() is None, _said(proxied)


def _class_plays(proxied, tabs: list[LoadTab]) -> None:
    """Both processes hold some of the tabs, and each tab plays."""
    wait_until(lambda: all(t.uuid_of("Playback") and t.timeline_uuid for t in tabs), 60.0,
               f"{TABS} tabs to receive their page through nginx")
    # every tab's websocket is held by one of the two processes, and each process holds some
    wait_until(lambda: sum(established(proxied.backend_ports).values()) == TABS, 30.0,
               "the backends to hold the tabs' websockets, and nothing else")
    held = established(proxied.backend_ports)
    assert sum(held.values()) == TABS and min(held.values()) >= 1, held
    before = [t.last_value() for t in tabs]
    for tab in tabs:
        tab.press("Play")
    wait_until(lambda: all(t.last_value() is not None and t.last_value() > (b or 0.0)
                           for t, b in zip(tabs, before)), 60.0, "every tab's timeline to advance")
    assert not [e for t in tabs for e in t.errors]
