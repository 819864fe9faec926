"""The shipped localhost setup keeps every packet of the suite on loopback, and its listeners too.

``run_suite.sh``'s default (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and
``config/fastdds_localhost.xml``) promises traffic that never leaves the machine. The suite runs
here in a network namespace with a second interface (:mod:`netns_hosts`), and iptables counts every
IPv4 packet it sends by destination: one to the namespace's own address on that interface counts as
well, since the OUTPUT chain sees it before routing. A participant that discovers the subnet is the
control: the same counters see its announcements. The participants' well-known ports (RTPS
port mapping) must be bound on 127.0.0.1 only, which is the profile's ``interfaceWhiteList``: without
it they bind 0.0.0.0, and anything that reaches the machine reaches DDS.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

from netns_hosts import Host, Network, iptables_unavailable, unavailable
from ros_support import Proc, domain_ports
from sea_node_harness import REPO, wait_for

_WHY = unavailable() or iptables_unavailable("counting packets")
pytestmark = pytest.mark.skipif(_WHY is not None, reason=_WHY or "")

SCRIPT = REPO / "scripts" / "run_suite.sh"
ANNOUNCEMENTS_S = 3.5  # each participant announces itself once a second (the profile's leaseAnnouncement)
PARTICIPANTS = 32  # participant ids whose ports are checked (rmw_fastrtps's maxInitialPeersRange)


def _unicast_ports(domain: int) -> range:
    """The metatraffic and user unicast ports of participants 0..PARTICIPANTS-1 (RTPS 2.x 9.6.1.1:
    PG 2, d1 10, d3 11 above the domain's base port)."""
    return domain_ports(domain)[10 : 12 + 2 * PARTICIPANTS]


@pytest.fixture
def box() -> Iterator[Host]:
    with Network("box") as net:
        yield net["box"]


def test_the_suite_on_the_localhost_profile_sends_nothing_off_loopback(
    box: Host, tmp_path: Path, ros_env: dict[str, str]
) -> None:
    box.count_sent()
    env = {**ros_env, "SEA_AUTOSTART": "1", "SEA_RECORD": "1", "SEA_RECORD_PATH": str(tmp_path / "run.mcap")}
    proc = Proc(box.command(["bash", str(SCRIPT), "sea_linear_mrac_ipc.yaml"]), tmp_path / "suite.log", env)
    try:
        for line in ("activate ok", "publishing motor_command", "publishing torque_setpoint"):
            wait_for(lambda: line in proc.output(), 60.0, f"'{line}' in the suite's log", period=0.2)
        time.sleep(ANNOUNCEMENTS_S)
        ports = _unicast_ports(int(ros_env["ROS_DOMAIN_ID"]))
        listening = [(a, port) for a, port in box.udp_bound() if port in ports]
    finally:
        # SIGTERM: a shell that starts with SIGINT ignored cannot trap it (run_suite.sh's header), and
        # pytest hands its own SIG_IGN on when a non-interactive shell started it with `&`.
        code = proc.stop(signal.SIGTERM, timeout=30.0)
    loopback, elsewhere = box.sent()
    assert code == 143, proc.output()  # run_suite.sh's code for a stop by SIGTERM
    assert loopback > 0, "the counters saw none of the suite's loopback traffic"
    assert elsewhere == 0, f"{elsewhere} packets to a non-loopback address (of {loopback + elsewhere})"
    assert len(listening) >= 8, listening  # driver, controller, impedance, recorder: 2 ports each
    assert {a for a, _ in listening} == {"127.0.0.1"}, listening


def test_the_counters_see_a_participant_that_discovers_the_subnet(
    box: Host, tmp_path: Path, ros_env: dict[str, str]
) -> None:
    box.count_sent()
    env = {**ros_env, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    node = "import rclpy, time; rclpy.init(); n = rclpy.create_node('subnet_probe'); time.sleep(60)"
    argv = ["env", "-u", "FASTRTPS_DEFAULT_PROFILES_FILE", sys.executable, "-c", node]
    proc = Proc(box.command(argv), tmp_path / "probe.log", env)
    try:
        wait_for(lambda: box.sent()[1] > 0, 20.0, "a packet to a non-loopback address", period=0.2)
    finally:
        proc.stop(timeout=10.0)
