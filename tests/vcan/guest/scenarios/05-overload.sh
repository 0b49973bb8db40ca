# limit: 90
# needs: recorder
# Overload: bursts faster than the readers drain, on sockets with the same receive buffer.
# (a) frozen: recorder and `candump -d` are stopped (SIGSTOP) while 3000 frames are sent, so
#     each socket queues what its buffer holds and the kernel drops the rest; the same buffer
#     size gives the same drop count. A marker frame after SIGCONT carries the final count
#     (SO_RXQ_OVFL is reported with the next received frame).
# (b) live: the same burst with both readers running; each must still account for every frame
#     (received + dropped = sent), though the two counts differ (each drains at its own pace).
vcan_up vcan0
RCVBUF=65536
recargs="--iface vcan0"
if has_flag rcvbuf; then
    recargs="$recargs --rcvbuf $RCVBUF"
    echo "$RCVBUF" >"$OUT/rcvbuf"
else
    note "record has no --rcvbuf: both readers use the default $(cat /proc/sys/net/core/rmem_default)"
    RCVBUF=$(cat /proc/sys/net/core/rmem_default)
    echo "default $RCVBUF" >"$OUT/rcvbuf"
fi
for part in frozen live; do
    dump_start "candump-$part" -d -r "$RCVBUF" vcan0
    d=$DUMP
    # shellcheck disable=SC2086
    rec_start "acquire-$part" $recargs --out "$OUT/rec-$part.mcap" || exit 3
    r=$REC
    if [ "$part" = frozen ]; then
        kill -STOP "$r" "$d"
    fi
    note "$part: burst of 3000"
    cangen vcan0 -g 0 -I 123 -L 8 -D i -n 3000 -p 100
    note "$part: burst sent"
    if [ "$part" = frozen ]; then
        kill -CONT "$r" "$d"
    fi
    sleep 2
    cansend vcan0 7FF#CAFE # marker: carries the drop count to both readers
    sleep 1
    rec_stop "$r" "acquire-$part"
    stop "$d"
    note "$part: $(grep DROPCOUNT "$OUT/candump-$part.log" | tail -n1)"
done
