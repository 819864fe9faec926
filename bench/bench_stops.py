"""Stops of a driver under load, as the tests stop it: exit codes, time until it serves no more, ghosts.

Run from the repository root (about 6 s a stop)::

    .venv/bin/python bench/bench_stops.py [--stops 40] [--hog 2] [--perturb] [--json out/stops.json]

Each round starts a driver of the linear test bed (CAN twin) as the test harness does, with a fresh
probe, activates it, commands 1 N·m from the probe for 2 s while the probe records ``joint_states``
(the driver tests' fixture), e-stops and deactivates it, and stops it, with SIGINT and SIGTERM
alternately. Per stop: the exit code, the seconds until the probe counts no server of the driver's
``change_state`` (the harness's criterion), and whether the driver's name is still in the probe's
graph 8 s after the stop (a ghost, docs/safety.md, "Stopping"). ``--perturb`` runs the driver with
``MALLOC_PERTURB_``, so that a use after free crashes. A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import platform
import signal
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path[:0] = [str(Path(__file__).resolve().parents[1] / p) for p in ("test", "test/nodes", "bench")]
from bench_suite import start_hog  # noqa: E402
from ros_support import DomainLease, wait_for  # noqa: E402
from sea_node_harness import LINEAR, Commander, Probe, Suite  # noqa: E402

import sea_msgs_py as contract  # noqa: E402

GHOST_WAIT_S = 8.0  # the lease (3 s) + 5 s, as the harness waits: a name still listed then stays


def one_stop(lease: DomainLease, index: int, env: dict[str, str]) -> dict[str, Any]:
    """Start, exercise and stop one driver; what the stop ended in."""
    sig = signal.SIGINT if index % 2 == 0 else signal.SIGTERM
    probe = Probe(lease.domain_id)
    try:
        try:
            suite = Suite(
                probe,
                env,
                LINEAR,
                roles=("driver",),
                overrides={
                    "driver": {
                        "watchdog_timeout": 0.5,
                        "load.type": "fixed",
                        "command_source": "sea_test_probe",
                    }
                },
            )
        except AssertionError as err:
            return {"stop": index, "start_failed": str(err)[-2000:]}
        try:
            states = probe.record(contract.JOINT_STATES)
            commander = Commander(probe.node, states)
            commander.tau = 1.0
            time.sleep(2.0)
            commander.close()
            states.close()
            probe.trigger(contract.ESTOP_SERVICE)
            probe.lifecycle("deactivate")
        except BaseException:
            suite.stop()
            raise
        proc = suite.processes.pop("driver")
        stopped = time.monotonic()
        code = proc.stop(sig, 10.0)
        try:
            wait_for(lambda: not suite.serving("driver"), GHOST_WAIT_S, "no server", period=0.02)
            unserved_s: float | None = time.monotonic() - stopped
        except AssertionError:
            unserved_s = None
        time.sleep(max(0.0, stopped + GHOST_WAIT_S - time.monotonic()))
        result = {
            "stop": index,
            "signal": signal.Signals(sig).name,
            "exit_code": code,
            "unserved_s": unserved_s,
            "ghost": suite.in_graph("driver"),
        }
        if code != 0:
            result["output_tail"] = proc.output()[-2000:]
        return result
    finally:
        probe.close()


def summary(results: list[dict[str, Any]]) -> dict[str, Any]:
    stops = [r for r in results if "exit_code" in r]
    codes: dict[str, int] = {}
    for r in stops:
        codes[str(r["exit_code"])] = codes.get(str(r["exit_code"]), 0) + 1
    unserved = sorted(r["unserved_s"] for r in stops if r["unserved_s"] is not None)
    return {
        "stops": len(stops),
        "start_failures": len(results) - len(stops),
        "exit_codes": codes,
        "still_serving_after_8_s": sum(1 for r in stops if r["unserved_s"] is None),
        "unserved_s_p50": statistics.median(unserved) if unserved else None,
        "unserved_s_max": unserved[-1] if unserved else None,
        "ghosts": sum(1 for r in stops if r["ghost"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stops", type=int, default=40)
    parser.add_argument("--hog", type=int, default=0, help="load N CPUs at normal priority throughout")
    parser.add_argument("--perturb", action="store_true", help="run the driver with MALLOC_PERTURB_=165")
    parser.add_argument("--json", type=Path, help="where to write every stop and the summary")
    opts = parser.parse_args()
    lease = DomainLease()
    env = dict(lease.env)
    if opts.perturb:
        env["MALLOC_PERTURB_"] = "165"
    hog_tool, hogs = start_hog(opts.hog, 3600) if opts.hog else ("none", [])
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    results = []
    try:
        for i in range(opts.stops):
            results.append(one_stop(lease, i, env))
            print(json.dumps({k: v for k, v in results[-1].items() if k != "output_tail"}), flush=True)
    finally:
        for h in hogs:
            h.terminate()
            h.wait()
        lease.release()
    out = {
        "host": platform.node(),
        "started": started,
        "hog": hog_tool,
        "perturb": opts.perturb,
        "summary": summary(results),
        "results": results,
    }
    print(json.dumps({k: v for k, v in out.items() if k != "results"}, indent=1))
    if opts.json:
        opts.json.parent.mkdir(parents=True, exist_ok=True)
        opts.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
