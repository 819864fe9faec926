#!/usr/bin/env bash
# Run the sea_control node suite on one SEA: driver, torque controller, impedance, recorder.
#
#   scripts/run_suite.sh [--roles ROLES] [--dds PROFILE] [CONFIG [OVERRIDE ...]]
#
#   CONFIG    a whole suite's params file: a path or a name in config/ (default
#             sea_linear_mrac_ipc.yaml, the linear test bed; sea_rotary_knee.yaml)
#   OVERRIDE  further params files (paths or names in config/, e.g. linear/pi.yaml or
#             drives/cia402_cst.yaml), applied after CONFIG in order: a later file overrides
#             (ROS 2's --params-file rule). An override given as CONFIG is refused.
#   --roles   the nodes to start on this host, comma-separated, of driver, controller,
#             impedance, recorder (default: all four; the recorder unless SEA_RECORD=0).
#             Split over two hosts (docs/deployment.md): on the real-time PC
#             `--roles driver,controller`, on the other `--roles impedance,recorder`.
#             The driver's lifecycle is driven from the host that runs the driver.
#   --dds     localhost: the shipped config/fastdds_localhost.xml (this host only);
#             multihost: the shipped config/fastdds_multihost.xml (UDP on the interface whose
#             address is in SEA_DDS_INTERFACE, shared memory within a host; sets
#             ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET); or a profile's path. Default: keep
#             FASTRTPS_DEFAULT_PROFILES_FILE if set, else localhost.
#
# Nodes start with `ros2 run sea_control ...` where the ros2 command knows the
# package, otherwise with the installed executables (sea_driver, ... on PATH,
# in <prefix>/lib/sea_control, or in the repository's .venv). The driver is then
# configured through its lifecycle services (sea_lifecycle): its loop runs and the
# motor gets zero torque. It is activated (torque on) only with SEA_AUTOSTART=1, as
# the launch file's autostart:=true; otherwise activate it deliberately with
# `sea_lifecycle --node /sea/sea_driver activate` (or `ros2 lifecycle set`).
#
# Ctrl-C or SIGTERM stops the suite: the driver first (it applies zero torque
# before it exits), then the other nodes, the recorder last, each waited for
# until all its processes are gone (also under `ros2 run`); anything still
# running after SEA_STOP_TIMEOUT seconds is killed, so no process is left
# behind. If the recorder fails (e.g. a full disk) control goes on unrecorded;
# if a control node exits, the suite stops. (Started with `&`
# from a non-interactive shell, bash ignores SIGINT by rule: stop it with SIGTERM then.)
#
# Environment: ROS_DOMAIN_ID (default: derived from this shell's pid),
# ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST), FASTRTPS_DEFAULT_PROFILES_FILE
# (default: the shipped config/fastdds_localhost.xml), SEA_NAMESPACE (default /sea),
# SEA_AUTOSTART (default 0; 1: activate the driver once configured),
# SEA_RUN_SECONDS (stop by itself after that many seconds; default: run until stopped),
# SEA_STOP_TIMEOUT (default 10), SEA_RECORD (default 1: record the namespace and
# /diagnostics with sea_recorder; 0: do not record), SEA_DDS_INTERFACE (with
# --dds multihost), SEA_RECORD_PATH (default
# out/sea_<date>_<time>.mcap). The recorder starts first and stops last, so the
# recording holds the whole run including the driver's final zero torque.
set -euo pipefail
set -m  # every node in its own process group: a terminal's Ctrl-C reaches only this script

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
config_dir=""
for candidate in "$here/../config" "$here/../../../share/sea_control/config"; do
    if [[ -f "$candidate/fastdds_localhost.xml" ]]; then config_dir="$(cd "$candidate" && pwd)"; break; fi
done

usage() { echo "usage: run_suite.sh [--roles driver,controller,impedance,recorder] [--dds localhost|multihost|PATH] [CONFIG [OVERRIDE ...]]" >&2; exit 2; }
roles_arg="" dds=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --roles) [[ $# -ge 2 ]] || usage; roles_arg="$2"; shift 2 ;;
        --roles=*) roles_arg="${1#--roles=}"; shift ;;
        --dds) [[ $# -ge 2 ]] || usage; dds="$2"; shift 2 ;;
        --dds=*) dds="${1#--dds=}"; shift ;;
        -h|--help) usage ;;
        -*) echo "run_suite: unknown option $1" >&2; usage ;;
        *) break ;;
    esac
