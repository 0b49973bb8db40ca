# limit: 90
# needs: recorder
# Overload: bursts faster than the readers drain, on sockets with the same receive buffer.
# (a) frozen: recorder and `candump -d` are stopped (SIGSTOP) while 3000 frames are sent, so
#     each socket queues what its buffer holds and the kernel drops the rest; the same buffer
#     size gives the same drop count. A marker frame after SIGCONT carries the final count
#     (SO_RXQ_OVFL is reported with the next received frame).
# (b) live: $BURSTS bursts of 3000 with both readers running: each accounts for every frame
#     (received + dropped = sent), and the recorder drops no more than candump.
# (c) live_sub: as (b), the recorder also streaming live (--live) to a subscribed viewer.
vcan_up vcan0
RCVBUF=65536
BURSTS=5
PORT=8766
recargs="--iface vcan0"
if has_flag rcvbuf; then
    recargs="$recargs --rcvbuf $RCVBUF"
    echo "$RCVBUF" >"$OUT/rcvbuf"
else
    note "record has no --rcvbuf: both readers use the default $(cat /proc/sys/net/core/rmem_default)"
    RCVBUF=$(cat /proc/sys/net/core/rmem_default)
    echo "default $RCVBUF" >"$OUT/rcvbuf"
fi
echo "$BURSTS" >"$OUT/bursts"
for part in frozen live live_sub; do
    live=""
    if [ "$part" = live_sub ]; then
        has_flag --live || { note "record has no --live"; exit 2; }
        live="--live 127.0.0.1:$PORT"
    fi
    dump_start "candump-$part" -d -r "$RCVBUF" vcan0
    d=$DUMP
    # shellcheck disable=SC2086
    rec_start "acquire-$part" $recargs $live --out "$OUT/rec-$part.mcap" || exit 3
    r=$REC
    if [ -n "$live" ]; then
        wait_line "$OUT/acquire-$part.log" '^live: http' || exit 3
        sub_start "sub-$part" "$PORT" || exit 3
    fi
    if [ "$part" = frozen ]; then
        kill -STOP "$r" "$d"
        n=1
    else
        n=$BURSTS
    fi
    i=0
    while [ "$i" -lt "$n" ]; do
        note "$part: burst $i of 3000"
        cangen vcan0 -g 0 -I 123 -L 8 -D i -n 3000 -p 100
        i=$((i + 1))
        [ "$part" = frozen ] || sleep 1
    done
    note "$part: bursts sent"
    if [ "$part" = frozen ]; then
        kill -CONT "$r" "$d"
    fi
    sleep 2
    cansend vcan0 7FF#CAFE # marker: carries the drop count to both readers
    sleep 1
    rec_stop "$r" "acquire-$part"
    [ -z "$live" ] || sub_stop
    stop "$d"
    note "$part: $(grep DROPCOUNT "$OUT/candump-$part.log" | tail -n1)"
done
