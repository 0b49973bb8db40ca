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
    for p in hydrobench-acquire candump cangen canplayer cansend nc; do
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

# rx_sockets: how many raw CAN receivers the kernel has registered (all devices, all lists).
rx_sockets() { cat /proc/net/can/rcvlist_* 2>/dev/null | grep -c ' raw$'; }

# rec_start NAME ARGS...: start `hydrobench-acquire record ARGS` in the background, stdout and
# stderr in $OUT/NAME.log, pid in $REC; returns once the kernel shows its new CAN receivers
# (so no frame sent afterwards can be missed), or 1 if it exited or did not bind in 20 s.
rec_start() {
    _name=$1
    shift
    _before=$(rx_sockets)
    note "hydrobench-acquire record $*"
    hydrobench-acquire record "$@" >"$OUT/$_name.log" 2>&1 &
    REC=$!
    _n=200
    while [ "$_n" -gt 0 ]; do
        if ! kill -0 "$REC" 2>/dev/null; then
            note "recorder exited before binding: $(tail -n 5 "$OUT/$_name.log")"
            return 1
        fi
        [ "$(rx_sockets)" -gt "$_before" ] && sleep 0.3 && return 0
        sleep 0.1
        _n=$((_n - 1))
    done
    note "recorder did not bind a CAN socket in 20 s"
    return 1
}

# dump_start NAME ARGS...: candump -L ARGS > $OUT/NAME.log in the background (pid in $DUMP),
# returning once its sockets are bound. (-L is the -l file format, on stdout.)
dump_start() {
    _name=$1
    shift
    _before=$(rx_sockets)
    candump -L "$@" >"$OUT/$_name.log" 2>"$OUT/$_name.err" &
    DUMP=$!
    _n=100
    while [ "$_n" -gt 0 ] && [ "$(rx_sockets)" -le "$_before" ]; do
        sleep 0.1
        _n=$((_n - 1))
    done
}

# rec_stop PID NAME: SIGTERM the recorder, wait for it, write its exit status to $OUT/NAME.rc.
rec_stop() {
    kill -TERM "$1" 2>/dev/null
    _rc=0
    wait_exit "$1" 200 || { kill -9 "$1" 2>/dev/null; _rc=137; }
    wait "$1" || _rc=$?
    echo "$_rc" >"$OUT/$2.rc"
    note "recorder $2 exited $_rc"
}

# has_flag FLAG: whether `hydrobench-acquire record --help` mentions FLAG.
has_flag() { hydrobench-acquire record --help 2>&1 | grep -q -- "$1"; }

# wait_line FILE PATTERN [TENTHS]: wait until FILE has a line matching PATTERN (default 10 s).
wait_line() {
    n=${3:-100}
    while [ "$n" -gt 0 ]; do
        grep -q "$2" "$1" 2>/dev/null && return 0
        sleep 0.1
        n=$((n - 1))
    done
    note "timeout waiting for '$2' in $1"
    return 1
}

# ws_request PORT FIRST LAST: the bytes a Foxglove WebSocket viewer sends: the HTTP upgrade
# with the subprotocol foxglove.websocket.v1, then one text frame (FIN, opcode 1, masked
# with key 0 as a client must mask, 16-bit length) subscribing to channels FIRST..LAST
# (subscription id = channel id; ids the server does not have are answered with a status).
ws_request() {
    printf 'GET / HTTP/1.1\r\nHost: 127.0.0.1:%s\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n' "$1"
    _subs=""
    for _c in $(seq "$2" "$3"); do
        _subs="$_subs${_subs:+,}{\"id\":$_c,\"channelId\":$_c}"
    done
    _body="{\"op\":\"subscribe\",\"subscriptions\":[$_subs]}"
    _n=${#_body} # 126..65535 bytes: the 16-bit length form
    printf "\\201\\376\\$(printf %03o $((_n >> 8)))\\$(printf %03o $((_n & 255)))\\000\\000\\000\\000"
    printf '%s' "$_body"
}

# sub_start NAME PORT: a live viewer (busybox nc speaking the Foxglove WebSocket protocol)
# subscribed to channels 1..16 of the recorder's --live server on 127.0.0.1:PORT; what the
# server sends is kept in $OUT/NAME.ws for the host to parse (pid in $SUB). Returns once
# the server's advertise has arrived (so the subscription is in place), 1 after 10 s.
sub_start() {
    rm -f "/tmp/$1.fifo"
    mkfifo "/tmp/$1.fifo"
    nc 127.0.0.1 "$2" <"/tmp/$1.fifo" >"$OUT/$1.ws" 2>"$OUT/$1.err" &
    SUB=$!
    exec 7>"/tmp/$1.fifo" # nc's stdin stays open until sub_stop
    ws_request "$2" 1 16 >&7
    wait_line "$OUT/$1.ws" '"op":"advertise"' || return 1
    sleep 0.3
}

# sub_stop: ends the viewer's stdin; nc exits when the server closes (the recorder stopped).
sub_stop() {
    exec 7>&-
    wait_exit "$SUB" 50 || kill "$SUB" 2>/dev/null
    wait "$SUB" 2>/dev/null
    rm -f /tmp/*.fifo
    return 0
}
