#!/usr/bin/env bash
# The main job (`make demo`): run the live node suite on the simulated twin for a few
# seconds with MRAC + iPC, recording everything to MCAP, then summarise the run from
# the recording (loop rate, latency, tracking error, E_P, events), and reproduce the
# paper's experiments offline.
#
#   SEA_DEMO_SECONDS   how long the live suite runs (default 8)
#   SEA_DEMO_OFFLINE   0 skips the offline reproduction (default 1)
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( $$ % 90 + 5 ))}"
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$PWD/config/fastdds_localhost.xml}"

mkdir -p out
recording="out/demo_$(date +%Y%m%d_%H%M%S).mcap"
echo "== live suite on the simulated twin: MRAC + iPC, ${SEA_DEMO_SECONDS:-8} s =="
SEA_AUTOSTART=1 SEA_RUN_SECONDS="${SEA_DEMO_SECONDS:-8}" SEA_RECORD_PATH="$recording" \
    bash scripts/run_suite.sh config/sea_linear_mrac_ipc.yaml || true
echo
echo "== summary of $recording =="
sea analyze "$recording" --plots out/demo_plots --desired-stiffness 2150  # Z_d s = 2K of the demo config
if [[ "${SEA_DEMO_OFFLINE:-1}" != 0 ]]; then
    echo
    echo "== the paper's experiments, offline =="
    sea reproduce --out out/reproduce
fi
