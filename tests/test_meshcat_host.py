"""The replay's Meshcat listens on loopback only unless asked, and is gone once the replay is written.

Sockets are read from /proc/net/tcp{,6} (what ``ss -ltn`` shows): no traffic is sent anywhere.
"""

import ipaddress
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pbd_drake import replay as replay_module
from pbd_drake.replay import Replay


def _address(hex_addr: str):
    raw = bytes.fromhex(hex_addr)
    # /proc/net/tcp* prints each 32-bit word of the address in host (little-endian) order
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    addr = ipaddress.ip_address(words)
    return addr.ipv4_mapped or addr if addr.version == 6 else addr


def _own_sockets() -> set[str]:
    """The inodes of this process's sockets (another test worker's Meshcat can listen on the
    same port number on another loopback address, or take it up once ours has closed)."""
    out = set()
    for fd in Path("/proc/self/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            out.add(target[len("socket:["):-1])
    return out


def listening(port: int) -> list:
    """The local addresses of every TCP socket of this process listening on ``port``."""
    out = []
    own = _own_sockets()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            hex_addr, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port and inode in own:  # 0A: LISTEN
                out.append(_address(hex_addr))
    return out


def test_address_parsing_matches_a_known_socket():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        assert listening(s.getsockname()[1]) == [ipaddress.ip_address("127.0.0.1")]


def test_replay_listens_on_loopback_and_stops_when_written(tmp_path):
    replay = Replay()
    port = replay.port
    addresses = listening(port)
    assert addresses and all(a.is_loopback for a in addresses), addresses
    out = replay.write(tmp_path / "r.html")
    assert replay.meshcat is None and replay.port is None
    assert listening(port) == []
    assert "meshcat" in out.read_text().lower()


def test_host_option_is_honoured_and_closed_on_error():
    # another loopback address, so that the test opens nothing to the network
    with pytest.raises(ZeroDivisionError), Replay("127.0.0.2") as replay:
        port = replay.port
        assert listening(port) == [ipaddress.ip_address("127.0.0.2")]
        raise ZeroDivisionError("an error inside the block")
    assert listening(port) == []


def test_bad_hosts_are_input_errors():
    from pbd_drake.errors import InputError

    with pytest.raises(InputError, match="--meshcat-host"):
        replay_module.check_host("")
    with pytest.raises(InputError, match="--meshcat-host"):
        replay_module.check_host("no such host.invalid")


def _cli(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "pbd_drake.cli", *argv], capture_output=True, text=True, cwd=cwd)


def test_execute_refuses_bad_destination_and_host_before_any_work(tmp_path):
    skill = tmp_path / "no-skill.json"  # never read: the options are refused first
    folder = tmp_path / "a-folder"
    folder.mkdir()
    for argv, what in ((["--html", str(folder)], "--html"),
                       (["--html", str(tmp_path / "r.html"), "--meshcat-host", ""], "--meshcat-host")):
        out = _cli("execute", "--skill", str(skill), "--max-duration", "0.2", *argv)
        assert out.returncode == 2 and what in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_demonstrate_refuses_a_bad_html_destination_before_any_work(tmp_path):
    folder = tmp_path / "a-folder"
    folder.mkdir()
    out = _cli("demonstrate", "--strategy", "D1", "--out", str(tmp_path / "d"), "--html", str(folder))
    assert out.returncode == 2 and "--html" in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_execute_html_binds_loopback_while_the_replay_is_recorded(learned, tmp_path, monkeypatch, capsys):
    """In-process ``pbd-drake execute --html``: the server listens on loopback only, up to the replay."""
    from pbd_drake.cli import main

    seen = {}
    write = Replay.write

    def spy(self, path):
        seen["listening"] = listening(self.port)
        return write(self, path)

    monkeypatch.setattr(Replay, "write", spy)
    html = tmp_path / "run.html"
    assert main(["execute", "--skill", str(learned[0]), "--max-duration", "0.5", "--html", str(html), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["html"] == str(html) and "meshcat" in html.read_text().lower()
    assert seen["listening"] and all(a.is_loopback for a in seen["listening"]), seen


def own_listeners() -> set:
    """The inodes of the TCP sockets this process listens on."""
    ours = _own_sockets()
    inodes = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if Path(table).exists():
            for line in Path(table).read_text().splitlines()[1:]:
                fields = line.split()
                if fields[3] == "0A" and fields[9] in ours:
                    inodes.add(fields[9])
    return inodes


def test_own_listeners_sees_a_replay_of_this_process():
    before = own_listeners()
    with Replay():
        assert own_listeners() - before
    assert own_listeners() <= before


def test_run_records_its_replay_in_a_child_and_keeps_no_server(learned, task, tmp_path):
    """``pbd-drake run``'s way: ``execute_once`` with a replay, isolated; no Meshcat is left in this process.

    (In-process, pydrake would keep the execution diagram, and with it the server, to the end.)"""
    from pbd_drake.commands.execute import execute_once
    from pbd_drake.execution.config import ExecutionConfig
    from pbd_drake.learning.skill import Skill
    from pbd_drake.replay import isolated

    before = own_listeners()
    doc, result = isolated(execute_once, Skill.load(learned[0]), task, ExecutionConfig(max_duration_s=0.5),
                           html=tmp_path / "execution.html")
    assert doc["html"] == str(tmp_path / "execution.html") and result.task_time_s == pytest.approx(0.5)
    assert "meshcat" in (tmp_path / "execution.html").read_text().lower()
    assert own_listeners() <= before
