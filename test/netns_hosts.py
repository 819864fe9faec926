"""Hosts simulated with Linux network namespaces: the suite split over "machines" on one box.

:class:`Network` makes a switch namespace holding a bridge and, per host, a namespace
joined to it by a veth pair, with an address in a /24 that exists only inside these
namespaces (nothing routes to or from it, so DDS traffic cannot leave them). Each host
also gets a ``/dev/shm`` of its own (a bind mount in a private mount namespace per
process), as separate machines have, so Fast DDS's shared memory cannot carry data
between hosts. Faults: :meth:`Host.link` (partition), :meth:`Host.drop` (iptables
``statistic`` random loss to and from another host). Witness: :meth:`Host.sent` (iptables counters
of the packets a host sent to loopback and elsewhere). Everything is removed on
:meth:`Network.close`, and namespaces left by a killed run are removed by the next one.

Needs root and ``ip netns``; :func:`unavailable` says why not, for a skip.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["Host", "Network", "unavailable", "iptables_unavailable"]

_PREFIX = "seanet"


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


def _run(ns: str, *argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", "netns", "exec", ns, *argv], check=True, capture_output=True, text=True)


def unavailable() -> str | None:
    """Why network-namespace hosts cannot be made here (None if they can)."""
    if os.geteuid() != 0:
        return "network-namespace hosts need root (ip netns, veth)"
    if shutil.which("ip") is None or shutil.which("unshare") is None:
        return "network-namespace hosts need iproute2's ip and util-linux's unshare"
    probe = f"{_PREFIX}-probe-{os.getpid()}"
    try:
        _ip("netns", "add", probe)
    except subprocess.CalledProcessError as err:
        return f"ip netns add failed: {err.stderr.strip()}"
    _ip("netns", "del", probe)
    return None


def iptables_unavailable(what: str) -> str | None:
    """Why ``what`` (random packet loss, counting packets) cannot be done here: it needs iptables."""
    return None if shutil.which("iptables") else f"{what} needs iptables (Debian package iptables)"


def _stale(name: str) -> bool:
    """``name`` is ours (``seanet-<pid>-…``) and its process is gone (a killed pytest)."""
    parts = name.split("-")
    return (
        len(parts) >= 3
        and parts[0] == _PREFIX
        and parts[1].isdigit()
        and not Path(f"/proc/{parts[1]}").exists()
    )


def _remove_stale() -> None:
    """Delete the namespaces and shm directories of earlier runs whose process is gone."""
    listing = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    for line in listing.splitlines():
        if line.split() and _stale(line.split()[0]):
            _kill_namespace(line.split()[0])
    for directory in Path("/dev/shm").glob(f"{_PREFIX}-*"):
        if _stale(directory.name):
            shutil.rmtree(directory, ignore_errors=True)


def _kill_namespace(ns: str) -> None:
    pids = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True).stdout.split()
    for pid in pids:
        try:
            os.kill(int(pid), 9)
        except (ProcessLookupError, ValueError):
            pass
    subprocess.run(["ip", "netns", "del", ns], capture_output=True)


class Host:
    """One simulated machine: a namespace, an address, a /dev/shm of its own."""

    def __init__(self, network: "Network", index: int, name: str) -> None:
        self.name = name
        self.ns = f"{network.tag}-{name}"
        self.address = f"{network.subnet}.{index + 1}"
        self.shm = network.root / f"shm-{name}"
        self._veth = f"{network.short}h{index}"  # this host's end; the switch holds "<short>s<index>"
        self._switch_end = f"{network.short}s{index}"
        self._network = network

    def command(self, argv: list[str]) -> list[str]:
        """``argv`` run on this host: in its namespace, with its /dev/shm."""
        mount = 'mount --bind "$0" /dev/shm && exec "$@"'
        return [
            "ip",
            "netns",
            "exec",
            self.ns,
            "unshare",
            "--mount",
            "--propagation",
            "private",
            "sh",
            "-c",
            mount,
            str(self.shm),
            *argv,
        ]

    def link(self, up: bool) -> None:
        """Connect or disconnect this host (its port on the switch goes up or down)."""
        _run(self._network.switch, "ip", "link", "set", self._switch_end, "up" if up else "down")

    def drop(self, peer: "Host", probability: float) -> None:
        """Drop each packet between this host and ``peer`` (both ways) with ``probability``; 0 removes the
        rule."""
        _run(self.ns, "iptables", "-F")
        if probability > 0.0:
            for chain, flag in (("INPUT", "-s"), ("OUTPUT", "-d")):
                _run(
                    self.ns,
                    "iptables",
                    "-A",
                    chain,
                    flag,
                    peer.address,
                    "-m",
                    "statistic",
                    "--mode",
                    "random",
                    "--probability",
                    f"{probability:g}",
                    "-j",
                    "DROP",
                )

    def dropped(self) -> int:
        """Packets the loss rules dropped so far (both directions)."""
        out = _run(self.ns, "iptables", "-L", "-v", "-n", "-x").stdout
        return sum(
            int(line.split()[0]) for line in out.splitlines() if "DROP" in line and "statistic" in line
        )

    def count_sent(self) -> None:
        """Count the IPv4 packets sent from this host from now on: to loopback, and to any other address
        (two iptables rules without a target, in the OUTPUT chain, which every locally sent packet
        passes, whatever its interface: also one to the host's own address)."""
        _run(self.ns, "iptables", "-F", "OUTPUT")
        _run(self.ns, "iptables", "-A", "OUTPUT", "-d", "127.0.0.0/8")
        _run(self.ns, "iptables", "-A", "OUTPUT", "!", "-d", "127.0.0.0/8")

    def sent(self) -> tuple[int, int]:
        """Packets counted since :meth:`count_sent`: (to 127.0.0.0/8, to any other address)."""
        rules = _run(self.ns, "iptables", "-S", "OUTPUT", "-v").stdout.splitlines()
        counts = {}
        for rule in rules:
            words = rule.split()
            if words[:2] == ["-A", "OUTPUT"] and "-c" in words:
                counts[" ".join(words[2 : words.index("-c")])] = int(words[words.index("-c") + 1])
        return counts["-d 127.0.0.0/8"], counts["! -d 127.0.0.0/8"]

    def udp_bound(self) -> list[tuple[str, int]]:
        """(local address, port) of every UDP socket bound in this host's namespace now."""
        lines = _run(self.ns, "ss", "-u", "-a", "-n", "-H").stdout.splitlines()
        local = [line.split()[3] for line in lines if line.strip()]
        return [(a.rsplit(":", 1)[0], int(a.rsplit(":", 1)[1])) for a in local]

    def _create(self) -> None:
        _ip("netns", "add", self.ns)
        _ip("link", "add", self._veth, "type", "veth", "peer", "name", self._switch_end)
        _ip("link", "set", self._veth, "netns", self.ns)
        _ip("link", "set", self._switch_end, "netns", self._network.switch)
        _run(self._network.switch, "ip", "link", "set", self._switch_end, "master", "br0", "up")
        _run(self.ns, "ip", "addr", "add", f"{self.address}/24", "dev", self._veth)
        _run(self.ns, "ip", "link", "set", "lo", "up")
        _run(self.ns, "ip", "link", "set", self._veth, "up")
        # Multicast discovery goes out on the veth: the only interface besides lo, no default route.
        _run(self.ns, "ip", "route", "add", "224.0.0.0/4", "dev", self._veth)
        self.shm.mkdir()


class Network:
    """Hosts on one switch; use as a context manager (everything is removed on exit, also on failure)."""

    def __init__(self, *names: str) -> None:
        _remove_stale()
        pid = os.getpid()
        self.tag = f"{_PREFIX}-{pid}"
        self.short = f"sn{pid % 100000}"  # interface names: at most 15 characters
        self.subnet = f"10.213.{pid % 250}"
        self.switch = f"{self.tag}-switch"
        # On tmpfs, as a real /dev/shm: Fast DDS maps its segments from there, and on a disk file system
        # the writeback of those pages stalled the 1 kHz loop for tens of ms about once a second.
        self.root = Path(tempfile.mkdtemp(prefix=f"{self.tag}-", dir="/dev/shm"))
        self.hosts: dict[str, Host] = {}
        try:
            _ip("netns", "add", self.switch)
            _run(self.switch, "ip", "link", "add", "br0", "type", "bridge")
            _run(self.switch, "ip", "link", "set", "br0", "up")
            for index, name in enumerate(names):
                host = Host(self, index, name)
                self.hosts[name] = host
                host._create()
        except BaseException:
            self.close()
            raise

    def __getitem__(self, name: str) -> Host:
        return self.hosts[name]

    def __enter__(self) -> "Network":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Kill what still runs in the hosts, delete the namespaces (and with them the veths), remove the shm
        dirs."""
        for host in self.hosts.values():
            _kill_namespace(host.ns)
        _kill_namespace(self.switch)
        shutil.rmtree(self.root, ignore_errors=True)