done
[[ $# -ge 1 ]] || set -- sea_linear_mrac_ipc.yaml
params_files=()
for config in "$@"; do
    if [[ ! -f "$config" && -n "$config_dir" && -f "$config_dir/$config" ]]; then config="$config_dir/$config"; fi
    if [[ ! -f "$config" ]]; then echo "run_suite: no params file '$config' (looked in ${config_dir:-nowhere})" >&2; exit 2; fi
    params_files+=(--params-file "$config")
done
config="${params_files[1]}"

# Which nodes run here (the rules of sea_control.nodes.suite_files.roles).
declare -A local_role=()
if [[ -z "$roles_arg" ]]; then
    roles_arg="driver,controller,impedance"
    if [[ "${SEA_RECORD:-1}" == 1 ]]; then roles_arg+=",recorder"; fi
fi
IFS=, read -r -a role_list <<< "$roles_arg"
for role in "${role_list[@]}"; do
    role="${role// /}"
    case "$role" in
        "") ;;
        driver|controller|impedance|recorder) local_role[$role]=1 ;;
        *) echo "run_suite: unknown role '$role' in --roles (roles: driver, controller, impedance, recorder)" >&2; exit 2 ;;
    esac
done
[[ ${#local_role[@]} -gt 0 ]] || { echo "run_suite: --roles names no role" >&2; exit 2; }
# Where the driver runs, the first file must be a whole suite's (the rule of
# sea_control.nodes.suite_files.suite_params_files): an override alone would leave it on its defaults.
if [[ -n "${local_role[driver]:-}" ]] && ! grep -Eq '^[[:space:]]+plant(:|\.)' "$config"; then
    echo "run_suite: $1 sets no sea_driver plant: it is an override, not a whole suite; give it after a suite's params file, e.g. run_suite.sh sea_linear_mrac_ipc.yaml $1" >&2
    exit 2
fi

# The Fast DDS profile and discovery range (the rules of sea_control.nodes.suite_files.fastdds_profile).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
case "$dds" in
    "") if [[ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" && -n "$config_dir" ]]; then
            export FASTRTPS_DEFAULT_PROFILES_FILE="$config_dir/fastdds_localhost.xml"
        fi ;;
    localhost) export FASTRTPS_DEFAULT_PROFILES_FILE="$config_dir/fastdds_localhost.xml" ;;
    multihost)
        if [[ -z "${SEA_DDS_INTERFACE:-}" ]]; then
            echo "run_suite: --dds multihost needs SEA_DDS_INTERFACE, this host's address on the control network" >&2; exit 2
        fi
        if command -v ip >/dev/null 2>&1 && ! ip -o -4 addr show | awk '{split($4, a, "/"); print a[1]}' | grep -qxF "$SEA_DDS_INTERFACE"; then
            echo "run_suite: SEA_DDS_INTERFACE=$SEA_DDS_INTERFACE is not an IPv4 address of this host (it has: $(ip -o -4 addr show | awk '{split($4, a, "/"); printf "%s ", a[1]}'))" >&2; exit 2
        fi
        export FASTRTPS_DEFAULT_PROFILES_FILE="$config_dir/fastdds_multihost.xml"
        # LOCALHOST would make rmw_fastrtps add localhost-only discovery over the profile's.
        export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET ;;
    *) if [[ ! -f "$dds" ]]; then echo "run_suite: no Fast DDS profile '$dds' (use localhost, multihost or a path)" >&2; exit 2; fi
       export FASTRTPS_DEFAULT_PROFILES_FILE="$(cd "$(dirname "$dds")" && pwd)/$(basename "$dds")" ;;
esac
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( $$ % 100 + 1 ))}"
ns="${SEA_NAMESPACE:-/sea}"
stop_timeout="${SEA_STOP_TIMEOUT:-10}"
record="${local_role[recorder]:-0}"
record_path="${SEA_RECORD_PATH:-out/sea_$(date +%Y%m%d_%H%M%S).mcap}"

# How to start an executable of the package.
if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix sea_control >/dev/null 2>&1; then
    launcher=(ros2 run sea_control)
else
    bin=""
    for candidate in "$(dirname "$(command -v sea_driver 2>/dev/null || echo /nonexistent/x)")" \
                     "$here/../../../lib/sea_control" "$here/../.venv/bin"; do
        if [[ -x "$candidate/sea_driver" ]]; then bin="$(cd "$candidate" && pwd)"; break; fi
    done
    if [[ -z "$bin" ]]; then echo "run_suite: cannot find the sea_driver executable (install the package)" >&2; exit 2; fi
    launcher=(env)
    PATH="$bin:$PATH"
fi

ros_args=(--ros-args -r "__ns:=$ns" "${params_files[@]}")
declare -A pids=()

start() {  # start NAME: one node in the background
    "${launcher[@]}" "$1" "${ros_args[@]}" &
    pids[$1]=$!
}

running() {  # running PID: is any live (non-zombie) process of the job's process group (PID's, under set -m) left?
    # A zombie is not running; under `ros2 run` the node outlives its wrapper and may be reaped late.
    ps -e -o pgid=,stat= | awk -v g="$1" '$1 == g && $2 !~ /^Z/ { found = 1 } END { exit !found }'
}

