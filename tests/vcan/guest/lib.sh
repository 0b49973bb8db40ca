# Helpers shared by the guest halves of the scenarios (sourced by busybox sh).
# $OUT is the scenario's output folder (copied to the host), $IN the host's inputs.

# vcan_up NAME [MTU]: (re)create a vcan interface, up, with the given MTU (16 = classic,
# 72 = CAN FD).
vcan_up() {
    ip link del dev "$1" 2>/dev/null
    ip link add dev "$1" type vcan
    ip link set dev "$1" mtu "${2:-16}"
    ip link set dev "$1" up
}

# vcan_reset: remove every vcan interface and stray process between scenarios.
vcan_reset() {
    for p in hydrobench-acquire candump cangen canplayer cansend; do
        killall -9 "$p" 2>/dev/null
    done
    for i in vcan0 vcan1; do ip link del dev "$i" 2>/dev/null; done
    return 0
}

# note TEXT: a timestamped line in the scenario log.
note() { echo "[$(cut -d' ' -f1 /proc/uptime)] $*"; }

# wait_file FILE [TENTHS]: wait until FILE exists and is non-empty (default 10 s).
wait_file() {
    n=${2:-100}
    while [ "$n" -gt 0 ]; do
        [ -s "$1" ] && return 0
        sleep 0.1
        n=$((n - 1))
    done
    note "timeout waiting for $1"
    return 1
}

# wait_exit PID [TENTHS]: wait until PID has exited (default 10 s); returns 1 on timeout.
wait_exit() {
    n=${2:-100}
    while [ "$n" -gt 0 ]; do
        kill -0 "$1" 2>/dev/null || return 0
        sleep 0.1
        n=$((n - 1))
    done
    note "timeout waiting for pid $1 to exit"
    return 1
}

# stop PID: SIGTERM then wait; the exit status is written to $OUT/<name>.rc by the caller.
stop() {
    kill -TERM "$1" 2>/dev/null
    wait_exit "$1" 150 || kill -9 "$1" 2>/dev/null
    wait "$1"
}