stop_one() {  # stop_one NAME: SIGTERM its process group, wait until the whole group is gone, else SIGKILL it
    local pid="${pids[$1]:-}"
    [[ -z "$pid" ]] && return 0
    # The group holds the node itself, also under `ros2 run` (whose wrapper exits at once on SIGTERM
    # while the node is still zeroing its torque): wait for the group, not for the wrapper.
    kill -TERM -- "-$pid" 2>/dev/null || true
    for _ in $(seq $(( stop_timeout * 10 ))); do
        running "$pid" || break
        sleep 0.1
    done
    if running "$pid"; then
        echo "run_suite: $1 did not stop in ${stop_timeout}s, killing it" >&2
        kill -KILL -- "-$pid" 2>/dev/null || true
        while running "$pid"; do sleep 0.05; done
    fi
    wait "$pid" 2>/dev/null || true
    unset "pids[$1]"
    echo "run_suite: stopped $1" >&2
}

stopping=0
shutdown() {
    [[ $stopping == 1 ]] && return
    stopping=1
    echo "run_suite: stopping (driver first: zero torque)" >&2
    stop_one sea_lifecycle
    stop_one sea_driver
    stop_one sea_torque_controller
    stop_one sea_impedance
    stop_one sea_recorder
}
trap 'shutdown; exit 130' INT
trap 'shutdown; exit 143' TERM
trap 'shutdown' EXIT

echo "run_suite: $config, namespace $ns, ROS_DOMAIN_ID=$ROS_DOMAIN_ID" >&2
if [[ "$record" == 1 ]]; then
    mkdir -p "$(dirname "$record_path")"
    echo "run_suite: recording to $record_path" >&2
    "${launcher[@]}" sea_recorder --ros-args -p "output:=$record_path" -p "namespace:=$ns" &
    pids[sea_recorder]=$!
fi
for role in driver:sea_driver controller:sea_torque_controller impedance:sea_impedance; do
    if [[ -n "${local_role[${role%%:*}]:-}" ]]; then start "${role#*:}"; fi
done
if [[ -n "${local_role[driver]:-}" ]]; then
    # In the background, so that a signal during start-up is handled at once (bash runs traps only
    # between foreground commands) and stops what has started.
    steps=(configure)
    if [[ "${SEA_AUTOSTART:-0}" == 1 ]]; then steps+=(activate); fi
    await=()  # the recorder subscribes to the driver's transitions at start; let it see them all
    if [[ "$record" == 1 ]]; then await=(--await-subscriber 20); fi
    # Autostart closes the loop from the first tick: configure once the driver has vetted the
    # local controller's publisher (going on after 20 s with a warning), then activate at once.
    if [[ "${SEA_AUTOSTART:-0}" == 1 && -n "${local_role[controller]:-}" ]]; then await+=(--await-commander 20); fi
    "${launcher[@]}" sea_lifecycle --node "$ns/sea_driver" --timeout 60 "${await[@]}" "${steps[@]}" &
    pids[sea_lifecycle]=$!
    if ! wait "${pids[sea_lifecycle]}"; then
        echo "run_suite: the driver did not reach its start state (see sea_lifecycle's message above)" >&2
        exit 1
    fi
    if [[ "${SEA_AUTOSTART:-0}" != 1 ]]; then
        echo "run_suite: driver configured, zero torque; enable it with: sea_lifecycle --node $ns/sea_driver activate" >&2
    fi
    unset "pids[sea_lifecycle]"
fi

control=()
for node in sea_driver sea_torque_controller sea_impedance; do
    if [[ -n "${pids[$node]:-}" ]]; then control+=("${pids[$node]}"); fi
done
if [[ -n "${SEA_RUN_SECONDS:-}" ]]; then
    sleep "$SEA_RUN_SECONDS" &
    pids[timer]=$!
    control+=("${pids[timer]}")
fi
# Run until a signal arrives, the timer ends, or a control node exits (then stop the rest). If the
# recorder exits (e.g. a full disk), say so and go on: control does not depend on the recording.
# A host that runs only the recorder stops when it does.
watch=("${control[@]}")
if [[ -n "${pids[sea_recorder]:-}" ]]; then watch+=("${pids[sea_recorder]}"); fi
while true; do
    ended=""
    wait -n -p ended "${watch[@]}" || true
    if [[ -n "${pids[sea_recorder]:-}" && "$ended" == "${pids[sea_recorder]}" && ${#control[@]} -gt 0 ]]; then
        echo "run_suite: the recorder stopped (see its message above); control goes on unrecorded" >&2
        unset "pids[sea_recorder]"
        watch=("${control[@]}")
        continue
    fi
    break
done
for node in sea_driver sea_torque_controller sea_impedance sea_recorder; do
    [[ -n "${pids[$node]:-}" ]] || continue
    running "${pids[$node]}" || echo "run_suite: $node exited; stopping the suite" >&2
done
unset "pids[timer]"
